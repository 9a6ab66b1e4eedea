#include "cast/planning/baseline.hpp"

#include "ompl_subspace.hpp"
#include "pipeline_internal.hpp"

#include <ompl/geometric/PathSimplifier.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <string>

namespace cast::planning {
using internal::Clock;
using internal::msSince;

PlanResult planOmplBaseline(const MotionScene& scene, const Eigen::VectorXd& start,
                            const Eigen::VectorXd& goal, const PlanOptions& options,
                            std::vector<int> joints) {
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
  if (internal::StageStatus valid = internal::validateStart(robot, field, start); !valid.ok()) {
    return finish(valid.status, std::move(valid.message));
  }
  if (internal::StageStatus valid = internal::validateGoal(robot, field, goal, nullptr);
      !valid.ok()) {
    return finish(valid.status, std::move(valid.message));
  }

  const auto seed_start = Clock::now();
  const Termination plan = internal::planTermination(options, begin);
  const RrtOptions rrt = internal::seedOptions(options, plan);
  internal::SubspaceRrtConnect planner(robot, field, start, goal, rrt, std::move(joints));
  const RrtStatus status = planner.solve(rrt.termination);
  result.timing.seed_ms = result.timing.search_ms = msSince(seed_start);
  if (status != RrtStatus::kExactSolution) {
    return finish(
        internal::seedFailureStatus(status),
        "RRT-Connect: no path found in " + std::to_string(msSince(seed_start) / 1000.0) + " s");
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
  internal::TimingStage timed = internal::timeStates(model, states, dt, options.timing);
  if (timed.status == internal::TimingStage::Status::kInfeasible) {
    throw TimingFailed(timed.message);  // as timeParameterize: not a planning status
  }
  if (timed.status == internal::TimingStage::Status::kTooManySamples) {
    return finish(PlanStatus::kInvalidMotionPlan, timed.message);
  }
  result.trajectory = std::move(timed.trajectory);
  result.sphere_clearance =
      sphereClearance(robot, field, states, dt, 4 * options.gpmp.interpolation);
  internal::CertifyStage certified = internal::certifyTrajectory(
      scene, result.trajectory, internal::certifyOptions(options, plan));
  result.certificate = std::move(certified.certificate);
  result.timing.certify_ms = certified.ms;
  if (!certified.status.ok()) {
    result.trajectory = {};
    return finish(certified.status.status, std::move(certified.status.message));
  }
  if (result.certificate.obstacle.distance_m < options.clearance_m) {
    result.warnings.push_back(internal::clearanceWarning(result.certificate, options.clearance_m));
  }
  return finish(PlanStatus::kSucceeded, "");
}

}  // namespace cast::planning
