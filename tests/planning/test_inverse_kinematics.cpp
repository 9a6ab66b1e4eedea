// IK of bar_lab's tools: targets taken from forward kinematics at random configurations are
// reached within 1 mm and 0.1 degree from another configuration, only the group's joints move,
// limits hold; unreachable targets fail with their residual.

#include "cast/planning/inverse_kinematics.hpp"
#include "support/bar_lab.hpp"

#include <gtest/gtest.h>

#include <random>

namespace cast::planning {
namespace {

TEST(InverseKinematics, ReachesTargetsFromForwardKinematics) {
  const auto model = testing::barLab();
  robot::KinematicsWorkspace ws(*model);
  std::mt19937 rng(31);
  int solved = 0;
  constexpr int kTrials = 20;
  for (int trial = 0; trial < kTrials; ++trial) {
    const robot::Tool& tool = *model->findToolOfGroup(trial % 2 == 0 ? "robot1" : "robot2");
    const Eigen::VectorXd q_target = testing::randomConfiguration(*model, rng);
    const Eigen::Isometry3d X_WT = toolPose(*model, ws, tool, q_target);
    // Start from a nearby configuration (as a planner does from the current state).
    Eigen::VectorXd q_start = q_target;
    std::normal_distribution<double> offset(0.0, 0.15);
    for (int i = 0; i < model->dof(); ++i) q_start[i] += offset(rng);
    q_start = q_start.cwiseMax(model->lowerLimits()).cwiseMin(model->upperLimits());

    const IkResult result = solveIk(*model, tool, X_WT, q_start);
    if (!result.success) continue;
    ++solved;
    const Eigen::Isometry3d X_WC = toolPose(*model, ws, tool, result.q);
    EXPECT_LE((X_WC.translation() - X_WT.translation()).norm(), 1e-3);
    EXPECT_LE(Eigen::AngleAxisd(X_WC.linear() * X_WT.linear().transpose()).angle(),
              0.1 * 3.14159265358979 / 180.0);
    EXPECT_TRUE(model->withinLimits(result.q));
    // Only the tool's group moved.
    const robot::Group& other = *model->findGroup(trial % 2 == 0 ? "robot2" : "robot1");
    for (int j : other.q_indices) EXPECT_EQ(result.q[j], q_start[j]);
  }
  // Statistical, as planner tests are: nearly all random reachable targets are found.
  EXPECT_GE(solved, kTrials - 2);
}

TEST(InverseKinematics, PrefersTheSolutionClosestToTheCurrentConfiguration) {
  const auto model = testing::barLab();
  robot::KinematicsWorkspace ws(*model);
  const robot::Tool& tool = *model->findToolOfGroup("robot1");
  Eigen::VectorXd q(18);
  q << 4.0, 2.0, 1.0, 0.0, 0.3, -0.4, 0.0, -1.4708, 0.0, 9.0, 5.0, 0.5, 0.5, 0.2, -0.3, 0.0,
      -1.4708, 0.0;
  const Eigen::Isometry3d X_WT = toolPose(*model, ws, tool, q);
  const IkResult result = solveIk(*model, tool, X_WT, q);
  ASSERT_TRUE(result.success);
  EXPECT_LT((result.q - q).norm(), 1e-6);  // already there: the current configuration wins
}

TEST(InverseKinematics, UnreachableTargetsFailWithTheirResidual) {
  const auto model = testing::barLab();
  const robot::Tool& tool = *model->findToolOfGroup("robot1");
  Eigen::Isometry3d X_WT = Eigen::Isometry3d::Identity();
  X_WT.translation() = Eigen::Vector3d(6.0, 3.0, -3.0);  // under the floor, out of reach
  IkOptions options;
  options.seeds = 3;
  const IkResult result = solveIk(*model, tool, X_WT, Eigen::VectorXd::Zero(18), options);
  EXPECT_FALSE(result.success);
  EXPECT_GT(result.position_error_m, 1.0);
  EXPECT_EQ(result.seeds_tried, 3);
  EXPECT_TRUE(model->withinLimits(result.q));
}

TEST(InverseKinematics, AcceptFilterRejectsSolutions) {
  const auto model = testing::barLab();
  robot::KinematicsWorkspace ws(*model);
  const robot::Tool& tool = *model->findToolOfGroup("robot2");
  Eigen::VectorXd q = Eigen::VectorXd::Zero(18);
  q.segment<3>(9) << 8.0, 4.0, 1.0;
  const Eigen::Isometry3d X_WT = toolPose(*model, ws, tool, q);
  const IkResult rejected =
      solveIk(*model, tool, X_WT, q, {}, [](const Eigen::VectorXd&) { return false; });
  EXPECT_FALSE(rejected.success);
  Eigen::VectorXd outside = q;
  outside[4] = 3.0;  // beyond robot1_joint_2's upper limit
  EXPECT_THROW(solveIk(*model, tool, X_WT, outside), std::invalid_argument);
}

}  // namespace
}  // namespace cast::planning
