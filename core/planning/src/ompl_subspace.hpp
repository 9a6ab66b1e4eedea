#pragma once
// Private to cast_planning (OMPL stays out of the public headers): OMPL RRT-Connect in the
// subspace of the joints that move, shared by the RRT seed (rrt_seed.cpp) and the OMPL baseline
// (baseline.cpp). Bounds = the joint limits; states and motions are checked on the full
// configuration (the other joints at their start values) by one SphereChecker.

#include "cast/planning/rrt_seed.hpp"

#include <ompl/base/SpaceInformation.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>

#include <Eigen/Core>

#include <cstddef>
#include <memory>
#include <vector>

namespace cast::planning::internal {

/// The planning subspace: OMPL states hold the active joints; the rest keep the start's values.
struct Subspace {
  Eigen::VectorXd base;     ///< full configuration (the start)
  std::vector<int> joints;  ///< active stacked indices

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

  /// Searches until a solution, the termination's deadline or one of its cancel flags; the
  /// status tells which (kTimeout, kCancelled: the reason the termination gave when it stopped
  /// the search).
  RrtStatus solve(const Termination& termination);
  /// Whether the last solve ended with only an approximate solution (OMPL's
  /// APPROXIMATE_SOLUTION), which counts as none.
  bool approximate() const { return approximate_; }
  /// The solution after an exact solve (states in the subspace).
  ompl::geometric::PathGeometric& solutionPath();
  /// The space information, with the motion validator (for OMPL's path simplifier).
  const ompl::base::SpaceInformationPtr& spaceInformation() const;
  /// The path's states as full configurations.
  std::vector<Eigen::VectorXd> fullPath(const ompl::geometric::PathGeometric& path) const;
  /// The checker behind the state and motion checks.
  SphereChecker& checker() { return checker_; }
  /// States in both trees (after solve).
  std::size_t treeStates() const;

 private:
  SphereChecker checker_;
  Subspace sub_;
  std::unique_ptr<ompl::geometric::SimpleSetup> setup_;
  bool approximate_ = false;
};

}  // namespace cast::planning::internal
