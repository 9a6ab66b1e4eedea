#pragma once
// Private to cast_planning: how far a robot point can be from each joint's axis, the bound that
// spaces collision checks along a joint-space motion (the RRT's motion validator, certification).

#include "cast/robot/robot_model.hpp"

#include <vector>

namespace cast::planning::internal {

/// Per stacked joint: prismatic joints move every point 1 m per m; for a revolute joint, along
/// the tree from it, the joint offsets travelled plus `link_extent` (per link index: the
/// farthest point of the link's geometry from its origin).
std::vector<double> reachAlongTree(const robot::RobotModel& model,
                                   const std::vector<double>& link_extent);

}  // namespace cast::planning::internal
