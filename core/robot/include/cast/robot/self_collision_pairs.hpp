#pragma once
// Which link pairs the self-collision cost checks, computed the way MoveIt's setup assistant does
// for its allowed-collision matrix, from the sphere model:
//  - links rigidly attached or adjacent (at most one actuated joint between them) are excluded;
//  - a link with only_meets (URDF <cast><spheres>) pairs only with those links;
//  - the SRDF's disabled pairs (RobotModel::disabledCollisions) of one group, or adjacent, are
//    excluded; across groups they are kept (links of two groups that can meet are checked);
//  - pairs of one group whose spheres come within `default_margin` of each other at the default
//    configuration (all joints zero: the URDF's reference pose) are excluded as touching by
//    design (an elbow's neighbours, a tool against the forearm);
//  - sampling random configurations within limits (seeded, deterministic): pairs in collision in
//    at least `always_fraction` of the samples are excluded as always touching (a column sliding
//    through its cart); pairs of one group never in collision in any sample are excluded as
//    unreachable. Pairs across groups are kept even if the samples never bring them together
//    (two arms can be commanded into each other; random samples rarely do it).

#include "cast/robot/robot_model.hpp"
#include "cast/robot/robot_spheres.hpp"

#include <utility>
#include <vector>

namespace cast::robot {

struct PairOptions {
  int samples = 2000;
  unsigned seed = 1;
  double always_fraction = 0.95;
  double default_margin = 0.05;  ///< the planner's self-collision epsilon
};

/// Link index pairs (a < b) to check, sorted.
std::vector<std::pair<int, int>> selfCollisionPairs(const RobotModel& model,
                                                    const RobotSpheres& spheres,
                                                    const PairOptions& options = {});

}  // namespace cast::robot
