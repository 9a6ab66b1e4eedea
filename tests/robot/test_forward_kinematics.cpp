// Forward kinematics of bar_lab against poses worked out by hand from ROBOT.md's table.
//
// Hand derivation aids (link_1 frame offsets summed from joint 2 to tool0, zero arm angles):
// x: 0.32 + 0.182 + 0.705 + 0.163 + 0.037 = 1.407, z: 0.68 + 0.975 + 0.2 = 1.855.
// Robot base z = 2.956 + EA_Z. robot1 base_link rotation diag(1,-1,-1) (roll -pi);
// robot2 base_link rotation diag(-1,1,-1) (roll -pi, yaw -pi). tool0 = link_6 * Ry(pi/2).

#include "cast/robot/kinematics.hpp"
#include "support/bar_lab.hpp"

#include <gtest/gtest.h>

#include <numbers>
#include <string>

namespace cast::robot {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTolerance = 1e-9;

Eigen::Matrix3d rows(std::initializer_list<std::initializer_list<double>> values) {
  Eigen::Matrix3d R;
  int r = 0;
  for (const auto& row : values) {
    int c = 0;
    for (double v : row) R(r, c++) = v;
    ++r;
  }
  return R;
}

class ForwardKinematics : public ::testing::Test {
 protected:
  void evaluate(const Eigen::VectorXd& q) { forwardKinematics(*model_, ws_, q); }

  void expectPose(const std::string& link, const Eigen::Vector3d& p, const Eigen::Matrix3d& R) {
    SCOPED_TRACE(link);
    const std::optional<int> index = model_->findLink(link);
    ASSERT_TRUE(index.has_value()) << "no link " << link;
    const Eigen::Isometry3d& X = ws_.X_WL(*index);
    EXPECT_LT((X.translation() - p).norm(), kTolerance)
        << "got " << X.translation().transpose() << ", expected " << p.transpose();
    EXPECT_LT((X.linear() - R).cwiseAbs().maxCoeff(), kTolerance) << "got\n" << X.linear();
  }

  std::shared_ptr<const RobotModel> model_ = testing::barLab();
  KinematicsWorkspace ws_{*model_};
  Eigen::VectorXd q_ = Eigen::VectorXd::Zero(18);
};

TEST_F(ForwardKinematics, ZeroConfiguration) {
  evaluate(q_);
  expectPose("x_rail", {0, 0, 0}, Eigen::Matrix3d::Identity());
  expectPose("robot1_base", {0, 0, 2.956}, Eigen::Matrix3d::Identity());
  expectPose("robot1_base_link", {0, 0, 2.956}, rows({{1, 0, 0}, {0, -1, 0}, {0, 0, -1}}));
  expectPose("robot1_link_2", {0.32, 0, 2.276}, rows({{1, 0, 0}, {0, -1, 0}, {0, 0, -1}}));
  expectPose("robot1_link_3", {0.32, 0, 1.301}, rows({{1, 0, 0}, {0, -1, 0}, {0, 0, -1}}));
  expectPose("robot1_link_4", {0.502, 0, 1.101}, rows({{1, 0, 0}, {0, -1, 0}, {0, 0, -1}}));
  expectPose("robot1_link_6", {1.37, 0, 1.101}, rows({{1, 0, 0}, {0, -1, 0}, {0, 0, -1}}));
  // tool0 +z points out of the flange: along world +x for robot1, -x for robot2.
  expectPose("robot1_tool0", {1.407, 0, 1.101}, rows({{0, 0, 1}, {0, -1, 0}, {1, 0, 0}}));
  expectPose("robot2_base_link", {0, 0, 2.956}, rows({{-1, 0, 0}, {0, 1, 0}, {0, 0, -1}}));
  expectPose("robot2_tool0", {-1.407, 0, 1.101}, rows({{0, 0, -1}, {0, 1, 0}, {1, 0, 0}}));
  expectPose("robot2_nailgun", {-1.407, 0, 1.101}, rows({{0, 0, -1}, {0, 1, 0}, {1, 0, 0}}));
}

TEST_F(ForwardKinematics, GantryTravelAndJointOneQuarterTurn) {
  // robot1 at x 2, y 3, z 1; joint_1 = pi/2 turns link_1 about base z (= world -z):
  // R_1 = diag(1,-1,-1) Rz(pi/2) = [[0,-1,0],[-1,0,0],[0,0,-1]], so the arm reaches along -y.
  q_.head<4>() << 2.0, 3.0, 1.0, kPi / 2;
  evaluate(q_);
  expectPose("robot1_xy_cart", {2, 3, 0}, Eigen::Matrix3d::Identity());
  expectPose("robot1_link_2", {2, 2.68, 3.276}, rows({{0, -1, 0}, {-1, 0, 0}, {0, 0, -1}}));
  // tool0 = (2,3,3.956) + R_1 (1.407, 0, 1.855); R = R_1 Ry(pi/2).
  expectPose("robot1_tool0", {2, 1.593, 2.101}, rows({{0, -1, 0}, {0, 0, -1}, {1, 0, 0}}));
  // robot2 untouched.
  expectPose("robot2_tool0", {-1.407, 0, 1.101}, rows({{0, 0, -1}, {0, 1, 0}, {1, 0, 0}}));
}

TEST_F(ForwardKinematics, ShoulderForward) {
  // joint_2 = pi/2: in base_link coordinates the arm after joint 2 is rotated by Ry(pi/2);
  // offsets (1.087, 0, 1.175) from joint 2 to tool0 become (1.175, 0, -1.087); plus (0.32,0,0.68)
  // gives (1.495, 0, -0.407), i.e. world (1.495, 0, 2.956 + 0.407). R = diag(1,-1,-1) Ry(pi).
  q_[4] = kPi / 2;
  evaluate(q_);
  expectPose("robot1_link_3", {0.32 + 0.975, 0, 2.276}, rows({{0, 0, 1}, {0, -1, 0}, {1, 0, 0}}));
  expectPose("robot1_tool0", {1.495, 0, 3.363}, rows({{-1, 0, 0}, {0, -1, 0}, {0, 0, 1}}));
}

TEST_F(ForwardKinematics, Robot2ForearmDown) {
  // robot2 at x 5, y 2, z 0.5 (base z 3.456); joint_3 = -pi/2 points the forearm straight down:
  // link_3 origin (0.32, 0, 1.655) in base_link coordinates, link_4 at + Ry(-pi/2)(0.182,0,0.2)
  // = (0.12, 0, 1.837), tool0 at + Ry(-pi/2)(1.087, 0, 0.2) = (0.12, 0, 2.742). World:
  // (5,2,3.456) + diag(-1,1,-1) of those.
  q_.segment<3>(9) << 5.0, 2.0, 0.5;
  q_[14] = -kPi / 2;
  evaluate(q_);
  expectPose("robot2_link_4", {4.88, 2, 1.619}, rows({{0, 0, 1}, {0, 1, 0}, {-1, 0, 0}}));
  expectPose("robot2_tool0", {4.88, 2, 0.714}, rows({{-1, 0, 0}, {0, 1, 0}, {0, 0, -1}}));
}

TEST_F(ForwardKinematics, WristJointsFourAndFive) {
  // joint_4 = pi/2 (about x), joint_5 = pi/2 (about y): link_5 at (1.207, 0, 1.101) with
  // R_5 = diag(1,-1,-1) Rx(pi/2) Ry(pi/2) = [[0,0,1],[-1,0,0],[0,-1,0]]; tool0 at
  // + R_5 (0.2, 0, 0) = (1.207, -0.2, 1.101).
  q_[6] = kPi / 2;
  q_[7] = kPi / 2;
  evaluate(q_);
  expectPose("robot1_link_5", {1.207, 0, 1.101}, rows({{0, 0, 1}, {-1, 0, 0}, {0, -1, 0}}));
  expectPose("robot1_tool0", {1.207, -0.2, 1.101}, rows({{-1, 0, 0}, {0, 0, -1}, {0, -1, 0}}));
}

TEST_F(ForwardKinematics, JointSixTurnsTheFlangeAboutItsAxis) {
  // joint_6 = pi/2 (about link_6 x = the flange axis): R_6 = diag(1,-1,-1) Rx(pi/2)
  // = [[1,0,0],[0,0,1],[0,-1,0]]; tool0 stays on the axis, its frame turns: R_6 Ry(pi/2).
  q_[8] = kPi / 2;
  evaluate(q_);
  expectPose("robot1_link_6", {1.37, 0, 1.101}, rows({{1, 0, 0}, {0, 0, 1}, {0, -1, 0}}));
  expectPose("robot1_tool0", {1.407, 0, 1.101}, rows({{0, 0, 1}, {-1, 0, 0}, {0, -1, 0}}));
}

TEST_F(ForwardKinematics, Robot2JointOneAndTwo) {
  // joint_1 = pi/2: R_1 = diag(-1,1,-1) Rz(pi/2) = [[0,1,0],[1,0,0],[0,0,-1]]; tool0 at
  // (0,0,2.956) + R_1 (1.407, 0, 1.855), reaching along +y.
  q_[12] = kPi / 2;
  evaluate(q_);
  expectPose("robot2_tool0", {0, 1.407, 1.101}, rows({{0, 1, 0}, {0, 0, 1}, {1, 0, 0}}));
  // joint_2 = pi/2 alone: tool0 at (1.495, 0, -0.407) in base_link coordinates (see
  // ShoulderForward), world (-1.495, 0, 3.363); R = diag(-1,1,-1) Ry(pi) = I.
  q_[12] = 0.0;
  q_[13] = kPi / 2;
  evaluate(q_);
  expectPose("robot2_tool0", {-1.495, 0, 3.363}, Eigen::Matrix3d::Identity());
}

TEST_F(ForwardKinematics, Robot2WristJoints) {
  // joint_4 = pi/2: R_4 = diag(-1,1,-1) Rx(pi/2) = [[-1,0,0],[0,0,-1],[0,-1,0]].
  q_[15] = kPi / 2;
  evaluate(q_);
  expectPose("robot2_link_5", {-1.207, 0, 1.101}, rows({{-1, 0, 0}, {0, 0, -1}, {0, -1, 0}}));
  // joint_5 = -pi/2 points the flange down: R_5 = diag(-1,1,-1) Ry(-pi/2)
  // = [[0,0,1],[0,1,0],[-1,0,0]], tool0 at link_5 + R_5 (0.2, 0, 0); joint_6 = pi/2 then turns
  // the flange: R_6 = R_5 Rx(pi/2) = [[0,1,0],[0,0,-1],[-1,0,0]], tool0 R_6 Ry(pi/2).
  q_[15] = 0.0;
  q_[16] = -kPi / 2;
  q_[17] = kPi / 2;
  evaluate(q_);
  expectPose("robot2_link_6", {-1.207, 0, 0.938}, rows({{0, 1, 0}, {0, 0, -1}, {-1, 0, 0}}));
  expectPose("robot2_tool0", {-1.207, 0, 0.901}, rows({{0, 1, 0}, {1, 0, 0}, {0, 0, -1}}));
}

TEST_F(ForwardKinematics, ToolCentrePoints) {
  evaluate(q_);
  const Tool* gripper = model_->findToolOfGroup("robot1");
  const Eigen::Vector3d p_WT = (ws_.X_WL(gripper->link) * gripper->X_LT).translation();
  EXPECT_LT((p_WT - Eigen::Vector3d(1.707, 0, 1.101)).norm(), kTolerance);
  const Tool* nailer = model_->findToolOfGroup("robot2");
  const Eigen::Vector3d p_WN = (ws_.X_WL(nailer->link) * nailer->X_LT).translation();
  EXPECT_LT((p_WN - Eigen::Vector3d(-1.787, 0, 1.101)).norm(), kTolerance);
}

TEST_F(ForwardKinematics, RejectsAWrongSize) {
  try {
    forwardKinematics(*model_, ws_, Eigen::VectorXd::Zero(17));
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "expected 18 joint values, got 17");
  }
}

}  // namespace
}  // namespace cast::robot
