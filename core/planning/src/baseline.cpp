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

using internal::Clock;
using internal::msSince;

// The seed's simplification up to its own deterministic pass (vertex reduction tries the
// straight start-goal motion first, which shortcutPath's range ratio never does), then OMPL's
// smoothing where the pipeline optimizes.
std::vector<Eigen::VectorXd> smoothedPath(internal::SubspaceRrtConnect& planner, unsigned seed) {
  ompl::geometric::PathGeometric& path = planner.solutionPath();
  internal::SeededPathSimplifier simplifier(planner.spaceInformation(), seed);
  simplifier.reduceVertices(path);
  simplifier.shortcutPath(path);
  simplifier.smoothBSpline(path);
  return planner.fullPath(path);
}

// Steps 3 and 4 of planOmplBaseline: the smoothed path resampled, timed and certified into
// `result`.
internal::StageStatus timeAndCertify(const MotionScene& scene,
                                     const std::vector<Eigen::VectorXd>& waypoints,
                                     const PlanOptions& options, const Termination& plan,
                                     PlanResult& result) {
  const costs::RobotCollisionModel& robot = *scene.robot;
  const int support_states = options.gpmp.support_states;
  const double dt = options.gpmp.duration_s / (support_states - 1);
  const std::vector<Eigen::VectorXd> states =
      velocitiesFromPositions(resamplePath(waypoints, support_states, options.gpmp.duration_s), dt);
  if (internal::StageStatus timed =
          internal::timePlan(robot.robot(), states, dt, options.timing, result.trajectory);
      !timed.ok()) {
    return timed;
  }
  result.sphere_clearance =
      sphereClearance(robot, *scene.field, states, dt, 4 * options.gpmp.interpolation);
  internal::CertifyStage certified = internal::certifyTrajectory(
      scene, result.trajectory, internal::certifyOptions(options, plan));
  result.certificate = std::move(certified.certificate);
  result.timing.certify_ms = certified.ms;
  if (!certified.status.ok()) {
    result.trajectory = {};
    return certified.status;
  }
  if (result.certificate.obstacle.distance_m < options.clearance_m) {
    result.warnings.push_back(internal::clearanceWarning(result.certificate, options.clearance_m));
  }
  return {};
}

}  // namespace

PlanResult planOmplBaseline(const MotionScene& scene, const Eigen::VectorXd& start,
                            const Eigen::VectorXd& goal, const PlanOptions& options,
                            std::vector<int> joints) {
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
  auto finish = [&](internal::StageStatus status) {
    result.status = status.status;
    result.message = std::move(status.message);
    result.timing.total_ms = msSince(begin);
    return result;
  };
  if (internal::StageStatus valid = internal::validateStart(robot, field, start); !valid.ok()) {
    return finish(std::move(valid));
  }
  if (internal::StageStatus valid = internal::validateGoal(robot, field, goal, nullptr);
      !valid.ok()) {
    return finish(std::move(valid));
  }

  const auto seed_start = Clock::now();
  const Termination plan = internal::planTermination(options, begin);
  const RrtOptions rrt = internal::seedOptions(options, plan);
  internal::SubspaceRrtConnect planner(robot, field, start, goal, rrt, std::move(joints));
  const RrtStatus status = planner.solve(rrt.termination);
  result.timing.seed_ms = result.timing.search_ms = msSince(seed_start);
  if (status != RrtStatus::kExactSolution) {
    return finish(
        {internal::seedFailureStatus(status),
         "RRT-Connect: no path found in " + std::to_string(msSince(seed_start) / 1000.0) + " s"});
  }

  const auto simplify_start = Clock::now();
  const std::vector<Eigen::VectorXd> waypoints = smoothedPath(planner, options.rrt.seed);
  result.timing.optimize_ms = msSince(simplify_start);
  result.seed_length = pathLength(waypoints);

  return finish(timeAndCertify(scene, waypoints, options, plan, result));
}

}  // namespace cast::planning
