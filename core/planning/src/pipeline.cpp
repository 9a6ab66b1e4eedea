#include "cast/planning/pipeline.hpp"

#include "pipeline_internal.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

namespace cast::planning {
namespace {

using internal::Clock;
using internal::msSince;
using internal::StageStatus;

// The candidate of an optimization: the end priors hold the ends within sigma_fixed, the answer
// starts and ends exactly. The optimizer's velocity states are only loosely tied to its positions
// (the GP prior is weak next to the collision costs): the timed path takes its knot velocities
// from the positions, so that it accelerates only where the path bends.
std::vector<Eigen::VectorXd> candidateStates(const GpmpResult& optimized,
                                             const Eigen::VectorXd& start,
                                             const Eigen::VectorXd& goal) {
  const Eigen::Index dof = start.size();
  std::vector<Eigen::VectorXd> states = optimized.states;
  states.front().setZero();
  states.front().head(dof) = start;
  states.back().setZero();
  states.back().head(dof) = goal;
  return velocitiesFromPositions(std::move(states), optimized.dt);
}

// The record of what an attempt optimized (the graph execution rebuilds, and the cost report)
// and the attempt schedule: records `optimized` in `result` with the attempt's sigmas, then
// scales every cost term's sigma by its attempt scale for the next attempt (cost_terms.hpp: the
// collision terms' halved, weights 4x).
void recordAndStrengthenForNextAttempt(const GpmpResult& optimized,
                                       const std::vector<Eigen::VectorXd>& states,
                                       const std::vector<int>& fixed, GpmpOptions& gpmp,
                                       PlanResult& result) {
  result.optimized = {states, gpmp.sigmas, fixed};
  result.initial_costs = optimized.initial_terms;
  result.final_costs = optimized.final_terms;
  gpmp.sigmas = gpmp.sigmas.strengthened();
}

// Whether a certified attempt ends the attempts: it meets the clearance target, or its closest
// point is where the optimizer's margin grows from a close start or goal, which weights cannot
// help (the support state nearest the closest point, by its share of the duration).
bool noFurtherAttemptHelps(const PlanResult& attempt, const GpmpResult& optimized,
                           const GpmpOptions& gpmp, double clearance_m) {
  const MeshClearance& closest = attempt.certificate.obstacle;
  const double at =
      std::clamp(closest.time_s / std::max(attempt.trajectory.duration_s, 1e-9), 0.0, 1.0);
  const auto nearest = static_cast<std::size_t>(
      std::lround(at * static_cast<double>(optimized.obstacle_margins.size() - 1)));
  const bool end_limited = optimized.obstacle_margins[nearest] < gpmp.epsilon_obstacle_m;
  return closest.distance_m >= clearance_m || end_limited;
}

// What the optimization attempts gave: the certified result with the best obstacle clearance,
// or the last violation. `status` is not kSucceeded when an attempt ended the plan (a trajectory
// too long to sample).
struct AttemptsStage {
  StageStatus status;
  std::optional<PlanResult> best;
  std::string violation = "the optimizer failed";
};

// The optimize -> time -> certify attempts, each from the seed with the collision weights of
// its turn, until one is good enough, the optimizer fails, or the plan's termination stops them.
// `result` accumulates the stages' times and iterations and holds the last attempt.
AttemptsStage optimizeAttempts(const MotionScene& scene, const GpmpProblem& problem,
                               const PlanOptions& options, const Termination& plan,
                               PlanResult& result) {
  const robot::RobotModel& model = problem.robot->robot();
  GpmpOptions gpmp = options.gpmp;
  gpmp.optimizer.termination |= plan;
  const CertifyOptions certify = internal::certifyOptions(options, plan);
  AttemptsStage stage;
  const double per_attempt = 0.8 / std::max(options.attempts, 1);
  for (int attempt = 0; attempt < options.attempts && !plan.stopping(); ++attempt) {
    if (options.progress) options.progress("optimize", 0.2 + per_attempt * attempt);
    const auto optimize_start = Clock::now();
    const GpmpResult optimized = optimizeTrajectory(problem, gpmp);
    result.timing.optimize_ms += msSince(optimize_start);
    result.iterations += static_cast<int>(optimized.iterations.size());
    if (optimized.status == graph::OptimizerStatus::kFailed ||
        optimized.status == graph::OptimizerStatus::kCancelled) {
      break;
    }
    if (plan.stopping()) {  // nothing more to time or certify (TIMED_OUT or PREEMPTED below)
      stage.violation = "stopped after the optimization";
      break;
    }
    const std::vector<Eigen::VectorXd> states =
        candidateStates(optimized, problem.start, problem.goal);
    stage.status =
        internal::timePlan(model, states, optimized.dt, options.timing, result.trajectory);
    if (!stage.status.ok()) return stage;
    recordAndStrengthenForNextAttempt(optimized, states, problem.fixed_joints, gpmp, result);
    result.sphere_clearance = sphereClearance(*problem.robot, *problem.field, states, optimized.dt,
                                              4 * optimized.interpolation + 3);
    if (options.progress) options.progress("certify", 0.2 + per_attempt * (attempt + 0.75));
    internal::CertifyStage certified =
        internal::certifyTrajectory(scene, result.trajectory, certify);
    result.timing.certify_ms += certified.ms;
    result.certificate = std::move(certified.certificate);
    if (!result.certificate.passed()) {
      stage.violation = result.certificate.violation;
      // Stronger sphere weights cannot part links of one arm that the spheres do not see.
      if (result.certificate.arm.distance_m <= 0.0) break;
      continue;
    }
    if (!stage.best ||
        result.certificate.obstacle.distance_m > stage.best->certificate.obstacle.distance_m) {
      stage.best = result;
    }
    if (noFurtherAttemptHelps(result, optimized, gpmp, options.clearance_m)) break;
  }
  return stage;
}

// How the attempts end the plan: cancelled, the best certified result (a warning when it misses
// the clearance target), out of time, or the last violation. `result` becomes the answer.
StageStatus attemptsOutcome(AttemptsStage attempts, const PlanOptions& options,
                            const Termination& plan, PlanResult& result) {
  if (plan.cancelled()) {
    result.trajectory = {};
    return {PlanStatus::kPreempted, "cancelled"};
  }
  if (attempts.best) {
    const PlanResult::Timing timing = result.timing;
    const int iterations = result.iterations;
    result = std::move(*attempts.best);
    result.timing = timing;
    result.iterations = iterations;
    if (result.certificate.obstacle.distance_m < options.clearance_m) {
      result.warnings.push_back(
          internal::clearanceWarning(result.certificate, options.clearance_m));
    }
    if (!result.certificate.cable_contact.empty()) {
      result.warnings.push_back(
          "cable contact (reported, not enforced: \"cable_contact_fails\": false): " +
          result.certificate.cable_contact);
    }
    return {};
  }
  result.trajectory = {};
  if (plan.pastDeadline()) {
    return {PlanStatus::kTimedOut,
            "no certified trajectory within the time limit (" + attempts.violation + ")"};
  }
  return {PlanStatus::kInvalidMotionPlan, attempts.violation};
}

}  // namespace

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

namespace {

// `result` as a stage ended the plan that began at `begin`: its status, message and total time.
PlanResult finished(PlanResult& result, StageStatus status, Clock::time_point begin) {
  result.status = status.status;
  result.message = std::move(status.message);
  result.timing.total_ms = msSince(begin);
  return result;
}

}  // namespace

PlanResult planMotion(const MotionScene& scene, const Eigen::VectorXd& start,
                      const std::map<std::string, GroupGoal>& goals, const PlanOptions& options) {
  internal::checkScene(scene);
  if (options.require_cable && options.gpmp.cable &&
      (!scene.cables || scene.cables->curves.empty())) {
    throw std::invalid_argument("cable: robot '" + scene.robot->robot().name() +
                                "' has no cable models, so its cables cannot be kept clear; "
                                "omit cable or set it to false");
  }
  const auto begin = Clock::now();
  const Termination plan = internal::planTermination(options, begin);
  const costs::RobotCollisionModel& robot = *scene.robot;
  const robot::RobotModel& model = robot.robot();
  PlanResult result;
  auto finish = [&](StageStatus status) { return finished(result, std::move(status), begin); };
  auto report = [&](const char* stage, double fraction) {
    if (options.progress) options.progress(stage, fraction);
  };
  if (start.size() != model.dof()) {
    throw std::invalid_argument("plan: expected a start of " + std::to_string(model.dof()) +
                                " joint values");
  }
  if (StageStatus valid = internal::validateStart(robot, *scene.field, start); !valid.ok()) {
    return finish(std::move(valid));
  }
  const internal::JointSplit joints = internal::splitJoints(model, goals);

  report("ik", 0.0);
  internal::GoalStage ik = internal::solveGoal(scene, start, goals, options.ik);
  result.timing.ik_ms = ik.ms;
  if (!ik.status.ok()) return finish(std::move(ik.status));
  result.goal = ik.goal;
  if (StageStatus valid =
          internal::validateGoal(robot, *scene.field, ik.goal, scene.certifier.get());
      !valid.ok()) {
    return finish(std::move(valid));
  }

  if (!plan.cancelled()) report("seed", 0.1);
  internal::SeedStage seed =
      internal::seedPath(scene, start, ik.goal, joints.active, options, plan);
  result.timing.seed_ms = seed.ms;
  result.timing.search_ms = seed.rrt.search_ms;
  if (!seed.status.ok()) return finish(std::move(seed.status));
  result.seed_length = pathLength(seed.rrt.path);

  const GpmpProblem problem{
      scene.robot,
      scene.field,
      start,
      ik.goal,
      resamplePath(seed.rrt.path, options.gpmp.support_states, options.gpmp.duration_s),
      joints.fixed,
      scene.cables};
  AttemptsStage attempts = optimizeAttempts(scene, problem, options, plan, result);
  if (!attempts.status.ok()) return finish(std::move(attempts.status));
  StageStatus outcome = attemptsOutcome(std::move(attempts), options, plan, result);
  if (outcome.status != PlanStatus::kInvalidMotionPlan || plan.stopping()) {
    return finish(std::move(outcome));
  }
  // Every attempt from this seed broke the certificate (a contact the spheres do not model, such
  // as a wrist folded onto its forearm): once more from another RRT seed whose path also keeps
  // each arm's own links apart on their meshes.
  PlanOptions reseeded = options;
  reseeded.rrt.seed = options.rrt.seed * 2654435761u + 1u;
  const MeshCertifier* certifier = scene.certifier.get();
  reseeded.rrt.also_valid = [certifier](const Eigen::VectorXd& q) {
    return certifier->armContact(q).empty();
  };
  internal::SeedStage again =
      internal::seedPath(scene, start, ik.goal, joints.active, reseeded, plan);
  result.timing.seed_ms += again.ms;
  result.timing.search_ms += again.rrt.search_ms;
  if (!again.status.ok()) return finish(std::move(outcome));
  GpmpProblem second = problem;
  second.initial =
      resamplePath(again.rrt.path, options.gpmp.support_states, options.gpmp.duration_s);
  AttemptsStage retried = optimizeAttempts(scene, second, reseeded, plan, result);
  if (!retried.status.ok()) return finish(std::move(retried.status));
  StageStatus second_outcome = attemptsOutcome(std::move(retried), reseeded, plan, result);
  result.seed_length = pathLength(again.rrt.path);
  if (second_outcome.status != PlanStatus::kInvalidMotionPlan) {
    return finish(std::move(second_outcome));
  }
  // The optimizer bent that seed back into the contact: the seed itself, timed and certified
  // (valid on the spheres and apart on the arms' meshes by construction, but not optimized).
  if (plan.stopping() || second.initial.size() < 2) return finish(std::move(outcome));
  const double dt = options.gpmp.duration_s / static_cast<double>(second.initial.size() - 1);
  const std::vector<Eigen::VectorXd> states = velocitiesFromPositions(second.initial, dt);
  if (!internal::timePlan(model, states, dt, options.timing, result.trajectory).ok()) {
    return finish(std::move(outcome));
  }
  internal::CertifyStage certified = internal::certifyTrajectory(
      scene, result.trajectory, internal::certifyOptions(reseeded, plan));
  result.timing.certify_ms += certified.ms;
  result.certificate = std::move(certified.certificate);
  if (!result.certificate.passed()) return finish(std::move(outcome));
  result.optimized = {states, options.gpmp.sigmas, joints.fixed};
  result.sphere_clearance = sphereClearance(robot, *scene.field, states, dt, 3);
  result.warnings.push_back(
      "the optimized trajectories folded an arm onto itself (a contact of its own links that the "
      "spheres do not model); this is the RRT seed, certified but not optimized");
  AttemptsStage seed_only;
  seed_only.best = result;
  return finish(attemptsOutcome(std::move(seed_only), reseeded, plan, result));
}

PlanResult scriptedMotion(const MotionScene& scene, const Eigen::VectorXd& start, int joint,
                          double delta, const PlanOptions& options) {
  internal::checkScene(scene);
  const auto begin = Clock::now();
  const Termination plan = internal::planTermination(options, begin);
  const robot::RobotModel& model = scene.robot->robot();
  if (start.size() != model.dof() || joint < 0 || joint >= model.dof()) {
    throw std::invalid_argument("scripted move: wrong start size or joint index");
  }
  PlanResult result;
  auto finish = [&](StageStatus status) { return finished(result, std::move(status), begin); };
  if (!model.withinLimits(start)) {
    return finish({PlanStatus::kStartStateInCollision, "the start is outside the joint limits"});
  }
  Eigen::VectorXd goal = start;
  goal[joint] += delta;
  result.goal = goal;
  if (!model.withinLimits(goal)) {
    return finish({PlanStatus::kGoalInCollision,
                   "the move ends outside the limits of " + model.actuatedJoint(joint).name});
  }
  const int dof = model.dof();
  Eigen::VectorXd a = Eigen::VectorXd::Zero(2 * dof);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(2 * dof);
  a.head(dof) = start;
  b.head(dof) = goal;
  if (StageStatus timed = internal::timePlan(model, {a, b}, 1.0, options.timing, result.trajectory);
      !timed.ok()) {
    return finish(std::move(timed));
  }
  result.sphere_clearance = sphereClearance(*scene.robot, *scene.field, {a, b}, 1.0, 20);
  internal::CertifyStage certified = internal::certifyTrajectory(
      scene, result.trajectory, internal::certifyOptions(options, plan));
  result.certificate = std::move(certified.certificate);
  result.timing.certify_ms = certified.ms;
  if (!certified.status.ok()) result.trajectory = {};
  return finish(std::move(certified.status));
}

}  // namespace cast::planning
