#include "cast/planning/pipeline.hpp"

#include "pipeline_internal.hpp"

#include <algorithm>
#include <chrono>
#include <sstream>
#include <stdexcept>

namespace cast::planning {
namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Links declared to meet only each other (bridges on one rail) cannot pass each other: a goal
// they would have to pass through each other to reach is no goal. Checked on the straight joint
// motion from the start, their spheres only.
bool keepsRailOrder(const costs::RobotCollisionModel& robot, const Eigen::VectorXd& start,
                    const Eigen::VectorXd& goal) {
  const robot::RobotModel& model = robot.robot();
  std::vector<const costs::RobotCollisionModel::LinkPair*> rails;
  for (const auto& pair : robot.pairs()) {
    if (!model.links()[pair.link_a].only_meets.empty() &&
        !model.links()[pair.link_b].only_meets.empty()) {
      rails.push_back(&pair);
    }
  }
  if (rails.empty()) return true;
  robot::KinematicsWorkspace ws(model);
  const auto spheres = robot.spheres().spheres();
  constexpr int kSteps = 32;
  for (int s = 0; s <= kSteps; ++s) {
    robot::forwardKinematics(model, ws, start + (goal - start) * (static_cast<double>(s) / kSteps));
    for (const auto* p : rails) {
      for (int a = p->first_a; a < p->first_a + p->count_a; ++a) {
        const auto& sa = spheres[static_cast<std::size_t>(a)];
        const Eigen::Vector3d ca = ws.X_WL(sa.link) * sa.sphere.center;
        for (int b = p->first_b; b < p->first_b + p->count_b; ++b) {
          const auto& sb = spheres[static_cast<std::size_t>(b)];
          if ((ca - ws.X_WL(sb.link) * sb.sphere.center).norm() <
              sa.sphere.radius + sb.sphere.radius) {
            return false;
          }
        }
      }
    }
  }
  return true;
}

}  // namespace

namespace internal {

RrtOptions seedOptions(const PlanOptions& options, std::chrono::steady_clock::time_point deadline) {
  RrtOptions rrt = options.rrt;
  const double remaining =
      std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
  rrt.time_limit_s =
      std::max(0.0, remaining - std::min(kLaterStagesShare * options.time_limit_s,
                                         kLaterStagesMax_s));
  rrt.termination = {deadline, options.cancel};
  return rrt;
}

}  // namespace internal

const char* planStatusName(PlanStatus status) {
  switch (status) {
    case PlanStatus::kSucceeded: return "SUCCEEDED";
    case PlanStatus::kPlanningFailed: return "PLANNING_FAILED";
    case PlanStatus::kInvalidMotionPlan: return "INVALID_MOTION_PLAN";
    case PlanStatus::kTimedOut: return "TIMED_OUT";
    case PlanStatus::kPreempted: return "PREEMPTED";
    case PlanStatus::kStartStateInCollision: return "START_STATE_IN_COLLISION";
    case PlanStatus::kGoalInCollision: return "GOAL_IN_COLLISION";
    case PlanStatus::kNoIkSolution: return "NO_IK_SOLUTION";
  }
  return "UNKNOWN";
}

PlanResult planMotion(const MotionScene& scene, const Eigen::VectorXd& start,
                      const std::map<std::string, GroupGoal>& goals, const PlanOptions& options) {
  internal::checkScene(scene);
  const auto begin = Clock::now();
  const auto deadline = internal::planDeadline(options, begin);
  const costs::RobotCollisionModel& robot = *scene.robot;
  const geometry::DistanceField& field = *scene.field;
  const robot::RobotModel& model = robot.robot();
  PlanResult result;
  auto finish = [&](PlanStatus status, std::string message) {
    result.status = status;
    result.message = std::move(message);
    result.timing.total_ms = msSince(begin);
    return result;
  };
  auto cancelled = [&] { return options.cancel != nullptr && options.cancel->load(); };
  auto report = [&](const char* stage, double fraction) {
    if (options.progress) options.progress(stage, fraction);
  };
  if (start.size() != model.dof()) {
    throw std::invalid_argument("plan: expected a start of " + std::to_string(model.dof()) +
                                " joint values");
  }
  if (!model.withinLimits(start)) {
    return finish(PlanStatus::kStartStateInCollision, "the start is outside the joint limits");
  }
  if (!sphereStateValid(robot, field, start)) {
    return finish(PlanStatus::kStartStateInCollision, "the start configuration is in collision: " +
                                                          sphereConflict(robot, field, start));
  }

  // The joints that move: those of the goal's groups.
  std::vector<int> active;
  for (const auto& [name, target] : goals) {
    const robot::Group* group = model.findGroup(name);
    if (group == nullptr) throw std::invalid_argument("plan: unknown group '" + name + "'");
    active.insert(active.end(), group->q_indices.begin(), group->q_indices.end());
  }
  std::sort(active.begin(), active.end());
  active.erase(std::unique(active.begin(), active.end()), active.end());
  std::vector<int> fixed;
  for (int j = 0; j < model.dof(); ++j) {
    if (!std::binary_search(active.begin(), active.end(), j)) fixed.push_back(j);
  }

  // Goal configuration: configurations as given, tool frames by IK (collision-free).
  report("ik", 0.0);
  const auto ik_start = Clock::now();
  Eigen::VectorXd goal = start;
  for (const auto& [name, target] : goals) {
    const robot::Group* group = model.findGroup(name);
    if (!target.configuration) continue;
    if (target.configuration->size() != static_cast<Eigen::Index>(group->q_indices.size())) {
      throw std::invalid_argument("plan: goal of group '" + name + "' needs " +
                                  std::to_string(group->q_indices.size()) + " joint values");
    }
    for (std::size_t i = 0; i < group->q_indices.size(); ++i) {
      goal[group->q_indices[i]] = (*target.configuration)[static_cast<Eigen::Index>(i)];
    }
  }
  for (const auto& [name, target] : goals) {
    if (!target.tcp_frame) continue;
    const robot::Tool* tool = model.findToolOfGroup(name);
    if (tool == nullptr) throw std::invalid_argument("plan: group '" + name + "' has no tool");
    IkOptions ik_options = options.ik;
    if (!target.joint_bounds.empty()) {
      ik_options.lower = model.lowerLimits();
      ik_options.upper = model.upperLimits();
      for (const auto& [joint, range] : target.joint_bounds) {
        if (joint < 0 || joint >= model.dof() || !(range.first <= range.second)) {
          throw std::invalid_argument("plan: bad joint bounds for group '" + name + "'");
        }
        ik_options.lower[joint] = std::max(ik_options.lower[joint], range.first);
        ik_options.upper[joint] = std::min(ik_options.upper[joint], range.second);
      }
    }
    const IkResult ik =
        solveIk(model, *tool, *target.tcp_frame, goal, ik_options, [&](const Eigen::VectorXd& q) {
          return sphereStateValid(robot, field, q) && keepsRailOrder(robot, start, q) &&
                 scene.certifier->armContact(q).empty();
        });
    if (!ik.success) {
      std::ostringstream text;
      text << "no collision-free IK solution for " << name << " (best residual "
           << ik.position_error_m << " m, " << ik.angle_error_rad << " rad)";
      const bool reached = ik.position_error_m <= ik_options.position_tolerance_m &&
                           ik.angle_error_rad <= ik_options.angle_tolerance_rad;
      if (reached)
        text << "; the closest solution collides: " << sphereConflict(robot, field, ik.q);
      result.timing.ik_ms = msSince(ik_start);
      return finish(PlanStatus::kNoIkSolution, text.str());
    }
    goal = ik.q;
  }
  result.goal = goal;
  result.timing.ik_ms = msSince(ik_start);
  if (!model.withinLimits(goal)) {
    return finish(PlanStatus::kGoalInCollision, "the goal is outside the joint limits");
  }
  if (!sphereStateValid(robot, field, goal)) {
    return finish(PlanStatus::kGoalInCollision,
                  "the goal configuration is in collision: " + sphereConflict(robot, field, goal));
  }
  if (const std::string contact = scene.certifier->armContact(goal); !contact.empty()) {
    return finish(PlanStatus::kGoalInCollision,
                  "the goal configuration is in collision: " + contact);
  }

  if (cancelled()) return finish(PlanStatus::kPreempted, "cancelled before the RRT seed");
  report("seed", 0.1);
  const auto seed_start = Clock::now();
  const RrtOptions rrt = internal::seedOptions(options, deadline);
  const RrtResult seed = rrtConnect(robot, field, start, goal, rrt, active);
  result.timing.seed_ms = msSince(seed_start);
  result.timing.search_ms = seed.search_ms;
  if (!seed.success) {
    if (cancelled()) return finish(PlanStatus::kPreempted, "cancelled during the RRT seed");
    const bool out_of_time = msSince(seed_start) >= 1000.0 * rrt.time_limit_s;
    return finish(out_of_time ? PlanStatus::kTimedOut : PlanStatus::kPlanningFailed,
                  "RRT-Connect: " + seed.message);
  }
  result.seed_length = pathLength(seed.path);

  GpmpProblem problem{scene.robot,
                      scene.field,
                      start,
                      goal,
                      resamplePath(seed.path, options.gpmp.support_states, options.gpmp.duration_s),
                      fixed};
  GpmpOptions gpmp = options.gpmp;
  gpmp.optimizer.termination = {deadline, options.cancel};
  const CertifyOptions certify = internal::certifyOptions(options, deadline);
  std::optional<PlanResult> best;  // certified, best obstacle clearance so far
  std::string violation = "the optimizer failed";
  const double per_attempt = 0.8 / std::max(options.attempts, 1);
  for (int attempt = 0; attempt < options.attempts && Clock::now() < deadline && !cancelled();
       ++attempt) {
    report("optimize", 0.2 + per_attempt * attempt);
    const auto optimize_start = Clock::now();
    const GpmpResult optimized = optimizeTrajectory(problem, gpmp);
    result.timing.optimize_ms += msSince(optimize_start);
    result.iterations += static_cast<int>(optimized.iterations.size());
    if (optimized.status == graph::OptimizerStatus::kFailed ||
        optimized.status == graph::OptimizerStatus::kCancelled) {
      break;
    }
    // The end priors hold the ends within sigma_fixed; the answer starts and ends exactly.
    std::vector<Eigen::VectorXd> states = optimized.states;
    states.front().setZero();
    states.front().head(model.dof()) = start;
    states.back().setZero();
    states.back().head(model.dof()) = goal;
    // The optimizer's velocity states are only loosely tied to its positions (the GP prior is
    // weak next to the collision costs): the timed path takes its knot velocities from the
    // positions, so that it accelerates only where the path bends.
    states = velocitiesFromPositions(std::move(states), optimized.dt);
    try {
      result.trajectory = timeParameterize(model, states, optimized.dt, options.timing);
    } catch (const TooManySamples& e) {
      return finish(PlanStatus::kInvalidMotionPlan, e.what());
    }
    result.optimized = {states, gpmp.sigmas, fixed};
    result.initial_costs = optimized.initial_terms;
    result.final_costs = optimized.final_terms;
    result.sphere_clearance =
        sphereClearance(robot, field, states, optimized.dt, 4 * optimized.interpolation + 3);
    report("certify", 0.2 + per_attempt * (attempt + 0.75));
    const auto certify_start = Clock::now();
    result.certificate = scene.certifier->certify(robot, scene.certify, result.trajectory, certify);
    result.timing.certify_ms += msSince(certify_start);
    gpmp.sigmas = gpmp.sigmas.strengthened();
    if (!result.certificate.passed()) {
      violation = result.certificate.violation;
      continue;
    }
    const MeshClearance& closest = result.certificate.obstacle;
    if (!best || closest.distance_m > best->certificate.obstacle.distance_m) best = result;
    // Where the optimizer's margin grows from a close start or goal, weights cannot help (the
    // support state nearest the closest point, by its share of the duration).
    const double at =
        std::clamp(closest.time_s / std::max(result.trajectory.duration_s, 1e-9), 0.0, 1.0);
    const auto nearest = static_cast<std::size_t>(
        std::lround(at * static_cast<double>(optimized.obstacle_margins.size() - 1)));
    const bool end_limited = optimized.obstacle_margins[nearest] < gpmp.epsilon_obstacle_m;
    if (closest.distance_m >= options.clearance_m || end_limited) break;
  }
  if (cancelled()) {
    result.trajectory = {};
    return finish(PlanStatus::kPreempted, "cancelled");
  }
  if (best) {
    const PlanResult::Timing timing = result.timing;
    const int iterations = result.iterations;
    result = *best;
    result.timing = timing;
    result.iterations = iterations;
    if (result.certificate.obstacle.distance_m < options.clearance_m) {
      result.warnings.push_back(
          internal::clearanceWarning(result.certificate, options.clearance_m));
    }
    return finish(PlanStatus::kSucceeded, "");
  }
  result.trajectory = {};
  if (Clock::now() >= deadline) {
    return finish(PlanStatus::kTimedOut,
                  "no certified trajectory within the time limit (" + violation + ")");
  }
  return finish(PlanStatus::kInvalidMotionPlan, violation);
}

PlanResult scriptedMotion(const MotionScene& scene, const Eigen::VectorXd& start, int joint,
                          double delta, const PlanOptions& options) {
  internal::checkScene(scene);
  const auto begin = Clock::now();
  const auto deadline = internal::planDeadline(options, begin);
  const robot::RobotModel& model = scene.robot->robot();
  if (start.size() != model.dof() || joint < 0 || joint >= model.dof()) {
    throw std::invalid_argument("scripted move: wrong start size or joint index");
  }
  PlanResult result;
  auto finish = [&](PlanStatus status, std::string message) {
    result.status = status;
    result.message = std::move(message);
    result.timing.total_ms = msSince(begin);
    return result;
  };
  if (!model.withinLimits(start)) {
    return finish(PlanStatus::kStartStateInCollision, "the start is outside the joint limits");
  }
  Eigen::VectorXd goal = start;
  goal[joint] += delta;
  result.goal = goal;
  if (!model.withinLimits(goal)) {
    return finish(PlanStatus::kGoalInCollision,
                  "the move ends outside the limits of " + model.actuatedJoint(joint).name);
  }
  const int dof = model.dof();
  Eigen::VectorXd a = Eigen::VectorXd::Zero(2 * dof);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(2 * dof);
  a.head(dof) = start;
  b.head(dof) = goal;
  try {
    result.trajectory = timeParameterize(model, {a, b}, 1.0, options.timing);
  } catch (const TooManySamples& e) {
    return finish(PlanStatus::kInvalidMotionPlan, e.what());
  }
  result.sphere_clearance = sphereClearance(*scene.robot, *scene.field, {a, b}, 1.0, 20);
  const auto certify_start = Clock::now();
  result.certificate =
      scene.certifier->certify(*scene.robot, scene.certify, result.trajectory,
                               internal::certifyOptions(options, deadline));
  result.timing.certify_ms = msSince(certify_start);
  if (!result.certificate.passed()) {
    result.trajectory = {};
    return finish(internal::failedCertificateStatus(result.certificate),
                  result.certificate.violation);
  }
  return finish(PlanStatus::kSucceeded, "");
}

}  // namespace cast::planning
