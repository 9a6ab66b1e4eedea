#include "cast/planning/pipeline.hpp"

#include <chrono>
#include <sstream>
#include <stdexcept>

namespace cast::planning {
namespace {

double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

}  // namespace

const char* planStatusName(PlanStatus status) {
  switch (status) {
    case PlanStatus::kSucceeded: return "SUCCEEDED";
    case PlanStatus::kPlanningFailed: return "PLANNING_FAILED";
    case PlanStatus::kInvalidMotionPlan: return "INVALID_MOTION_PLAN";
    case PlanStatus::kStartStateInCollision: return "START_STATE_IN_COLLISION";
    case PlanStatus::kGoalInCollision: return "GOAL_IN_COLLISION";
    case PlanStatus::kNoIkSolution: return "NO_IK_SOLUTION";
  }
  return "UNKNOWN";
}

PlanResult planMotion(const GpmpProblem& scene, const MeshCertifier& certifier,
                      const Eigen::VectorXd& start, const std::map<std::string, GroupGoal>& goals,
                      const PlanOptions& options) {
  const auto begin = std::chrono::steady_clock::now();
  const costs::RobotCollisionModel& robot = *scene.robot;
  const robot::RobotModel& model = robot.robot();
  PlanResult result;
  auto finish = [&](PlanStatus status, std::string message) {
    result.status = status;
    result.message = std::move(message);
    result.timing.total_ms = msSince(begin);
    return result;
  };
  if (start.size() != model.dof()) {
    throw std::invalid_argument("plan: expected a start of " + std::to_string(model.dof()) +
                                " joint values");
  }
  if (!model.withinLimits(start)) {
    return finish(PlanStatus::kStartStateInCollision, "the start is outside the joint limits");
  }
  if (!sphereStateValid(robot, *scene.field, start)) {
    return finish(PlanStatus::kStartStateInCollision, "the start configuration is in collision");
  }

  // Goal configuration: configurations as given, tool frames by IK (collision-free).
  const auto ik_start = std::chrono::steady_clock::now();
  Eigen::VectorXd goal = start;
  for (const auto& [name, target] : goals) {
    const robot::Group* group = model.findGroup(name);
    if (group == nullptr) throw std::invalid_argument("plan: unknown group '" + name + "'");
    if (target.configuration) {
      if (target.configuration->size() != static_cast<Eigen::Index>(group->q_indices.size())) {
        throw std::invalid_argument("plan: goal of group '" + name + "' needs " +
                                    std::to_string(group->q_indices.size()) + " joint values");
      }
      for (std::size_t i = 0; i < group->q_indices.size(); ++i) {
        goal[group->q_indices[i]] = (*target.configuration)[static_cast<Eigen::Index>(i)];
      }
    }
  }
  for (const auto& [name, target] : goals) {
    if (!target.tcp_frame) continue;
    const robot::Tool* tool = model.findToolOfGroup(name);
    if (tool == nullptr) throw std::invalid_argument("plan: group '" + name + "' has no tool");
    const IkResult ik =
        solveIk(model, *tool, *target.tcp_frame, goal, options.ik,
                [&](const Eigen::VectorXd& q) { return sphereStateValid(robot, *scene.field, q); });
    if (!ik.success) {
      std::ostringstream text;
      text << "no collision-free IK solution for " << name << " (best residual "
           << ik.position_error_m << " m, " << ik.angle_error_rad << " rad)";
      result.timing.ik_ms = msSince(ik_start);
      return finish(PlanStatus::kNoIkSolution, text.str());
    }
    goal = ik.q;
  }
  result.goal = goal;
  result.timing.ik_ms = msSince(ik_start);
  if (!model.withinLimits(goal) || !sphereStateValid(robot, *scene.field, goal)) {
    return finish(PlanStatus::kGoalInCollision, "the goal configuration is in collision");
  }

  const auto seed_start = std::chrono::steady_clock::now();
  const RrtResult seed = rrtConnect(robot, *scene.field, start, goal, options.rrt);
  result.timing.seed_ms = msSince(seed_start);
  if (!seed.success) return finish(PlanStatus::kPlanningFailed, "RRT-Connect: " + seed.status);

  GpmpProblem problem = scene;
  problem.start = start;
  problem.goal = goal;
  problem.initial = resamplePath(seed.path, options.gpmp.support_states, options.gpmp.duration_s);
  GpmpOptions gpmp = options.gpmp;
  for (int attempt = 0; attempt < options.attempts; ++attempt) {
    const auto optimize_start = std::chrono::steady_clock::now();
    const GpmpResult optimized = optimizeTrajectory(problem, gpmp);
    result.timing.optimize_ms += msSince(optimize_start);
    result.iterations += static_cast<int>(optimized.iterations.size());
    if (optimized.status == graph::OptimizerStatus::kFailed) break;
    result.trajectory = timeParameterize(model, optimized.states, optimized.dt, options.timing);
    result.sphere_clearance = sphereClearance(robot, *scene.field, optimized.states, optimized.dt,
                                              4 * gpmp.interpolation);
    const auto certify_start = std::chrono::steady_clock::now();
    result.certificate = certifier.certify(result.trajectory, options.certify);
    result.timing.certify_ms += msSince(certify_start);
    if (result.certificate.collision_free) {
      const double achieved = result.certificate.obstacle.distance_m;
      if (achieved < options.clearance_m) {
        std::ostringstream text;
        text << "obstacle clearance " << achieved << " m is below the target "
             << options.clearance_m << " m (at t = " << result.certificate.obstacle.time_s << " s, "
             << result.certificate.obstacle.link << " to '" << result.certificate.obstacle.other
             << "')";
        result.warnings.push_back(text.str());
      }
      return finish(PlanStatus::kSucceeded, "");
    }
    // Not free: stronger collision weights, from the seed again.
    gpmp.sigma_obstacle *= 0.5;
    gpmp.sigma_self *= 0.5;
  }
  result.trajectory = {};
  return finish(PlanStatus::kInvalidMotionPlan, result.certificate.violation.empty()
                                                    ? "the optimizer failed"
                                                    : result.certificate.violation);
}

}  // namespace cast::planning
