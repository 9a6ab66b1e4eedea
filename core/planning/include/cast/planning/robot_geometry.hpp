#pragma once
// What the planner knows of a robot's shape, loaded once per robot: its link spheres with the
// envelopes of its enveloped cables joined to their links (so the obstacle and self-collision
// costs see the loops), the self-collision pairs computed on the link spheres alone (an
// envelope lies round its own wrist and tool by design), and the mesh certifier with the
// envelopes (it checks their gravity bin's spheres at every configuration). The envelopes are read
// from the robot's folder, <dir>/<cable name>.envelope (cable/cable_envelope.hpp; `cast cable
// envelope` writes them).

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
  robot::RobotSpheres spheres;  ///< link spheres and envelope spheres
  std::vector<std::pair<int, int>> pairs;
  std::vector<cable::CableEnvelope> envelopes;  ///< in RobotModel::cables() order
  std::shared_ptr<const MeshCertifier> certifier;
};

/// Fits the spheres and pairs and builds the certifier of `robot`, with the envelopes of its
/// enveloped cables from `dir` (a robot without them reads nothing).
/// @throws cable::CableFileError for a missing, unreadable or stale envelope file,
///   geometry::MeshError for a collision mesh that cannot be read, std::invalid_argument or
///   cable::EnvelopeError for an envelope on a link the robot lacks.
RobotGeometry loadRobotGeometry(std::shared_ptr<const robot::RobotModel> robot,
                                const std::filesystem::path& dir,
                                const robot::SphereOptions& options = {});

}  // namespace cast::planning
