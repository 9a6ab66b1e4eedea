#include "ompl_subspace.hpp"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/PlannerData.h>
#include <ompl/base/PlannerStatus.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/datastructures/NearestNeighborsLinear.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <string>

namespace cast::planning::internal {
namespace ob = ompl::base;
namespace og = ompl::geometric;
namespace {

// Motions checked continuously by the query's SphereChecker (conservative advancement).
class AdvancingMotionValidator final : public ob::MotionValidator {
 public:
  AdvancingMotionValidator(const ob::SpaceInformationPtr& si, const Subspace& sub,
                           SphereChecker& checker,
                           std::function<bool(const Eigen::VectorXd&)> also_valid)
      : ob::MotionValidator(si), sub_(sub), checker_(checker), also_valid_(std::move(also_valid)) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const Eigen::VectorXd a = sub_.full(s1), b = sub_.full(s2);
    const bool valid = checker_.motionValid(a, b) && alsoValid(a, b, nullptr);
    valid ? ++valid_ : ++invalid_;
    return valid;
  }

  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    double s = 0.0;
    const Eigen::VectorXd a = sub_.full(s1), b = sub_.full(s2);
    const bool valid = checker_.motionValid(a, b, &s) && alsoValid(a, b, &s);
    if (!valid) {
      last_valid.second = s;
      if (last_valid.first != nullptr) {
        si_->getStateSpace()->interpolate(s1, s2, s, last_valid.first);
      }
    }
    valid ? ++valid_ : ++invalid_;
    return valid;
  }

 private:
  // RrtOptions::also_valid at steps along the motion; `last` (if given) gets the fraction of the
  // last step that passed.
  bool alsoValid(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double* last) const {
    if (!also_valid_) return true;
    const int steps =
        std::max(1, static_cast<int>(std::ceil((b - a).cwiseAbs().maxCoeff() / kAlsoValidStep)));
    for (int k = 1; k <= steps; ++k) {
      const double t = static_cast<double>(k) / steps;
      if (!also_valid_(a + t * (b - a))) {
        if (last != nullptr) *last = static_cast<double>(k - 1) / steps;
        return false;
      }
    }
    return true;
  }

  const Subspace& sub_;
  SphereChecker& checker_;  // OMPL's checks are const; the checker's working memory is not
  std::function<bool(const Eigen::VectorXd&)> also_valid_;
};

// The uniform sampler of a real vector space, drawing from its own seeded generator.
class SeededSampler : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, unsigned seed) : ob::RealVectorStateSampler(space) {
    rng_.setLocalSeed(seed);
  }
};

}  // namespace

SeededPathSimplifier::SeededPathSimplifier(const ob::SpaceInformationPtr& si, unsigned seed)
    : og::PathSimplifier(si) {
  rng_.setLocalSeed(seed);
}

Eigen::VectorXd Subspace::full(const ob::State* state) const {
  const auto* values = state->as<ob::RealVectorStateSpace::StateType>()->values;
  Eigen::VectorXd q = base;
  for (std::size_t i = 0; i < joints.size(); ++i) q[joints[i]] = values[i];
  return q;
}

Eigen::VectorXd Subspace::active(const ob::State* state) const {
  const auto* values = state->as<ob::RealVectorStateSpace::StateType>()->values;
  return Eigen::Map<const Eigen::VectorXd>(values, static_cast<Eigen::Index>(joints.size()));
}

SubspaceRrtConnect::SubspaceRrtConnect(const costs::RobotCollisionModel& robot,
                                       const geometry::DistanceField& field,
                                       const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                                       const RrtOptions& options, std::vector<int> joints)
    : checker_(robot, field) {
  const robot::RobotModel& model = robot.robot();
  const int dof = model.dof();
  if (start.size() != dof || goal.size() != dof) {
    throw std::invalid_argument("RRT: expected start and goal of " + std::to_string(dof) +
                                " joint values");
  }
  if (!model.withinLimits(start) || !model.withinLimits(goal)) {
    throw std::invalid_argument("RRT: start and goal must be within the joint limits");
  }
  if (joints.empty()) {
    for (int i = 0; i < dof; ++i) joints.push_back(i);
  }
  std::vector<bool> active(static_cast<std::size_t>(dof), false);
  for (int j : joints) {
    if (j < 0 || j >= dof) throw std::invalid_argument("RRT: joint index out of range");
    active[static_cast<std::size_t>(j)] = true;
  }
  for (int i = 0; i < dof; ++i) {
    if (!active[static_cast<std::size_t>(i)] && start[i] != goal[i]) {
      throw std::invalid_argument("RRT: a joint outside the planning subspace must keep its value");
    }
  }
  sub_ = Subspace{start, joints};
  const auto n = static_cast<unsigned>(joints.size());
  static std::once_flag quiet;
  std::call_once(quiet, [] { ompl::msg::setLogLevel(ompl::msg::LOG_WARN); });

  auto space = std::make_shared<ob::RealVectorStateSpace>(n);
  ob::RealVectorBounds bounds(n);
  for (unsigned i = 0; i < n; ++i) {
    bounds.setLow(i, model.actuatedJoint(joints[i]).limits.lower);
    bounds.setHigh(i, model.actuatedJoint(joints[i]).limits.upper);
  }
  space->setBounds(bounds);
  const unsigned seed = options.seed;
  space->setStateSamplerAllocator(
      [seed](const ob::StateSpace* s) { return std::make_shared<SeededSampler>(s, seed); });
  setup_ = std::make_unique<og::SimpleSetup>(space);
  const ob::SpaceInformationPtr& si = setup_->getSpaceInformation();
  setup_->setStateValidityChecker([this, also = options.also_valid](const ob::State* state) {
    const Eigen::VectorXd q = sub_.full(state);
    return checker_.valid(q) && (!also || also(q));
  });
  si->setMotionValidator(
      std::make_shared<AdvancingMotionValidator>(si, sub_, checker_, options.also_valid));
  ob::ScopedState<ob::RealVectorStateSpace> s(space), g(space);
  for (unsigned i = 0; i < n; ++i) {
    s[i] = start[joints[i]];
    g[i] = goal[joints[i]];
  }
  setup_->setStartAndGoalStates(s, g);
  auto planner = std::make_shared<og::RRTConnect>(si);
  if (options.range > 0.0) planner->setRange(options.range);
  planner->setNearestNeighbors<ompl::NearestNeighborsLinear>();
  setup_->setPlanner(planner);
  setup_->setup();
}

RrtStatus SubspaceRrtConnect::solve(const Termination& termination) {
  StopReason stopped = StopReason::kNone;  // the first reason the termination gave
  const ob::PlannerStatus status = setup_->solve(ob::PlannerTerminationCondition([&] {
    const StopReason reason = termination.reason();
    if (stopped == StopReason::kNone) stopped = reason;
    return reason != StopReason::kNone;
  }));
  approximate_ = status == ob::PlannerStatus::APPROXIMATE_SOLUTION;
  switch (ob::PlannerStatus::StatusType(status)) {
    case ob::PlannerStatus::EXACT_SOLUTION: return RrtStatus::kExactSolution;
    case ob::PlannerStatus::INVALID_START: return RrtStatus::kInvalidStart;
    case ob::PlannerStatus::INVALID_GOAL: return RrtStatus::kInvalidGoal;
    default: break;
  }
  if (stopped == StopReason::kCancelled) return RrtStatus::kCancelled;
  if (stopped == StopReason::kDeadline) return RrtStatus::kTimeout;
  return RrtStatus::kFailed;
}

og::PathGeometric& SubspaceRrtConnect::solutionPath() {
  return setup_->getSolutionPath();
}

const ob::SpaceInformationPtr& SubspaceRrtConnect::spaceInformation() const {
  return setup_->getSpaceInformation();
}

std::size_t SubspaceRrtConnect::treeStates() const {
  ob::PlannerData data(setup_->getSpaceInformation());
  setup_->getPlanner()->getPlannerData(data);
  return data.numVertices();
}

std::vector<Eigen::VectorXd> SubspaceRrtConnect::fullPath(const og::PathGeometric& path) const {
  std::vector<Eigen::VectorXd> full;
  for (std::size_t i = 0; i < path.getStateCount(); ++i) {
    full.push_back(sub_.full(path.getState(static_cast<unsigned>(i))));
  }
  return full;
}

}  // namespace cast::planning::internal
