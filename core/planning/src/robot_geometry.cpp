#include "cast/planning/robot_geometry.hpp"

#include "cast/robot/self_collision_pairs.hpp"

namespace cast::planning {

std::vector<SphereBody> envelopeBodies(const robot::RobotModel& robot,
                                       const std::vector<cable::CableEnvelope>& envelopes) {
  std::vector<SphereBody> bodies;
  for (const cable::CableEnvelope& e : envelopes) {
    const std::optional<int> link = robot.findLink(e.link);
    if (!link) {
      throw cable::EnvelopeError("envelope of cable '" + e.cable + "': " + robot.name() +
                                 " has no link '" + e.link + "'");
    }
    SphereBody body{*link, e.cable, {}};
    for (const cable::EnvelopeBin& bin : e.bins) {
      body.spheres.insert(body.spheres.end(), bin.spheres.begin(), bin.spheres.end());
    }
    bodies.push_back(std::move(body));
  }
  return bodies;
}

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
