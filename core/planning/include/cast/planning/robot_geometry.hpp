#pragma once
// What the planner knows of a robot's shape, loaded once per robot: its link spheres, the
// self-collision pairs, the envelopes of its enveloped cables and the mesh certifier. The
// envelopes are read from the robot's folder, <dir>/<cable name>.envelope
// (cable/cable_envelope.hpp; `cast cable envelope` writes them). They are not joined to their
// link's spheres: an envelope's spheres depend on the direction of gravity seen from its link
// (CableEnvelope::spheresFor), so they travel with the cable models (cable::CableModels) to the
// cable cost, which places the bin of each configuration.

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
  std::shared_ptr<const MeshCertifier> certifier;  ///< the link meshes (no envelope bodies)
};

/// Each envelope as one static sphere body named by its cable: the spheres of all its bins,
/// the volume over every direction of gravity (conservative and loose; the planner uses the
/// bins, CableEnvelope::spheresFor). @throws cable::EnvelopeError for an envelope on a link
/// `robot` lacks.
std::vector<SphereBody> envelopeBodies(const robot::RobotModel& robot,
                                       const std::vector<cable::CableEnvelope>& envelopes);

/// Fits the spheres and pairs and builds the certifier of `robot`, and reads the envelopes of
/// its enveloped cables from `dir` (a robot without them reads nothing).
/// @throws cable::CableFileError for a missing, unreadable or stale envelope file,
///   geometry::MeshError for a collision mesh that cannot be read.
RobotGeometry loadRobotGeometry(std::shared_ptr<const robot::RobotModel> robot,
                                const std::filesystem::path& dir,
                                const robot::SphereOptions& options = {});

}  // namespace cast::planning
