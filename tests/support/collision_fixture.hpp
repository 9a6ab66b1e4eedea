#pragma once
// bar_lab's collision model (spheres and self-collision pairs), fitted once per test binary, and
// sample configurations: robot1 reaching down over the work
// table, robot2 across the cell.

#include "cast/costs/collision_model.hpp"
#include "cast/robot/self_collision_pairs.hpp"
#include "support/bar_lab.hpp"

#include <memory>
#include <utility>
#include <vector>

namespace cast::testing {

inline const robot::RobotSpheres& barLabSpheres() {
  static const robot::RobotSpheres spheres = robot::fitRobotSpheres(*barLab());
  return spheres;
}

inline const std::vector<std::pair<int, int>>& barLabPairs() {
  static const std::vector<std::pair<int, int>> pairs =
      robot::selfCollisionPairs(*barLab(), barLabSpheres());
  return pairs;
}

inline std::shared_ptr<const costs::RobotCollisionModel> barLabCollision() {
  static const std::shared_ptr<const costs::RobotCollisionModel> model =
      std::make_shared<const costs::RobotCollisionModel>(barLab(), barLabSpheres(), barLabPairs());
  return model;
}

/// Both tools pointing down (joints 2 + 3 + 5 = -pi/2): robot1's TCP near (5.47, 2.0, 1.56),
/// robot2's near (7.79, 5.66, 0.95) (see scripts/demo).
inline Eigen::VectorXd reachingDown() {
  Eigen::VectorXd q(18);
  q << 4.0, 2.0, 1.0, 0.0, 0.3, -0.4, 0.0, -1.4708, 0.0, 9.0, 5.0, 0.5, 0.5, 0.2, -0.3, 0.0,
      -1.4708, 0.0;
  return q;
}

}  // namespace cast::testing
