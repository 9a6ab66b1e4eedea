#include "cast/planning/baseline.hpp"

#include "ompl_subspace.hpp"
#include "pipeline_internal.hpp"

#include <ompl/geometric/PathSimplifier.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <string>

namespace cast::planning {
namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

}  // namespace

PlanResult planOmplBaseline(const MotionScene& scene, const Eigen::VectorXd& start,
                            const Eigen::VectorXd& goal, const PlanOptions& options,
                            std::vector<int> joints) {
  namespace ob = ompl::base;
  namespace og = ompl::geometric;
  internal::checkScene(scene);
  const auto begin = Clock::now();
  const costs::RobotCollisionModel& robot = *scene.robot;
  const geometry::DistanceField& field = *scene.field;
  const robot::RobotModel& model = robot.robot();
  if (start.size() != model.dof() || goal.size() != model.dof()) {
    throw std::invalid_argument("OMPL baseline: expected start and goal of " +
                                std::to_string(model.dof()) + " joint values");
  }
  PlanResult result;
  result.goal = goal;
  auto finish = [&](PlanStatus status, std::string message) {
    result.status = status;
    result.message = std::move(message);
    result.timing.total_ms = msSince(begin);
    return result;
  };
  if (!model.withinLimits(start)) {
    return finish(PlanStatus::kStartStateInCollision, "the start is outside the joint limits");
  }
  if (!sphereStateValid(robot, field, start)) {
    return finish(PlanStatus::kStartStateInCollision, "the start configuration is in collision: " +
                                                          sphereConflict(robot, field, start));
  }
  if (!model.withinLimits(goal)) {
    return finish(PlanStatus::kGoalInCollision, "the goal is outside the joint limits");
  }
  if (!sphereStateValid(robot, field, goal)) {
    return finish(PlanStatus::kGoalInCollision,
                  "the goal configuration is in collision: " + sphereConflict(robot, field, goal));
  }

  const auto seed_start = Clock::now();
  const auto deadline = internal::planDeadline(options, begin);
  const RrtOptions rrt = internal::seedOptions(options, deadline);
  internal::SubspaceRrtConnect planner(robot, field, start, goal, rrt, std::move(joints));
  const ob::PlannerStatus status = planner.solve(rrt.time_limit_s, rrt.termination);
  result.timing.seed_ms = result.timing.search_ms = msSince(seed_start);
  if (status != ob::PlannerStatus::EXACT_SOLUTION) {
    const bool out_of_time = msSince(seed_start) >= 1000.0 * rrt.time_limit_s;
    return finish(out_of_time ? PlanStatus::kTimedOut : PlanStatus::kPlanningFailed,
                  "RRT-Connect: no path found in " + std::to_string(msSince(seed_start) / 1000.0) +
                      " s");
  }

  const auto simplify_start = Clock::now();
  og::PathGeometric& path = planner.solutionPath();
  // The seed's simplification up to its own deterministic pass (vertex reduction tries the
  // straight start-goal motion first, which shortcutPath's range ratio never does), then OMPL's
  // smoothing where the pipeline optimizes.
  internal::SeededPathSimplifier simplifier(planner.spaceInformation(), options.rrt.seed);
  simplifier.reduceVertices(path);
  simplifier.shortcutPath(path);
  simplifier.smoothBSpline(path);
  const std::vector<Eigen::VectorXd> waypoints = planner.fullPath(path);
  result.timing.optimize_ms = msSince(simplify_start);
  result.seed_length = pathLength(waypoints);

  const int support_states = options.gpmp.support_states;
  const double dt = options.gpmp.duration_s / (support_states - 1);
  const std::vector<Eigen::VectorXd> states =
      velocitiesFromPositions(resamplePath(waypoints, support_states, options.gpmp.duration_s), dt);
  try {
    result.trajectory = timeParameterize(model, states, dt, options.timing);
  } catch (const TooManySamples& e) {
    return finish(PlanStatus::kInvalidMotionPlan, e.what());
  }
  result.sphere_clearance =
      sphereClearance(robot, field, states, dt, 4 * options.gpmp.interpolation);
  const auto certify_start = Clock::now();
  result.certificate = scene.certifier->certify(robot, scene.certify, result.trajectory,
                                                internal::certifyOptions(options, deadline));
  result.timing.certify_ms = msSince(certify_start);
  if (!result.certificate.passed()) {
    result.trajectory = {};
    return finish(internal::failedCertificateStatus(result.certificate),
                  result.certificate.violation);
  }
  if (result.certificate.obstacle.distance_m < options.clearance_m) {
    result.warnings.push_back(internal::clearanceWarning(result.certificate, options.clearance_m));
  }
  return finish(PlanStatus::kSucceeded, "");
}

}  // namespace cast::planning
