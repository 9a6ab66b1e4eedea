#include "cast/planning/robot_geometry.hpp"

#include "cast/robot/self_collision_pairs.hpp"

namespace cast::planning {

RobotGeometry loadRobotGeometry(std::shared_ptr<const robot::RobotModel> robot,
                                const std::filesystem::path& dir,
                                const robot::SphereOptions& options) {
  std::vector<cable::CableEnvelope> envelopes = cable::loadCableEnvelopes(*robot, dir);
  robot::RobotSpheres links = robot::fitRobotSpheres(*robot, options);
  std::vector<std::pair<int, int>> pairs = robot::selfCollisionPairs(*robot, links);
  auto certifier = std::make_shared<const MeshCertifier>(robot);
  return {std::move(links), std::move(pairs), std::move(envelopes), std::move(certifier)};
}

}  // namespace cast::planning
