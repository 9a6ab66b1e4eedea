// The OMPL baseline (RRT-Connect + OMPL's shortcutting and B-spline smoothing, timed and
// certified as the pipeline): around a crate on the straight line, from the start exactly to the
// goal, certified on the meshes (FCL, independent of the spheres it planned with), the other arm
// still; its failure statuses and errors.

#include "cast/planning/baseline.hpp"
#include "support/meshes.hpp"
#include "support/workspace_fixture.hpp"

#include <gtest/gtest.h>

namespace cast::planning {
namespace {

planning::Workspace& crateWorkspace() {
  static planning::Workspace workspace =
      testing::barLabWorkspace({{"crate", testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.45})}});
  return workspace;
}

std::vector<int> robot1Joints(const MotionScene& scene) {
  return scene.robot->robot().findGroup("robot1")->q_indices;
}

TEST(OmplBaseline, GoesAroundABoxWithACertifiedTrajectory) {
  const MotionScene scene = crateWorkspace().motionScene({}, {"robot1"}, {});
  Eigen::VectorXd start = testing::reachingDown();
  start[0] = 3.5;
  Eigen::VectorXd goal = start;
  goal[0] = 5.5;  // across the crate
  // OMPL's seed is process-wide: each run draws other samples.
  constexpr int kRuns = 5;
  int succeeded = 0;
  for (int run = 0; run < kRuns; ++run) {
    const PlanResult result = planOmplBaseline(scene, start, goal, {}, robot1Joints(scene));
    if (result.status != PlanStatus::kSucceeded) {
      ADD_FAILURE() << "run " << run << ": " << planStatusName(result.status) << ": "
                    << result.message;
      continue;
    }
    ++succeeded;
    EXPECT_TRUE(result.certificate.passed()) << result.certificate.violation;
    EXPECT_GT(result.certificate.obstacle.distance_m, 0.0);
    EXPECT_GT(result.certificate.self.distance_m, 0.0);
    const auto& samples = result.trajectory.samples;
    ASSERT_GE(samples.size(), 2u);
    EXPECT_GE(result.certificate.configurations, samples.size());
    EXPECT_LT((samples.front().q - start).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_LT((samples.back().q - goal).cwiseAbs().maxCoeff(), 1e-6);
    for (std::size_t k = 1; k < samples.size(); ++k) {
      ASSERT_GT(samples[k].t, samples[k - 1].t);
      ASSERT_LT((samples[k].q.tail(9) - start.tail(9)).cwiseAbs().maxCoeff(), 1e-9);  // robot2
    }
    EXPECT_EQ(result.goal, goal);
    EXPECT_GT(result.timing.seed_ms, 0.0);
    EXPECT_GE(result.timing.total_ms,
              result.timing.seed_ms + result.timing.optimize_ms + result.timing.certify_ms);
  }
  EXPECT_GE(succeeded, kRuns - 1);
}

TEST(OmplBaseline, FailureStatusesAndErrors) {
  const MotionScene scene = crateWorkspace().motionScene({}, {"robot1"}, {});
  Eigen::VectorXd start = testing::reachingDown();
  start[0] = 3.5;
  Eigen::VectorXd inside = start;
  inside[0] = 4.5;
  inside[2] = 0.9;  // lowered onto the crate
  EXPECT_EQ(planOmplBaseline(scene, inside, start).status, PlanStatus::kStartStateInCollision);
  const PlanResult goal_inside = planOmplBaseline(scene, start, inside);
  EXPECT_EQ(goal_inside.status, PlanStatus::kGoalInCollision);
  EXPECT_NE(goal_inside.message.find("in collision"), std::string::npos) << goal_inside.message;
  Eigen::VectorXd beyond = start;
  beyond[0] = 1e3;
  EXPECT_EQ(planOmplBaseline(scene, start, beyond).status, PlanStatus::kGoalInCollision);

  Eigen::VectorXd goal = start;
  goal[0] = 5.5;
  try {
    planOmplBaseline(scene, start, Eigen::VectorXd::Zero(17));
    ADD_FAILURE() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("expected start and goal of 18 joint values"),
              std::string::npos)
        << e.what();
  }
  // robot1's x moves, but only robot2's joints are planned.
  EXPECT_THROW(
      planOmplBaseline(scene, start, goal, {}, scene.robot->robot().findGroup("robot2")->q_indices),
      std::invalid_argument);
  EXPECT_THROW(planOmplBaseline(MotionScene{}, start, goal), std::invalid_argument);
}

}  // namespace
}  // namespace cast::planning
