#pragma once
// What the planner knows of a robot's shape, loaded once per robot: its link spheres, the
// self-collision pairs, the envelopes of its enveloped cables and the mesh certifier. The
// envelopes are read from the robot's folder, <dir>/<cable name>.envelope
// (cable/cable_envelope.hpp; `cast cable envelope` writes them). They are not joined to their
// link's spheres: an envelope's spheres depend on joint 6 and on the direction of gravity seen
// from its link (CableEnvelope::spheresFor), so they travel with the cable models
// (cable::CableModels) to the certificate, which places the bin of each configuration.

#include "cast/cable/cable_dataset.hpp"
#include "cast/cable/cable_envelope.hpp"
#include "cast/planning/certification.hpp"
#include "cast/robot/robot_spheres.hpp"

#include <filesystem>
#include <memory>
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
};

/// Fits the spheres and pairs and builds the certifier of `robot`, and reads the envelopes of
/// its enveloped cables from `dir` (a robot without them reads nothing).
/// @throws cable::CableFileError for a missing, unreadable or stale envelope file,
///   geometry::MeshError for a collision mesh that cannot be read.
RobotGeometry loadRobotGeometry(std::shared_ptr<const robot::RobotModel> robot,
                                const std::filesystem::path& dir,
                                const robot::SphereOptions& options = {});

}  // namespace cast::planning
