#pragma once
// The RRT-Connect seed (OMPL 1.5, Kuffner & LaValle 2000) in the stacked configuration space:
// bounds = joint limits; states and motions are checked by a SphereChecker (states against the
// field and the self pairs; motions continuously, by conservative advancement). A straight motion
// from start to goal that is valid is the path, without a search. Only an exact solution counts
// (OMPL's APPROXIMATE_SOLUTION is a failure). The path is shortcut lightly and deterministically,
// then resampled into GP support states.

#include "cast/common/termination.hpp"
#include "cast/costs/collision_model.hpp"
#include "cast/geometry/distance_field.hpp"
#include "cast/planning/sphere_checker.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace cast::planning {

struct RrtOptions {
  unsigned seed = 1;  ///< seeds this search's sampler and shortcuts: the same query, the same path
  /// RRT-Connect's extension length in joint space (m, rad; 0: OMPL's default). 1.0 was the
  /// fastest of 0.5, 1 and 2 on scripts/bench motion (conservative advancement makes long free
  /// edges cheap).
  double range = 1.0;
  /// The search's only stop condition: it ends without a solution (kTimeout, kCancelled) at the
  /// deadline or once a cancel flag is set; its iteration cap is not used. Without a deadline a
  /// search that finds no path runs until cancelled: planMotion gives it the plan's deadline less
  /// the later stages' share.
  Termination termination;
  /// A further check of every state, and of motions every kAlsoValidStep (rad or m of the joint
  /// that moves most), on top of the sphere model: e.g. the meshes of one arm's own links, which
  /// the spheres do not see. Empty: none.
  std::function<bool(const Eigen::VectorXd&)> also_valid;
};

inline constexpr double kAlsoValidStep = 0.05;

/// How a search ended (OMPL's PlannerStatus, with the termination's reason).
enum class RrtStatus {
  kExactSolution,  ///< a path from start to goal (the direct motion, or RRT-Connect's)
  kTimeout,        ///< the deadline came first (at most an approximate solution, which is none)
  kCancelled,      ///< a cancel flag was set first
  kInvalidStart,   ///< OMPL found the start invalid
  kInvalidGoal,    ///< ... or the goal
  kFailed,         ///< the search ended otherwise without an exact solution
};

/// "exact_solution", "timeout", "cancelled", "invalid_start", "invalid_goal", "failed".
const char* rrtStatusName(RrtStatus status);

struct RrtResult {
  RrtStatus status = RrtStatus::kFailed;
  bool solved() const { return status == RrtStatus::kExactSolution; }
  /// Without a path, what happened in words: "no path found in 5.0 s (12004 states explored);
  /// most often blocked: robot2_link_4 and the scene near 'wall': 412 times, 0.081 m deep".
  std::string message;
  std::vector<Eigen::VectorXd> path;  ///< configurations from start to goal, shortcut
  double planning_ms = 0.0;           ///< the whole call
  double search_ms = 0.0;             ///< of it, the search (the direct motion, or RRT-Connect)
  std::size_t states = 0;             ///< states in both trees
  std::size_t state_checks = 0;       ///< sphere-model evaluations (states and motion steps)
};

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
