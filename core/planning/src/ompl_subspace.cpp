#include "ompl_subspace.hpp"

#include "reach.hpp"

#include <ompl/base/MotionValidator.h>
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

class DenseMotionValidator final : public ob::MotionValidator {
 public:
  DenseMotionValidator(const ob::SpaceInformationPtr& si, const Subspace& sub, double step)
      : ob::MotionValidator(si), sub_(sub), step_(step) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const int steps = stepsBetween(sub_.active(s1), sub_.active(s2), sub_.reach, step_);
    ob::State* probe = si_->allocState();
    bool valid = true;
    for (int s = 1; s <= steps && valid; ++s) {
      si_->getStateSpace()->interpolate(s1, s2, static_cast<double>(s) / steps, probe);
      valid = si_->isValid(probe);
    }
    si_->freeState(probe);
    valid ? ++valid_ : ++invalid_;
    return valid;
  }

  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    const int steps = stepsBetween(sub_.active(s1), sub_.active(s2), sub_.reach, step_);
    ob::State* probe = si_->allocState();
    for (int s = 1; s <= steps; ++s) {
      si_->getStateSpace()->interpolate(s1, s2, static_cast<double>(s) / steps, probe);
      if (!si_->isValid(probe)) {
        last_valid.second = static_cast<double>(s - 1) / steps;
        if (last_valid.first != nullptr) {
          si_->getStateSpace()->interpolate(s1, s2, last_valid.second, last_valid.first);
        }
        si_->freeState(probe);
        ++invalid_;
        return false;
      }
    }
    si_->freeState(probe);
    ++valid_;
    return true;
  }

 private:
  const Subspace& sub_;
  double step_;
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

std::vector<double> reachPerJoint(const costs::RobotCollisionModel& robot) {
  const robot::RobotModel& model = robot.robot();
  // The farthest sphere surface of each link from its origin.
  std::vector<double> extent(model.links().size(), 0.0);
  for (std::size_t l = 0; l < extent.size(); ++l) {
    const int link = static_cast<int>(l);
    if (robot.boundRadius(link) > 0.0) {
      extent[l] = robot.boundCenter(link).norm() + robot.boundRadius(link);
    }
  }
  return reachAlongTree(model, extent);
}

int stepsBetween(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                 const std::vector<double>& reach, double max_step) {
  double motion = 0.0;
  for (Eigen::Index q = 0; q < a.size(); ++q) motion += std::abs(b[q] - a[q]) * reach[q];
  return std::max(1, static_cast<int>(std::ceil(motion / max_step)));
}

bool motionValid(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field,
                 const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                 const std::vector<double>& reach, double max_step) {
  const int steps = stepsBetween(a, b, reach, max_step);
  for (int s = 1; s <= steps; ++s) {
    if (!sphereStateValid(robot, field, a + (b - a) * (static_cast<double>(s) / steps))) {
      return false;
    }
  }
  return true;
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
                                       const RrtOptions& options, std::vector<int> joints) {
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
  full_reach_ = reachPerJoint(robot);
  sub_ = Subspace{start, joints, {}};
  for (int j : joints) sub_.reach.push_back(full_reach_[static_cast<std::size_t>(j)]);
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
  setup_->setStateValidityChecker([&robot, &field, this](const ob::State* state) {
    return sphereStateValid(robot, field, sub_.full(state));
  });
  si->setMotionValidator(std::make_shared<DenseMotionValidator>(si, sub_, options.max_step_m));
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

ob::PlannerStatus SubspaceRrtConnect::solve(double time_limit_s, const std::atomic<bool>* cancel) {
  if (cancel == nullptr) return setup_->solve(time_limit_s);
  return setup_->solve(ob::plannerOrTerminationCondition(
      ob::timedPlannerTerminationCondition(time_limit_s),
      ob::PlannerTerminationCondition([cancel] { return cancel->load(); })));
}

og::PathGeometric& SubspaceRrtConnect::solutionPath() {
  return setup_->getSolutionPath();
}

const ob::SpaceInformationPtr& SubspaceRrtConnect::spaceInformation() const {
  return setup_->getSpaceInformation();
}

std::vector<Eigen::VectorXd> SubspaceRrtConnect::fullPath(const og::PathGeometric& path) const {
  std::vector<Eigen::VectorXd> full;
  for (std::size_t i = 0; i < path.getStateCount(); ++i) {
    full.push_back(sub_.full(path.getState(static_cast<unsigned>(i))));
  }
  return full;
}

}  // namespace cast::planning::internal
