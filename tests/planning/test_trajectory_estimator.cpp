// The execution estimator on bar_lab with a box next to robot1's path (obstacle costs active, so
// the graph is nonlinear): its incremental answer equals a batch re-solve of the same graph, the
// executed past stays exactly where it was, a measurement between support states pulls the GP
// interpolation at its time, and bad measurements are refused by field without changing the graph.
// The re-planned remainder starts where and as fast as asked, ends at the goal, and is refused
// when it would pass through an obstacle.

#include "cast/planning/trajectory_estimator.hpp"

#include "cast/gp/gp_prior.hpp"
#include "cast/planning/execution.hpp"
#include "cast/planning/replanning.hpp"

#include "support/collision_fixture.hpp"
#include "support/gpmp_fixtures.hpp"
#include "support/meshes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>

namespace cast::planning {
namespace {

using testing::boxOnTheLine;

// Converged tightly, so that the plan is a minimum of its graph (the planner's own tolerance
// leaves it on a slope that a re-solve would keep descending).
GpmpOptions tight() {
  GpmpOptions options;
  options.optimizer.relative_decrease = 1e-12;
  options.optimizer.termination = Termination::afterIterations(2000);
  return options;
}

struct Planned {
  GpmpProblem problem = boxOnTheLine();
  GpmpOptions options = tight();
  GpmpResult result = optimizeTrajectory(problem, options);
};

const Planned& planned() {
  static const Planned p;
  return p;
}

// robot1's gantry x (joint 0) measured `offset` off the plan at GP time t.
JointMeasurement gantryOff(const TrajectoryEstimator& estimator, double t, double offset,
                           double sigma = 0.01) {
  const int i = static_cast<int>(t / estimator.dt());
  const auto at = gp::GpInterpolation::at(t - i * estimator.dt(), estimator.dt());
  const Eigen::VectorXd q = at.configuration(estimator.states()[i], estimator.states()[i + 1]);
  JointMeasurement z;
  z.time_s = t;
  z.joints = {0};
  z.q = Eigen::VectorXd::Constant(1, q[0] + offset);
  z.sigma_q = Eigen::VectorXd::Constant(1, sigma);
  return z;
}

double largestDifference(const graph::Values& a, const graph::Values& b) {
  double worst = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    worst = std::max(worst, (a[k] - b[k]).cwiseAbs().maxCoeff());
  }
  return worst;
}

graph::OptimizerOptions batchOptions(int iterations) {
  graph::OptimizerOptions batch;
  batch.termination = Termination::afterIterations(iterations);
  batch.relative_decrease = 1e-15;
  batch.absolute_decrease = 0.0;
  batch.initial_lambda = 1e-5;
  return batch;
}

TEST(TrajectoryEstimator, OnAFreeTransitOneIncrementalPassEqualsTheBatchReSolve) {
  // The box well below the path: no hinge is active, the graph is linear where it matters.
  GpmpProblem problem = boxOnTheLine();
  geometry::FieldOptions field;
  field.region = Eigen::AlignedBox3d(Eigen::Vector3d(1, -1, 0), Eigen::Vector3d(10, 7, 3));
  problem.field = std::make_shared<const geometry::DistanceField>(geometry::DistanceField::build(
      {{"box", testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 0.3})}}, field));
  const GpmpResult plan = optimizeTrajectory(problem, tight());
  ASSERT_EQ(plan.final_terms["obstacle"], 0.0);
  TrajectoryEstimator estimator(problem, tight(), plan.states);
  const graph::Values before = estimator.states();
  const graph::IncrementalReport report = estimator.add({gantryOff(estimator, 3.3, 0.05)});
  EXPECT_EQ(report.status, graph::OptimizerStatus::kConverged);
  EXPECT_EQ(report.relinearized, 1);  // only the measurement: nothing moved past the threshold
  EXPECT_GT(report.skipped, 0);       // hinges the step left within their zero region
  const graph::OptimizerResult reference =
      graph::optimize(estimator.solver().graph(), before, batchOptions(200));
  EXPECT_LT(largestDifference(estimator.states(), reference.values), 1e-6);
  EXPECT_NEAR(estimator.solver().error(), reference.final_error, 1e-6 * reference.final_error);
  EXPECT_LT(estimator.solver().error(), estimator.solver().graph().error(before));
}

TEST(TrajectoryEstimator, NearAnObstacleTheIncrementalCostMatchesTheBatchReSolve) {
  const Planned& p = planned();
  ASSERT_EQ(p.result.status, graph::OptimizerStatus::kConverged);
  ASSERT_GT(p.result.final_terms["obstacle"], 0.0);  // the box is close: a nonlinear graph
  graph::IncrementalOptions options;
  options.relinearize_threshold = 1e-6;
  options.max_passes = 150;
  TrajectoryEstimator estimator(p.problem, p.options, p.result.states, options);
  const graph::Values before = estimator.states();
  const double t = 3.3;  // between support states 13 and 14
  const graph::IncrementalReport report = estimator.add({gantryOff(estimator, t, 0.05)});
  EXPECT_NE(report.status, graph::OptimizerStatus::kFailed);
  EXPECT_GT(report.passes, 1);     // relinearized: the obstacle costs are nonlinear
  EXPECT_EQ(report.first_key, 0);  // the past is free: everything moves
  // Both creep down the same flat valley (the GP prior's weak directions; neither has met its
  // stopping rule after 150 steps): the incremental cost is at least as low as the batch one (to
  // 1e-6) and the states are within 1 mm of each other.
  const graph::OptimizerResult reference =
      graph::optimize(estimator.solver().graph(), before, batchOptions(150));
  EXPECT_LE(estimator.solver().error(), reference.final_error * (1.0 + 1e-6));
  EXPECT_GT(estimator.solver().error(), reference.final_error * (1.0 - 1e-3));
  EXPECT_LT(largestDifference(estimator.states(), reference.values), 1e-3);
  // The cost fell from where the measurement found the trajectory.
  EXPECT_LT(estimator.solver().error(), estimator.solver().graph().error(before));
  EXPECT_GT(estimator.terms()["measurements"], 0.0);
}

TEST(TrajectoryEstimator, TheFixedPastIsUntouchedAndTheRestFollowsTheMeasurement) {
  const Planned& p = planned();
  TrajectoryEstimator estimator(p.problem, p.options, p.result.states);
  const graph::Values before = estimator.states();
  const double t = 5.1;  // between states 20 and 21
  estimator.fixBefore(t);
  const graph::IncrementalReport report = estimator.add({gantryOff(estimator, t, 0.05, 1e-4)});
  EXPECT_NE(report.status, graph::OptimizerStatus::kFailed);
  EXPECT_EQ(report.first_key, 0);  // the newly fixed states 0..20 become identity blocks
  for (int k = 0; k <= 20; ++k) EXPECT_EQ(estimator.states()[k], before[k]) << "state " << k;
  // The interpolated trajectory passes through the (precise) measurement: state 20 is held, so
  // state 21 moves to make up the 5 cm at t.
  const auto at = gp::GpInterpolation::at(t - 20 * estimator.dt(), estimator.dt());
  const Eigen::VectorXd q = at.configuration(estimator.states()[20], estimator.states()[21]);
  const Eigen::VectorXd planned_q = at.configuration(before[20], before[21]);
  EXPECT_NEAR(q[0] - planned_q[0], 0.05, 2e-3);
  EXPECT_GT(std::abs(estimator.states()[21][0] - before[21][0]), 0.05);
  // The goal prior still holds the end.
  EXPECT_LT((estimator.states().back().head(18) - p.problem.goal).norm(), 1e-3);

  // Later: states 21..28 join the past; a measurement between 28 and 29 re-eliminates from 21,
  // the first newly fixed state, and leaves everything before 29 where it was.
  const graph::Values middle = estimator.states();
  const double later = 7.1;
  estimator.fixBefore(later);
  const graph::IncrementalReport next = estimator.add({gantryOff(estimator, later, 0.02, 1e-3)});
  EXPECT_NE(next.status, graph::OptimizerStatus::kFailed);
  EXPECT_EQ(next.first_key, 21);
  for (int k = 0; k <= 28; ++k) EXPECT_EQ(estimator.states()[k], middle[k]) << "state " << k;
  EXPECT_NE(estimator.states()[29], middle[29]);
}

TEST(TrajectoryEstimator, BadMeasurementsAreRefusedByFieldAndNothingIsAdded) {
  const Planned& p = planned();
  TrajectoryEstimator estimator(p.problem, p.options, p.result.states);
  const std::size_t factors = estimator.solver().graph().factors().size();
  const JointMeasurement good = gantryOff(estimator, 2.0, 0.01);
  auto refused = [&](JointMeasurement bad, const std::string& field) {
    try {
      estimator.add({good, bad});
      ADD_FAILURE() << "accepted a measurement with a bad " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("measurement 1: " + field), std::string::npos)
          << e.what();
    }
    EXPECT_EQ(estimator.solver().graph().factors().size(), factors);
  };
  JointMeasurement late = good;
  late.time_s = estimator.duration() + 0.5;
  refused(late, "time_s");
  JointMeasurement short_q = good;
  short_q.q = Eigen::VectorXd(0);
  refused(short_q, "q ");
  JointMeasurement zero_sigma = good;
  zero_sigma.sigma_q[0] = 0.0;
  refused(zero_sigma, "sigma_q[0] must be positive and finite, got 0.000000");
  JointMeasurement wrong_joint = good;
  wrong_joint.joints = {18};
  refused(wrong_joint, "joint measurement: joint indices");
  JointMeasurement lone_sigma = good;
  lone_sigma.sigma_qd = Eigen::VectorXd::Constant(1, 0.1);
  refused(lone_sigma, "sigma_qd");
  EXPECT_THROW(TrajectoryEstimator(p.problem, p.options, {p.result.states.front()}),
               std::invalid_argument);
}

TEST(TrajectoryEstimator, AllJointsWithVelocitiesAtASupportStateIsAUnaryFactor) {
  const Planned& p = planned();
  TrajectoryEstimator estimator(p.problem, p.options, p.result.states);
  const int k = 30;
  estimator.fixBefore(k * estimator.dt());
  estimator.add({});  // the past 0..29 is held from here on
  JointMeasurement z;
  z.time_s = k * estimator.dt();
  z.q = estimator.states()[k].head(18);
  z.qd = estimator.states()[k].tail(18);
  z.sigma_q = Eigen::VectorXd::Constant(18, 1e-3);
  z.sigma_qd = Eigen::VectorXd::Constant(18, 1e-2);
  const graph::IncrementalReport report = estimator.add({z});
  EXPECT_EQ(report.first_key, k);  // unary on state 30: nothing before it is re-eliminated
  for (int i = 0; i < k; ++i) EXPECT_EQ(estimator.states()[i], p.result.states[i]);
  EXPECT_EQ(estimator.solver().graph().factors().back()->keys(), std::vector<int>{k});
}

TEST(Remainder, FromMidMotionItStartsThereAtTheGivenSpeedAndEndsAtTheGoal) {
  const Planned& p = planned();
  TrajectoryEstimator estimator(p.problem, p.options, p.result.states);
  const double s0 = 4.3;
  const Remainder rest =
      planRemainder(*p.problem.robot, *p.problem.field, estimator, s0, 1.0, TimingOptions{});
  EXPECT_TRUE(rest.checked) << rest.violation;
  EXPECT_GT(rest.obstacle_m, 0.0);
  const auto& samples = rest.trajectory.samples;
  ASSERT_GE(samples.size(), 2u);
  const int i = static_cast<int>(s0 / estimator.dt());
  const Eigen::VectorXd x0 = gp::GpInterpolation::at(s0 - i * estimator.dt(), estimator.dt())
                                 .state(estimator.states()[i], estimator.states()[i + 1]);
  EXPECT_LT((samples.front().q - x0.head(18)).norm(), 1e-9);
  EXPECT_DOUBLE_EQ(samples.front().s, s0);
  // Under way: the robot moves along the path's tangent, at path speed 1 or less (as much of it
  // as the timing's limits allow). The first knot's velocity is the positions' central
  // difference across the start (as every knot's), within O(dt^2) of the GP's velocity.
  const Eigen::VectorXd v = x0.tail(18);
  const double speed = samples.front().qd.dot(v) / v.squaredNorm();
  EXPECT_GT(speed, 0.1);
  EXPECT_LE(speed, 1.0 + 1e-9);
  EXPECT_LT((samples.front().qd - speed * v).norm(), 1e-3 * speed * v.norm());
  EXPECT_LT((samples.back().q - p.problem.goal).norm(), 1e-3);
  EXPECT_EQ(samples.back().qd.norm(), 0.0);
  for (std::size_t k = 1; k < samples.size(); ++k) {
    EXPECT_GT(samples[k].t, samples[k - 1].t);
    EXPECT_GE(samples[k].s, samples[k - 1].s);
  }
  EXPECT_NEAR(samples.back().s, estimator.duration(), 1e-9);
  EXPECT_THROW(planRemainder(*p.problem.robot, *p.problem.field, estimator, estimator.duration(),
                             0.0, TimingOptions{}),
               std::invalid_argument);
}

TEST(Remainder, ThroughAnObstacleItIsRefusedWithTheLinkThatWouldHitIt) {
  const Planned& p = planned();
  TrajectoryEstimator estimator(p.problem, p.options, p.result.states);
  // The same motion checked against a scene with a box where robot1's tool passes at the end.
  robot::KinematicsWorkspace ws(p.problem.robot->robot());
  robot::forwardKinematics(p.problem.robot->robot(), ws, p.problem.goal);
  const auto links = p.problem.robot->robot().links();
  int tool = -1;
  for (std::size_t l = 0; l < links.size(); ++l) {
    if (links[l].name == "robot1_tool0") tool = static_cast<int>(l);
  }
  ASSERT_GE(tool, 0);
  const Eigen::Vector3d at = ws.X_WL(tool).translation();
  geometry::FieldOptions options;
  options.region = Eigen::AlignedBox3d(Eigen::Vector3d(1, -1, 0), Eigen::Vector3d(10, 7, 3));
  const geometry::DistanceField blocked =
      geometry::DistanceField::build({{"block", testing::placedBox({0.3, 0.3, 0.3}, at)}}, options);
  const Remainder rest = planRemainder(*p.problem.robot, blocked, estimator, 6.0, 0.0, {});
  EXPECT_FALSE(rest.checked);
  EXPECT_NE(rest.violation.find("robot1_"), std::string::npos) << rest.violation;
  EXPECT_NE(rest.violation.find("of the scene"), std::string::npos) << rest.violation;
  // The check stops at the first sample it cannot prove free, which is closer than any sample of
  // the free remainder from the same start.
  const Remainder free = planRemainder(*p.problem.robot, *p.problem.field, estimator, 6.0, 0.0, {});
  EXPECT_TRUE(free.checked) << free.violation;
  EXPECT_LT(rest.obstacle_m, free.obstacle_m);
}

// The check skips samples whose safety an earlier sample's clearances already prove
// (conservative advancement) and proves sparse ones along the path between them, never what it
// cannot: a small block where robot1's tool passes in the first half of a long remainder, clear
// of its first and last samples, is caught.
TEST(Remainder, ASmallObstacleBetweenCheckedSamplesIsStillCaught) {
  const Planned& p = planned();
  TrajectoryEstimator estimator(p.problem, p.options, p.result.states);
  const Remainder free = planRemainder(*p.problem.robot, *p.problem.field, estimator, 1.0, 0.0, {});
  ASSERT_TRUE(free.checked) << free.violation;
  const auto& samples = free.trajectory.samples;
  ASSERT_GT(samples.size(), 20u);
  const costs::RobotCollisionModel& robot = *p.problem.robot;
  robot::KinematicsWorkspace ws(robot.robot());
  const auto links = robot.robot().links();
  int tool = -1;
  for (std::size_t l = 0; l < links.size(); ++l) {
    if (links[l].name == "robot1_tool0") tool = static_cast<int>(l);
  }
  ASSERT_GE(tool, 0);
  robot::forwardKinematics(robot.robot(), ws, samples[samples.size() / 4].q);
  geometry::FieldOptions options;
  options.region = Eigen::AlignedBox3d(Eigen::Vector3d(1, -1, 0), Eigen::Vector3d(10, 7, 3));
  const geometry::DistanceField blocked = geometry::DistanceField::build(
      {{"block", testing::placedBox({0.05, 0.05, 0.05}, ws.X_WL(tool).translation())}}, options);
  // The least sphere clearance to the block at q (the floor is farther).
  auto clearance = [&](const Eigen::VectorXd& q) {
    robot::forwardKinematics(robot.robot(), ws, q);
    double least = std::numeric_limits<double>::infinity();
    for (const auto& sphere : robot.spheres().spheres()) {
      least = std::min(least, blocked.distance(ws.X_WL(sphere.link) * sphere.sphere.center) -
                                  blocked.interpolationBound() - sphere.sphere.radius);
    }
    return least;
  };
  ASSERT_GT(clearance(samples.front().q), 0.1);
  ASSERT_GT(clearance(samples.back().q), 0.1);
  const Remainder rest = planRemainder(*p.problem.robot, blocked, estimator, 1.0, 0.0, {});
  EXPECT_FALSE(rest.checked);
  EXPECT_NE(rest.violation.find("robot1_"), std::string::npos) << rest.violation;
  // Sampled at 2 Hz, an interval's time-based travel is far more than the clearance near the
  // box beside the path: the intervals are proven along the path in pieces instead, and the
  // block is still caught.
  TimingOptions sparse;
  sparse.rate_hz = 2.0;
  const Remainder coarse =
      planRemainder(*p.problem.robot, *p.problem.field, estimator, 1.0, 0.0, sparse);
  EXPECT_TRUE(coarse.checked) << coarse.violation;
  EXPECT_LT(coarse.trajectory.samples.size(), samples.size() / 10);
  EXPECT_FALSE(planRemainder(*p.problem.robot, blocked, estimator, 1.0, 0.0, sparse).checked);
  // From other starts the pieces fall across other support knots (a knot once stalled the path
  // length's walk from piece to piece).
  for (const double s0 : {0.4, 1.3, 1.7, 2.2, 2.9, 3.6}) {
    const Remainder from =
        planRemainder(*p.problem.robot, *p.problem.field, estimator, s0, 0.0, sparse);
    EXPECT_TRUE(from.checked) << s0 << ": " << from.violation;
  }
}

// The plan as the planner leaves it: its optimizer stopped after a few iterations, not at a
// minimum of the graph, and timed like planMotion's (knot velocities from the positions).
struct Unconverged {
  GpmpProblem problem = boxOnTheLine();
  GpmpOptions options;
  std::vector<Eigen::VectorXd> states;
  double dt = 0.0;
  Unconverged() {
    options.optimizer.termination = Termination::afterIterations(3);
    const GpmpResult result = optimizeTrajectory(problem, options);
    dt = result.dt;
    states = velocitiesFromPositions(result.states, dt);
  }
};

TEST(TrajectoryEstimator, WithThePlanPriorAMeasurementOnThePlanLeavesItNearlyWhereItIs) {
  const Unconverged plan;
  // robot1's gantry measured exactly where the plan has it, mid-motion.
  auto drift = [&](const PlanPrior& prior) {
    TrajectoryEstimator estimator(plan.problem, plan.options, plan.states, {}, prior);
    estimator.fixBefore(3.3);
    estimator.add({gantryOff(estimator, 3.3, 0.0, 5e-4)});
    double worst = 0.0;
    for (std::size_t k = 14; k < plan.states.size(); ++k) {
      worst =
          std::max(worst, (estimator.states()[k] - plan.states[k]).head(18).cwiseAbs().maxCoeff());
    }
    return worst;
  };
  const double free = drift({});
  const double tied = drift({0.01, 0.05});
  // Without the prior the update carries on optimizing the rest of the motion.
  EXPECT_GT(free, 0.01);
  EXPECT_LT(tied, 0.25 * free);
  EXPECT_THROW(TrajectoryEstimator(plan.problem, plan.options, plan.states, {}, {0.01, 0.0}),
               std::invalid_argument);
  EXPECT_THROW(TrajectoryEstimator(plan.problem, plan.options, plan.states, {}, {-1.0, 0.05}),
               std::invalid_argument);
}

TEST(MotionExecution, MeasurementsOnThePlanKeepItsPace) {
  // Every joint measured exactly where the remainder being executed has it, at 10 Hz: every
  // offered remainder ends about when the plan does (a 0.7 s approach once took 59 s).
  const Unconverged plan;
  const TimedTrajectory first =
      timeParameterize(plan.problem.robot->robot(), plan.states, plan.dt, {});
  MotionExecution execution(plan.problem, plan.options, plan.states, {}, first);
  int offered = 0;
  double latest_end = 0.0;
  for (double t = 0.1; t < execution.offeredStart() + execution.offered().duration_s; t += 0.1) {
    ExecutionMeasurement m;
    m.t = t;
    for (int j = 0; j < 18; ++j) m.joints.push_back(j);
    m.q = execution.plannedAt(t);
    m.sigma_q = Eigen::VectorXd::Constant(18, 5e-4);
    const ExecutionUpdate update = execution.apply({m});
    EXPECT_LT(update.deviation, 1e-12);
    if (!update.replanned) continue;
    ++offered;
    latest_end = std::max(latest_end, execution.offeredStart() + execution.offered().duration_s);
  }
  EXPECT_GT(offered, 10);
  EXPECT_LE(latest_end, 1.1 * first.duration_s) << "planned " << first.duration_s << " s";
}

TEST(MotionExecution, ARefusedBatchChangesNothingAndAnAcceptedOneReplans) {
  const Planned& p = planned();
  const TimedTrajectory first =
      timeParameterize(p.problem.robot->robot(), p.result.states, p.result.dt, {});
  MotionExecution execution(p.problem, p.options, p.result.states, {}, first);
  const graph::Values before = execution.estimator().states();
  auto at = [&](double t, double lag) {
    ExecutionMeasurement m;
    m.t = t;
    for (int j = 0; j < 18; ++j) m.joints.push_back(j);
    m.q = execution.plannedAt(t);
    m.q[0] -= lag;
    m.sigma_q = Eigen::VectorXd::Constant(18, 5e-4);
    return m;
  };
  const double t = 0.4 * first.duration_s;
  try {
    execution.apply({at(t, 0.0), at(t, 0.0)});
    ADD_FAILURE() << "accepted a batch with a repeated time";
  } catch (const MeasurementRefused& e) {
    EXPECT_EQ(e.reason(), MeasurementRefused::Reason::kOutOfOrder);
    EXPECT_EQ(e.index(), 1u);
  }
  try {
    execution.apply({at(t, 0.3)});
    ADD_FAILURE() << "accepted a measurement 0.3 m off";
  } catch (const MeasurementRefused& e) {
    EXPECT_EQ(e.reason(), MeasurementRefused::Reason::kFarFromPlan);
    EXPECT_NE(std::string(e.what()).find("bridge1_joint_EA_X"), std::string::npos) << e.what();
  }
  EXPECT_EQ(execution.batches(), 0);
  EXPECT_EQ(execution.revision(), 1);
  for (std::size_t k = 0; k < before.size(); ++k) {
    EXPECT_EQ(execution.estimator().states()[k], before[k]);
  }

  const Eigen::VectorXd planned_then = execution.plannedAt(t);
  const ExecutionUpdate update = execution.apply({at(t, 0.01)});
  EXPECT_EQ(update.batch, 1);
  EXPECT_NEAR(update.deviation, 0.01, 1e-12);
  EXPECT_EQ(update.deviation_joint, 0);
  EXPECT_TRUE(update.replanned) << update.refused;
  EXPECT_EQ(execution.revision(), 2);
  EXPECT_DOUBLE_EQ(execution.offeredStart(), t);
  // The new remainder starts at the estimate, close to the (precise) measurement.
  const Eigen::VectorXd now = execution.plannedAt(t);
  EXPECT_NEAR(now[0], planned_then[0] - 0.01, 2e-3);
  EXPECT_THROW(execution.apply({at(t, 0.0)}), MeasurementRefused);  // not after the last
}

TEST(MotionExecution, ALaggingBumpedRobotIsPlacedWhereItIsAndTheRemainderStartsThere) {
  // The robot 0.15 s behind its command (a servo's lag along the path) and robot1's Y carriage
  // 2 cm off (a bump across it), every joint measured at sigma 5e-4: the measurement is placed at
  // the GP time where the robot is, not where the command is, and the remainder starts at it
  // (within 3 sigma) in the direction the robot moves there.
  const Planned& p = planned();
  const TimedTrajectory first =
      timeParameterize(p.problem.robot->robot(), p.result.states, p.result.dt, {});
  MotionExecution execution(p.problem, p.options, p.result.states, {}, first);
  const double t = 0.4 * first.duration_s;
  const double lag = 0.15;
  auto sampleAt = [&](double time) {  // GP time and velocity of the plan at execution time
    auto next = std::upper_bound(first.samples.begin(), first.samples.end(), time,
                                 [](double v, const TimedSample& s) { return v < s.t; });
    const TimedSample& a = *(next - 1);
    const double w = (time - a.t) / (next->t - a.t);
    return std::make_pair((1.0 - w) * a.s + w * next->s, Eigen::VectorXd((1.0 - w) * a.qd +
                                                                          w * next->qd));
  };
  ExecutionMeasurement m;
  m.t = t;
  for (int j = 0; j < 18; ++j) m.joints.push_back(j);
  m.q = execution.plannedAt(t - lag);
  m.q[1] += 0.02;
  m.sigma_q = Eigen::VectorXd::Constant(18, 5e-4);
  const ExecutionUpdate update = execution.apply({m});
  ASSERT_TRUE(update.replanned) << update.refused;
  const auto [robot_s, robot_qd] = sampleAt(t - lag);
  const double command_s = sampleAt(t).first;
  EXPECT_LT(update.s_now, command_s - 0.5 * (command_s - robot_s));
  EXPECT_NEAR(update.s_now, robot_s, 0.2 * (command_s - robot_s));
  const Eigen::VectorXd start = execution.plannedAt(t);
  for (int j = 0; j < 18; ++j) EXPECT_NEAR(start[j], m.q[j], 1.5e-3) << j;
  const Eigen::VectorXd velocity = execution.velocityAt(t);
  // The robot's velocity where it is sets the start's direction; the re-timing may start slower
  // (here by a third: the rest of the path, bent back from the bump, allows less), never faster.
  EXPECT_GT(velocity.dot(robot_qd), 0.6 * robot_qd.squaredNorm());
  EXPECT_LE(velocity.norm(), robot_qd.norm() * (1.0 + 1e-6));
  // The next measurement, the robot still lagging, is not placed before this one.
  ExecutionMeasurement later = m;
  later.t = t + 0.1;
  later.q = execution.plannedAt(t + 0.1 - lag);
  const ExecutionUpdate next = execution.apply({later});
  EXPECT_GT(next.s_now, update.s_now);
  const Eigen::VectorXd again = execution.plannedAt(later.t);
  for (int j = 0; j < 18; ++j) EXPECT_NEAR(again[j], later.q[j], 1.5e-3) << j;
}

}  // namespace
}  // namespace cast::planning
