// The whole motion pipeline on bar_lab: IK -> RRT-Connect -> GPMP -> timing -> mesh
// certification, and each failure status.

#include "cast/planning/pipeline.hpp"
#include "support/meshes.hpp"
#include "support/workspace_fixture.hpp"

#include <gtest/gtest.h>

namespace cast::planning {
namespace {

const geometry::TriangleMesh& crate() {
  static const geometry::TriangleMesh mesh = testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.45});
  return mesh;
}

planning::Workspace& crateWorkspace() {
  static planning::Workspace workspace = testing::barLabWorkspace({{"crate", crate()}});
  return workspace;
}

MotionScene robot1Scene() {
  return crateWorkspace().motionScene({}, {"robot1"}, {});
}

Eigen::VectorXd startConfiguration() {
  Eigen::VectorXd q = testing::reachingDown();
  q[0] = 3.5;
  return q;
}

TEST(Pipeline, PlansACertifiedTimedMotionToAConfiguration) {
  const MotionScene scene = robot1Scene();
  const Eigen::VectorXd start = startConfiguration();
  Eigen::VectorXd robot1 = start.head(9);
  robot1[0] = 5.5;  // across the crate
  const PlanResult result =
      planMotion(scene, start, {{"robot1", GroupGoal::toConfiguration(robot1)}});
  ASSERT_EQ(result.status, PlanStatus::kSucceeded) << result.message;
  EXPECT_TRUE(result.certificate.collision_free);
  EXPECT_GT(result.certificate.obstacle.distance_m, 0.0);
  const auto& samples = result.trajectory.samples;
  ASSERT_GE(samples.size(), 2u);
  EXPECT_LT((samples.front().q - start).norm(), 1e-9);
  EXPECT_LT((samples.back().q.head(9) - robot1).norm(), 1e-3);
  EXPECT_LT((samples.back().q.tail(9) - start.tail(9)).norm(), 1e-3);  // robot2 stays
  for (std::size_t k = 1; k < samples.size(); ++k) ASSERT_GT(samples[k].t, samples[k - 1].t);
  for (const std::string& w : result.warnings) {
    EXPECT_NE(w.find("below the target"), std::string::npos) << w;
  }
  EXPECT_GT(result.timing.total_ms, 0.0);
}

TEST(Pipeline, PlansToAToolFrameByIk) {
  const MotionScene scene = robot1Scene();
  const Eigen::VectorXd start = startConfiguration();
  Eigen::VectorXd target = start;
  target[0] = 5.0;
  target[1] = 2.5;
  const auto& model = scene.robot->robot();
  robot::KinematicsWorkspace ws(model);
  const Eigen::Isometry3d X_WT = toolPose(model, ws, *model.findToolOfGroup("robot1"), target);
  const PlanResult result = planMotion(scene, start, {{"robot1", GroupGoal::toFrame(X_WT)}});
  ASSERT_EQ(result.status, PlanStatus::kSucceeded) << result.message;
  const Eigen::Isometry3d reached =
      toolPose(model, ws, *model.findToolOfGroup("robot1"), result.trajectory.samples.back().q);
  EXPECT_LT((reached.translation() - X_WT.translation()).norm(), 2e-3);
}

TEST(Pipeline, FailureStatuses) {
  const MotionScene scene = robot1Scene();
  const Eigen::VectorXd start = startConfiguration();
  // Start inside the crate.
  Eigen::VectorXd inside = start;
  inside[0] = 4.5;
  inside[2] = 0.9;  // lowered onto the crate
  EXPECT_EQ(planMotion(scene, inside, {}).status, PlanStatus::kStartStateInCollision);
  // A goal inside the crate.
  Eigen::VectorXd robot1 = inside.head(9);
  EXPECT_EQ(planMotion(scene, start, {{"robot1", GroupGoal::toConfiguration(robot1)}}).status,
            PlanStatus::kGoalInCollision);
  // An unreachable tool frame.
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(6, 3, -2);
  PlanOptions options;
  options.ik.seeds = 2;
  const PlanResult no_ik = planMotion(scene, start, {{"robot1", GroupGoal::toFrame(far)}}, options);
  EXPECT_EQ(no_ik.status, PlanStatus::kNoIkSolution);
  EXPECT_NE(no_ik.message.find("best residual"), std::string::npos) << no_ik.message;
  EXPECT_STREQ(planStatusName(PlanStatus::kInvalidMotionPlan), "INVALID_MOTION_PLAN");
  EXPECT_THROW(planMotion(scene, start, {{"robot3", GroupGoal{}}}), std::invalid_argument);
}

}  // namespace
}  // namespace cast::planning
