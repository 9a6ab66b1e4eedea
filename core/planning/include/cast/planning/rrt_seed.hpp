#pragma once
// The RRT-Connect seed (OMPL 1.5, Kuffner & LaValle 2000) in the stacked configuration space:
// bounds = joint limits; a state is valid when every obstacle-facing sphere clears the field
// (less its interpolation bound) and no self-collision sphere pair overlaps; a motion is valid
// when states along it, spaced so that no robot point moves more than max_step_m, are valid.
// Only an exact solution counts (OMPL's APPROXIMATE_SOLUTION is a failure). The path is
// shortcut lightly and deterministically, then resampled into GP support states.

#include "cast/costs/collision_model.hpp"
#include "cast/geometry/distance_field.hpp"

#include <Eigen/Core>

#include <atomic>
#include <string>
#include <vector>

namespace cast::planning {

struct RrtOptions {
  double time_limit_s = 5.0;
  unsigned seed = 1;  ///< seeds this search's sampler and shortcuts: the same query, the same path
  double max_step_m = 0.01;  ///< largest robot-point motion between checked states
  double range = 0.5;  ///< RRT-Connect extension length in joint space (m, rad; 0: OMPL's default)
  /// The search stops (status "Timeout", no solution) once this becomes true.
  const std::atomic<bool>* cancel = nullptr;
};

struct RrtResult {
  bool success = false;
  std::string status;                 ///< OMPL's status ("Exact solution", "Timeout", ...)
  std::vector<Eigen::VectorXd> path;  ///< configurations from start to goal, shortcut
  double planning_ms = 0.0;
};

/// Whether configuration q is collision-free (the RRT's validity test).
bool sphereStateValid(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field,
                      const Eigen::VectorXd& q);

/// Why q is not valid, for messages: "robot2_nailgun reaches 0.031 m into the scene" or
/// "robot2_nailgun overlaps robot1_tool0 by 0.012 m" (the deepest conflict); empty when valid.
std::string sphereConflict(const costs::RobotCollisionModel& robot,
                           const geometry::DistanceField& field, const Eigen::VectorXd& q);

/// Plans in the subspace of `joints` (stacked indices; empty: all joints); the other joints keep
/// their start values, which must equal their goal values.
/// @throws std::invalid_argument for sizes that do not match the robot, start/goal outside the
///   limits, or a joint outside `joints` whose goal differs from its start.
RrtResult rrtConnect(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field,
                     const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                     const RrtOptions& options = {}, std::vector<int> joints = {});

/// Sum of the joint-space distances (Euclidean norm, m and rad alike) between consecutive
/// configurations.
double pathLength(const std::vector<Eigen::VectorXd>& path);

/// N support states [q; qdot] along `path` at constant speed over `duration_s` (arc length in
/// joint space), with velocities from the path direction; zero velocity at both ends.
std::vector<Eigen::VectorXd> resamplePath(const std::vector<Eigen::VectorXd>& path,
                                          int support_states, double duration_s);

}  // namespace cast::planning
