// The GPMP trajectory optimizer on bar_lab: it clears a box placed on the straight line, keeps
// two arms commanded through each other apart, keeps a short move between two close ends short,
// and is deterministic across thread counts.
// Clearances are re-checked independently along the interpolated trajectory.

#include "cast/planning/gpmp.hpp"
#include "support/collision_fixture.hpp"
#include "support/gpmp_fixtures.hpp"
#include "support/meshes.hpp"

#include <gtest/gtest.h>

#include <numbers>

namespace cast::planning {
namespace {

constexpr double kTolerance = 0.02;  // hinge costs are soft: allow 2 cm inside the margin
constexpr int kDenseSamples = 20;    // re-check 4x denser than the K = 5 the optimizer used

std::shared_ptr<const geometry::DistanceField> field(std::vector<geometry::FieldObject> objects) {
  geometry::FieldOptions options;
  options.region = Eigen::AlignedBox3d(Eigen::Vector3d(1, -1, 0), Eigen::Vector3d(10, 7, 3));
  return std::make_shared<const geometry::DistanceField>(
      geometry::DistanceField::build(std::move(objects), options));
}

using testing::boxOnTheLine;

TEST(Gpmp, ClearsABoxOnTheStraightLine) {
  const GpmpProblem problem = boxOnTheLine();
  GpmpOptions options;
  const double dt = options.duration_s / (options.support_states - 1);
  const SphereClearance straight = sphereClearance(
      *problem.robot, *problem.field,
      straightLine(problem.start, problem.goal, options.support_states, options.duration_s), dt,
      options.interpolation);
  ASSERT_LT(straight.obstacle_m, 0.0);  // the straight line goes through the box

  const GpmpResult result = optimizeTrajectory(problem, options);
  ASSERT_EQ(result.states.size(), 41u);
  EXPECT_LT(result.final_error, result.initial_error);
  const SphereClearance optimized = sphereClearance(*problem.robot, *problem.field, result.states,
                                                    result.dt, options.interpolation);
  EXPECT_GE(optimized.obstacle_m, options.epsilon_obstacle_m - kTolerance)
      << "at t = " << optimized.obstacle_time_s << " s";
  EXPECT_GE(optimized.self_m, options.epsilon_self_m - kTolerance);
  // The end points stay put.
  EXPECT_LT((result.states.front().head(18) - problem.start).norm(), 1e-3);
  EXPECT_LT((result.states.back().head(18) - problem.goal).norm(), 1e-3);
}

double jointPathLength(const std::vector<Eigen::VectorXd>& states) {
  double length = 0.0;
  for (std::size_t i = 1; i < states.size(); ++i) {
    length += (states[i].head(18) - states[i - 1].head(18)).norm();
  }
  return length;
}

TEST(Gpmp, AShortMoveBetweenCloseEndsStaysShort) {
  // robot1's gripper 4 cm along y just above a box, both ends inside the obstacle margin: the
  // margin cannot be met near either end, and a detour would not raise the clearance the ends
  // have. The optimized path stays within 1.2x the straight one; with margins that grow as fast
  // as the robot moves (margin_growth 1) it swings out.
  GpmpProblem problem;
  problem.robot = testing::barLabCollision();
  problem.start = testing::reachingDown();  // TCP near (5.47, 2.0, 1.56), jaws down to ~1.53
  problem.goal = problem.start;
  problem.goal[1] += 0.04;
  problem.field = field({{"box", testing::placedBox({0.6, 0.6, 0.3}, {5.47, 2.02, 1.32})}});
  GpmpOptions options;
  const double straight = (problem.goal - problem.start).norm();
  const GpmpResult result = optimizeTrajectory(problem, options);
  EXPECT_LT(result.initial_terms["obstacle"], 1.0);  // the margins are what the ends can keep
  EXPECT_LE(jointPathLength(result.states), 1.2 * straight);
  options.margin_growth = 1.0;
  EXPECT_GT(jointPathLength(optimizeTrajectory(problem, options).states), 1.2 * straight);
}

TEST(Gpmp, TwoArmsCommandedThroughEachOtherStayApart) {
  GpmpProblem problem;
  problem.robot = testing::barLabCollision();
  problem.field = field({});
  // Bridges 2 m apart; robot1 swings its arm from -y to +y, robot2 from +y to -y: on the
  // straight line both point along x at once, into each other.
  Eigen::VectorXd q = Eigen::VectorXd::Zero(18);
  q.segment<3>(0) << 4.0, 3.0, 1.0;
  q.segment<3>(9) << 6.0, 3.0, 1.0;
  problem.start = q;
  problem.start[3] = std::numbers::pi / 2;
  problem.start[12] = std::numbers::pi / 2;
  problem.goal = q;
  problem.goal[3] = -std::numbers::pi / 2;
  problem.goal[12] = -std::numbers::pi / 2;
  GpmpOptions options;
  const SphereClearance straight = sphereClearance(
      *problem.robot, *problem.field,
      straightLine(problem.start, problem.goal, options.support_states, options.duration_s),
      options.duration_s / (options.support_states - 1), options.interpolation);
  ASSERT_LT(straight.self_m, 0.0);

  const GpmpResult result = optimizeTrajectory(problem, options);
  EXPECT_EQ(result.status, graph::OptimizerStatus::kConverged);
  const SphereClearance optimized =
      sphereClearance(*problem.robot, *problem.field, result.states, result.dt, kDenseSamples);
  EXPECT_GE(optimized.self_m, options.epsilon_self_m - kTolerance)
      << "at t = " << optimized.self_time_s << " s";
}

TEST(Gpmp, BitIdenticalWithOneAndTwoThreads) {
  const GpmpProblem problem = boxOnTheLine();
  GpmpOptions one;
  one.threads = 1;
  one.optimizer.termination = Termination::afterIterations(15);
  GpmpOptions two = one;
  two.threads = 2;
  const GpmpResult a = optimizeTrajectory(problem, one);
  const GpmpResult b = optimizeTrajectory(problem, two);
  ASSERT_EQ(a.states.size(), b.states.size());
  for (std::size_t i = 0; i < a.states.size(); ++i) EXPECT_EQ(a.states[i], b.states[i]) << i;
  EXPECT_EQ(a.final_error, b.final_error);
}

TEST(Gpmp, RejectsMalformedProblems) {
  auto message = [](const GpmpProblem& problem, const GpmpOptions& options) {
    try {
      optimizeTrajectory(problem, options);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  GpmpProblem problem = boxOnTheLine();
  problem.goal = Eigen::VectorXd::Zero(17);
  EXPECT_EQ(message(problem, {}), "GPMP: expected start and goal of 18 joint values");
  problem = boxOnTheLine();
  GpmpOptions options;
  options.support_states = 1;
  EXPECT_EQ(message(problem, options), "GPMP: need support_states >= 2 and interpolation >= 0");
  options = {};
  options.qc = 0.0;
  EXPECT_EQ(message(problem, options), "GPMP: qc must be positive and finite, got 0.000000");
  options = {};
  try {
    options.sigmas.set("obstacle", -1.0);
    ADD_FAILURE() << "a negative sigma was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "the sigma of cost term 'obstacle' must be positive and finite, got -1.000000");
  }
  EXPECT_THROW(options.sigmas.set("no_such_term", 0.1), std::invalid_argument);
  problem.initial = {Eigen::VectorXd::Zero(36)};
  EXPECT_EQ(message(problem, {}), "GPMP: the initial trajectory needs support_states states");
}

}  // namespace
}  // namespace cast::planning
