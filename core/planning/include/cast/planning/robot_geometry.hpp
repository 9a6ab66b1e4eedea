#pragma once
// What the planner knows of a robot's shape, loaded once per robot: its link spheres, the
// self-collision pairs, the envelopes of its enveloped cables and the mesh certifier. The
// envelopes are read from the robot's folder, <dir>/<cable name>.envelope
// (cable/cable_envelope.hpp; `cast cable envelope` writes them). They are not joined to their
// link's spheres: an envelope's spheres depend on joint 6 and on the direction of gravity seen
// from its link (CableEnvelope::spheresFor), so they travel with the cable models
// (cable::CableModels) to the certificate, which places the bin of each configuration.
//
// The cache: fitting takes seconds (bar_lab: about 5 s on 2 cores), so the spheres, their report
// and the pairs are kept in a cache folder, in one file per content key (robotGeometryKey): the
// SHA-256 of everything the fit reads (joints, links, collision shapes, the bytes of every
// collision mesh file, groups, the sphere and pair options, the fit's version). The same cell
// loaded again, by any process, from any path, reads the file instead of fitting; a changed mesh
// or option is a new key. A missing, damaged or foreign file is a miss (fitted and rewritten);
// the cache is written atomically (a temporary file renamed), and a cache that cannot be written
// only costs the next run a fit.

#include "cast/cable/cable_dataset.hpp"
#include "cast/cable/cable_envelope.hpp"
#include "cast/planning/certification.hpp"
#include "cast/robot/robot_spheres.hpp"

#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace cast::planning {

struct RobotGeometry {
  robot::RobotSpheres spheres;  ///< link spheres
  std::vector<std::pair<int, int>> pairs;
  std::vector<cable::CableEnvelope> envelopes;  ///< in RobotModel::cables() order
  /// The link meshes; it checks the envelopes' bins (and the learned curves) that a motion's
  /// CertifyScene::cables carries.
  std::shared_ptr<const MeshCertifier> certifier;
  double fit_ms = 0.0;      ///< spent fitting spheres and pairs (or reading them from the cache)
  bool from_cache = false;  ///< the spheres and pairs were read from the cache
};

/// The cache folder a process uses unless told otherwise: $CAST_CACHE_DIR, else
/// $XDG_CACHE_HOME/cast, else $HOME/.cache/cast; empty (no cache) when none is set.
std::filesystem::path defaultGeometryCacheDir();

/// The content key of `robot`'s fitted geometry with `options` (64 hex digits).
/// @throws geometry::MeshError for a collision mesh file that cannot be read.
std::string robotGeometryKey(const robot::RobotModel& robot, const robot::SphereOptions& options);

/// Fits the spheres and pairs (or reads them from `cache_dir`, see above; empty: no cache) and
/// builds the certifier of `robot`, and reads the envelopes of its enveloped cables from `dir` (a
/// robot without them reads nothing).
/// @throws cable::CableFileError for a missing, unreadable or stale envelope file,
///   geometry::MeshError for a collision mesh that cannot be read.
RobotGeometry loadRobotGeometry(std::shared_ptr<const robot::RobotModel> robot,
                                const std::filesystem::path& dir,
                                const robot::SphereOptions& options = {},
                                const std::filesystem::path& cache_dir = {});

}  // namespace cast::planning
