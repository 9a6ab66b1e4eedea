// IK of bar_lab's tools: targets taken from forward kinematics at random configurations are
// reached within 1 mm and 0.1 degree from another configuration, only the group's joints move,
// limits hold; unreachable targets fail with their residual. The same for general arms (the
// UR10e, the ABB IRB 4600, the redundant panda) and for two tools whose arms share a bridge's x
// axis, solved together.

#include "cast/planning/inverse_kinematics.hpp"
#include "cast/robot/urdf_loader.hpp"
#include "support/bar_lab.hpp"

#include <gtest/gtest.h>

#include <filesystem>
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

// Tool targets from forward kinematics at random configurations, solved from a nearby one: the
// share reached, each answer within tolerance and limits.
int reachedFromNearby(const robot::RobotModel& model, const std::vector<const robot::Tool*>& tools,
                      int trials, unsigned seed) {
  robot::KinematicsWorkspace ws(model);
  std::mt19937 rng(seed);
  int solved = 0;
  for (int trial = 0; trial < trials; ++trial) {
    const Eigen::VectorXd q_target = testing::randomConfiguration(model, rng);
    std::vector<ToolTarget> targets;
    for (const robot::Tool* tool : tools)
      targets.push_back({tool, toolPose(model, ws, *tool, q_target)});
    Eigen::VectorXd q_start = q_target;
    std::normal_distribution<double> offset(0.0, 0.15);
    for (int i = 0; i < model.dof(); ++i) q_start[i] += offset(rng);
    q_start = q_start.cwiseMax(model.lowerLimits()).cwiseMin(model.upperLimits());
    const IkResult result = solveIk(model, targets, q_start);
    if (!result.success) continue;
    ++solved;
    EXPECT_TRUE(model.withinLimits(result.q));
    for (const ToolTarget& target : targets) {
      const Eigen::Isometry3d X_WC = toolPose(model, ws, *target.tool, result.q);
      EXPECT_LE((X_WC.translation() - target.X_WT.translation()).norm(), 1e-3);
      EXPECT_LE(Eigen::AngleAxisd(X_WC.linear() * target.X_WT.linear().transpose()).angle(),
                0.1 * 3.14159265358979 / 180.0);
    }
  }
  return solved;
}

// No closed form is assumed: 6R arms with a spherical wrist (ABB) or without (UR), and the
// redundant 7R panda, from compas_fab's robot library as their users have it.
TEST(InverseKinematics, GeneralArmsOfTheRobotLibraryReachTheirTargets) {
  const std::filesystem::path library =
      std::filesystem::path(CAST_SOURCE_DIR) / ".." / "shared" / "robots";
  if (!std::filesystem::is_directory(library)) GTEST_SKIP() << "no robot library at " << library;
  for (const char* cell : {"ur10e_robot", "abb_irb4600_40_255", "panda"}) {
    SCOPED_TRACE(cell);
    robot::UrdfOptions options;
    options.srdf_file = library / cell / "robot_description_semantic.srdf";
    const auto model =
        robot::loadRobotModelFile(library / cell / "urdf" / "robot_description.urdf", options);
    const robot::Tool* tool = &model->tools().front();
    constexpr int kTrials = 20;
    EXPECT_GE(reachedFromNearby(*model, {tool}, kTrials, 7), kTrials - 2);
  }
}

// Two arms on one bridge share its x axis: their tools are placed by one IK over both arms'
// joints; the other bridge's arms do not move.
TEST(InverseKinematics, ToolsWhoseGroupsShareAJointAreSolvedTogether) {
  const auto model = robot::loadRobotModelFile(std::filesystem::path(CAST_SOURCE_DIR) / "examples" /
                                               "four_robots" / "four_robots.urdf");
  const robot::Tool* one = model->findToolOfGroup("robot1");
  const robot::Tool* three = model->findToolOfGroup("robot3");
  constexpr int kTrials = 10;
  EXPECT_GE(reachedFromNearby(*model, {one, three}, kTrials, 3), kTrials - 1);

  // Both tools where a bridge move would take them, from where they are: one IK over both arms
  // reaches both (each arm alone would move the shared axis for itself and leave the other).
  robot::KinematicsWorkspace ws(*model);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(model->dof()).cwiseMax(model->lowerLimits());
  const int x = model->findGroup("robot1")->q_indices.front();
  q[x] = 4.0;
  Eigen::VectorXd moved = q;
  moved[x] = 4.6;
  const ToolTarget targets[] = {{one, toolPose(*model, ws, *one, moved)},
                                {three, toolPose(*model, ws, *three, moved)}};
  IkOptions options;
  options.seeds = 1;  // from q alone
  const IkResult together = solveIk(*model, targets, q, options);
  ASSERT_TRUE(together.success);
  for (const ToolTarget& target : targets) {
    EXPECT_LE(
        (toolPose(*model, ws, *target.tool, together.q).translation() - target.X_WT.translation())
            .norm(),
        1e-3);
  }
  EXPECT_GT(together.q[x], 4.0);  // the shared axis moved towards the targets
  for (int j : model->findGroup("robot2")->q_indices) EXPECT_EQ(together.q[j], q[j]);
  for (int j : model->findGroup("robot4")->q_indices) EXPECT_EQ(together.q[j], q[j]);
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
