#include "cast/planning/robot_geometry.hpp"

#include "cast/robot/self_collision_pairs.hpp"

namespace cast::planning {

RobotGeometry loadRobotGeometry(std::shared_ptr<const robot::RobotModel> robot,
                                const std::filesystem::path& dir,
                                const robot::SphereOptions& options) {
  std::vector<cable::CableEnvelope> envelopes = cable::loadCableEnvelopes(*robot, dir);
  const robot::RobotSpheres links = robot::fitRobotSpheres(*robot, options);
  RobotGeometry out{cable::withCableEnvelopes(*robot, links, envelopes),
                    robot::selfCollisionPairs(*robot, links),
                    {},
                    nullptr};
  out.certifier = std::make_shared<const MeshCertifier>(robot, envelopes);
  out.envelopes = std::move(envelopes);
  return out;
}

}  // namespace cast::planning
