#pragma once
// Private to cast_planning (OMPL stays out of the public headers): OMPL RRT-Connect in the
// subspace of the joints that move, shared by the RRT seed (rrt_seed.cpp) and the OMPL baseline
// (baseline.cpp). Bounds = the joint limits; a state is valid when sphereStateValid holds for the
// full configuration (the other joints at their start values); a motion is valid when states
// along it, spaced so that no robot point moves more than max_step_m, are valid.

#include "cast/planning/rrt_seed.hpp"

#include <ompl/base/PlannerStatus.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>

#include <Eigen/Core>

#include <atomic>
#include <memory>
#include <vector>

namespace cast::planning::internal {

/// How far a point of the robot's spheres (carried objects included) can be from each joint's
/// axis, per stacked joint: prismatic 1 m per m; revolute, along the tree from the joint, the
/// joint offsets plus the farthest sphere surface of a link from its origin.
std::vector<double> reachPerJoint(const costs::RobotCollisionModel& robot);

/// Checked steps between configurations a and b so that no robot point moves more than max_step.
int stepsBetween(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                 const std::vector<double>& reach, double max_step);

/// Whether the straight joint-space motion from a to b is valid (full configurations).
bool motionValid(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field,
                 const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                 const std::vector<double>& reach, double max_step);

/// The planning subspace: OMPL states hold the active joints; the rest keep the start's values.
struct Subspace {
  Eigen::VectorXd base;       ///< full configuration (the start)
  std::vector<int> joints;    ///< active stacked indices
  std::vector<double> reach;  ///< per active joint

  Eigen::VectorXd full(const ompl::base::State* state) const;
  Eigen::VectorXd active(const ompl::base::State* state) const;
};

/// OMPL's path simplifier with its own random numbers seeded: the same path and seed give the
/// same shortcuts, whatever else the process has planned.
class SeededPathSimplifier : public ompl::geometric::PathSimplifier {
 public:
  SeededPathSimplifier(const ompl::base::SpaceInformationPtr& si, unsigned seed);
};

/// One RRT-Connect query, set up and ready to solve. Holds references to `robot` and `field`,
/// which must outlive it; neither copyable nor movable (OMPL's callbacks point into it).
class SubspaceRrtConnect {
 public:
  /// Plans in the subspace of `joints` (stacked indices; empty: all joints). Its state sampler
  /// draws from its own generator seeded with options.seed, so the same query gives the same
  /// tree (unless the time limit ends it).
  /// @throws std::invalid_argument for sizes that do not match the robot, start/goal outside the
  ///   limits, a joint index out of range, or a joint outside `joints` whose goal differs from its
  ///   start.
  SubspaceRrtConnect(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field,
                     const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                     const RrtOptions& options, std::vector<int> joints);
  SubspaceRrtConnect(const SubspaceRrtConnect&) = delete;
  SubspaceRrtConnect& operator=(const SubspaceRrtConnect&) = delete;

  /// Searches until a solution, `time_limit_s`, or `cancel` (when given) becoming true.
  ompl::base::PlannerStatus solve(double time_limit_s, const std::atomic<bool>* cancel = nullptr);
  /// The solution after an exact solve (states in the subspace).
  ompl::geometric::PathGeometric& solutionPath();
  /// The space information, with the dense motion validator (for OMPL's path simplifier).
  const ompl::base::SpaceInformationPtr& spaceInformation() const;
  /// The path's states as full configurations.
  std::vector<Eigen::VectorXd> fullPath(const ompl::geometric::PathGeometric& path) const;
  /// Per stacked joint, as reachPerJoint.
  const std::vector<double>& fullReach() const { return full_reach_; }

 private:
  std::vector<double> full_reach_;
  Subspace sub_;
  std::unique_ptr<ompl::geometric::SimpleSetup> setup_;
};

}  // namespace cast::planning::internal
