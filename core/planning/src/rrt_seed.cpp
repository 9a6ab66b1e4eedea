#include "cast/planning/rrt_seed.hpp"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/datastructures/NearestNeighborsLinear.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <stdexcept>

namespace cast::planning {
namespace ob = ompl::base;
namespace og = ompl::geometric;
namespace {

// How far a robot point can be from a joint's axis (prismatic: 1 m per m).
std::vector<double> reachPerJoint(const robot::RobotModel& model) {
  std::vector<double> reach;
  for (int q = 0; q < model.dof(); ++q) {
    reach.push_back(model.actuatedJoint(q).type == robot::JointType::kPrismatic ? 1.0 : 4.0);
  }
  return reach;
}

int stepsBetween(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                 const std::vector<double>& reach, double max_step) {
  double motion = 0.0;
  for (Eigen::Index q = 0; q < a.size(); ++q) motion += std::abs(b[q] - a[q]) * reach[q];
  return std::max(1, static_cast<int>(std::ceil(motion / max_step)));
}

// The planning subspace: OMPL states hold the active joints; the rest keep the start's values.
struct Subspace {
  Eigen::VectorXd base;       // full configuration (the start)
  std::vector<int> joints;    // active stacked indices
  std::vector<double> reach;  // per active joint

  Eigen::VectorXd full(const ob::State* state) const {
    const auto* values = state->as<ob::RealVectorStateSpace::StateType>()->values;
    Eigen::VectorXd q = base;
    for (std::size_t i = 0; i < joints.size(); ++i) q[joints[i]] = values[i];
    return q;
  }
  Eigen::VectorXd active(const ob::State* state) const {
    const auto* values = state->as<ob::RealVectorStateSpace::StateType>()->values;
    return Eigen::Map<const Eigen::VectorXd>(values, static_cast<Eigen::Index>(joints.size()));
  }
};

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

}  // namespace

bool sphereStateValid(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field,
                      const Eigen::VectorXd& q) {
  // A workspace per check keeps this free of shared state (it costs far less than the check).
  const auto ws = std::make_unique<robot::KinematicsWorkspace>(robot.robot());
  robot::forwardKinematics(robot.robot(), *ws, q);
  const auto spheres = robot.spheres().spheres();
  auto centre = [&](int k) {
    const auto& s = spheres[static_cast<std::size_t>(k)];
    return Eigen::Vector3d(ws->X_WL(s.link) * s.sphere.center);
  };
  for (int k : robot.obstacleSpheres()) {
    if (field.distance(centre(k)) - field.interpolationBound() < robot.radius(k)) return false;
  }
  for (const auto& p : robot.pairs()) {
    const Eigen::Vector3d ba = ws->X_WL(p.link_a) * robot.boundCenter(p.link_a);
    const Eigen::Vector3d bb = ws->X_WL(p.link_b) * robot.boundCenter(p.link_b);
    if ((ba - bb).norm() >= robot.boundRadius(p.link_a) + robot.boundRadius(p.link_b)) continue;
    for (int s = p.first_a; s < p.first_a + p.count_a; ++s) {
      const Eigen::Vector3d cs = centre(s);
      for (int t = p.first_b; t < p.first_b + p.count_b; ++t) {
        if ((cs - centre(t)).norm() < robot.radius(s) + robot.radius(t)) return false;
      }
    }
  }
  return true;
}

std::string sphereConflict(const costs::RobotCollisionModel& robot,
                           const geometry::DistanceField& field, const Eigen::VectorXd& q) {
  robot::KinematicsWorkspace ws(robot.robot());
  robot::forwardKinematics(robot.robot(), ws, q);
  const auto spheres = robot.spheres().spheres();
  const auto links = robot.robot().links();
  auto centre = [&](int k) {
    const auto& s = spheres[static_cast<std::size_t>(k)];
    return Eigen::Vector3d(ws.X_WL(s.link) * s.sphere.center);
  };
  double deepest = 0.0;
  std::string text;
  for (int k : robot.obstacleSpheres()) {
    const double depth = robot.radius(k) - (field.distance(centre(k)) - field.interpolationBound());
    if (depth > deepest) {
      deepest = depth;
      text = links[spheres[static_cast<std::size_t>(k)].link].name + " reaches " +
             std::to_string(depth) + " m into the scene";
    }
  }
  for (const auto& p : robot.pairs()) {
    for (int s = p.first_a; s < p.first_a + p.count_a; ++s) {
      for (int t = p.first_b; t < p.first_b + p.count_b; ++t) {
        const double depth = robot.radius(s) + robot.radius(t) - (centre(s) - centre(t)).norm();
        if (depth > deepest) {
          deepest = depth;
          text = links[p.link_a].name + " overlaps " + links[p.link_b].name + " by " +
                 std::to_string(depth) + " m";
        }
      }
    }
  }
  return text;
}

RrtResult rrtConnect(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field,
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
  const std::vector<double> full_reach = reachPerJoint(model);
  Subspace sub{start, joints, {}};
  for (int j : joints) sub.reach.push_back(full_reach[static_cast<std::size_t>(j)]);
  const auto n = static_cast<unsigned>(joints.size());
  static std::once_flag seeded;
  std::call_once(seeded, [&] {
    ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
    ompl::RNG::setSeed(options.seed);
  });

  const auto begin = std::chrono::steady_clock::now();
  auto space = std::make_shared<ob::RealVectorStateSpace>(n);
  ob::RealVectorBounds bounds(n);
  for (unsigned i = 0; i < n; ++i) {
    bounds.setLow(i, model.actuatedJoint(joints[i]).limits.lower);
    bounds.setHigh(i, model.actuatedJoint(joints[i]).limits.upper);
  }
  space->setBounds(bounds);
  og::SimpleSetup setup(space);
  const ob::SpaceInformationPtr si = setup.getSpaceInformation();
  setup.setStateValidityChecker([&robot, &field, &sub](const ob::State* state) {
    return sphereStateValid(robot, field, sub.full(state));
  });
  si->setMotionValidator(std::make_shared<DenseMotionValidator>(si, sub, options.max_step_m));
  ob::ScopedState<ob::RealVectorStateSpace> s(space), g(space);
  for (unsigned i = 0; i < n; ++i) {
    s[i] = start[joints[i]];
    g[i] = goal[joints[i]];
  }
  setup.setStartAndGoalStates(s, g);
  auto planner = std::make_shared<og::RRTConnect>(si);
  if (options.range > 0.0) planner->setRange(options.range);
  planner->setNearestNeighbors<ompl::NearestNeighborsLinear>();
  setup.setPlanner(planner);
  setup.setup();

  RrtResult result;
  const ob::PlannerStatus status = setup.solve(options.time_limit_s);
  result.status = status.asString();
  result.success = status == ob::PlannerStatus::EXACT_SOLUTION;
  if (result.success) {
    og::PathGeometric& path = setup.getSolutionPath();
    // Light simplification: OMPL's vertex reduction and random shortcuts (checked with the same
    // dense motion validator), then the deterministic pass below.
    og::PathSimplifier simplifier(si);
    simplifier.reduceVertices(path);
    simplifier.shortcutPath(path);
    std::vector<Eigen::VectorXd> raw;
    for (unsigned i = 0; i < static_cast<unsigned>(path.getStateCount()); ++i) {
      raw.push_back(sub.full(path.getState(i)));
    }
    // Light, deterministic shortcutting: from each kept waypoint jump to the farthest one that
    // can be reached directly.
    std::size_t i = 0;
    result.path.push_back(raw.front());
    while (i + 1 < raw.size()) {
      std::size_t j = raw.size() - 1;
      while (j > i + 1 &&
             !motionValid(robot, field, raw[i], raw[j], full_reach, options.max_step_m)) {
        --j;
      }
      result.path.push_back(raw[j]);
      i = j;
    }
  }
  result.planning_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin).count();
  return result;
}

std::vector<Eigen::VectorXd> resamplePath(const std::vector<Eigen::VectorXd>& path,
                                          int support_states, double duration_s) {
  if (path.size() < 2 || support_states < 2 || !(duration_s > 0.0)) {
    throw std::invalid_argument("resamplePath: need 2 waypoints, 2 states and a duration");
  }
  const auto dof = path.front().size();
  std::vector<double> arc{0.0};
  for (std::size_t i = 1; i < path.size(); ++i)
    arc.push_back(arc.back() + (path[i] - path[i - 1]).norm());
  const double length = arc.back();
  std::vector<Eigen::VectorXd> states;
  for (int n = 0; n < support_states; ++n) {
    const double s = length * n / (support_states - 1);
    std::size_t i = 1;
    while (i + 1 < path.size() && arc[i] < s) ++i;
    const double segment = arc[i] - arc[i - 1];
    const double f = segment > 0.0 ? std::clamp((s - arc[i - 1]) / segment, 0.0, 1.0) : 0.0;
    Eigen::VectorXd x(2 * dof);
    x.head(dof) = path[i - 1] + f * (path[i] - path[i - 1]);
    const bool end = n == 0 || n == support_states - 1;
    x.tail(dof) = end || segment <= 0.0
                      ? Eigen::VectorXd::Zero(dof)
                      : Eigen::VectorXd((path[i] - path[i - 1]) / segment * (length / duration_s));
    states.push_back(x);
  }
  return states;
}

}  // namespace cast::planning
