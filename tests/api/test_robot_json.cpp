// The JSON shapes of the robot resources (API.md) and the frame encoding.

#include "cast/api/frame_json.hpp"
#include "cast/api/robot_json.hpp"
#include "support/bar_lab.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <numbers>

namespace cast::api {
namespace {

TEST(FrameJson, AxesAreTheRotationColumns) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(1, 2, 3);
  const nlohmann::json frame = frameJson(X);
  EXPECT_EQ(frame.at("point"), nlohmann::json({1.0, 2.0, 3.0}));
  EXPECT_NEAR(frame.at("xaxis")[0].get<double>(), 0.0, 1e-15);
  EXPECT_NEAR(frame.at("xaxis")[1].get<double>(), 1.0, 1e-15);
  EXPECT_NEAR(frame.at("yaxis")[0].get<double>(), -1.0, 1e-15);
  const nlohmann::json matrix = matrixJson(X);
  ASSERT_EQ(matrix.size(), 4u);
  EXPECT_EQ(matrix[0][3].get<double>(), 1.0);
  EXPECT_EQ(matrix[2][3].get<double>(), 3.0);
  EXPECT_EQ(matrix[3], nlohmann::json({0.0, 0.0, 0.0, 1.0}));
}

TEST(RobotJson, DescribesBarLab) {
  const nlohmann::json robot = robotJson(*testing::barLab());
  EXPECT_EQ(robot.at("id"), "bar_lab");
  EXPECT_EQ(robot.at("dof"), 18);
  ASSERT_EQ(robot.at("joints").size(), 18u);
  const nlohmann::json& j2 = robot.at("joints")[4];
  EXPECT_EQ(j2.at("name"), "robot1_joint_2");
  EXPECT_EQ(j2.at("type"), "revolute");
  EXPECT_DOUBLE_EQ(j2.at("lower").get<double>(), -1.13446);
  EXPECT_DOUBLE_EQ(j2.at("upper").get<double>(), 2.44346);
  EXPECT_DOUBLE_EQ(j2.at("velocity").get<double>(), 2.618);
  EXPECT_DOUBLE_EQ(j2.at("acceleration").get<double>(), 3.0);
  EXPECT_EQ(robot.at("groups").at("robot2").size(), 9u);
  EXPECT_EQ(robot.at("groups").at("robot2")[0], "bridge2_joint_EA_X");
  EXPECT_EQ(robot.at("tools").at("robot1").at("link"), "robot1_tool0");
  EXPECT_EQ(robot.at("tools").at("robot2").at("tcp").at("point"), nlohmann::json({0.0, 0.0, 0.38}));
  const nlohmann::json& cable = robot.at("cables").at(2);
  EXPECT_EQ(cable.at("name"), "robot2_cable");
  EXPECT_EQ(cable.at("model"), "curve");
  EXPECT_EQ(cable.at("attach").at(0).at("link"), "robot2_link_4");
  EXPECT_EQ(cable.at("attach").at(1).at("point"), nlohmann::json({0.06, 0.35, 0.0}));
  EXPECT_EQ(cable.at("frame"), "robot2_link_1");
  EXPECT_EQ(cable.at("inputs").at(0), "robot2_joint_2");
  EXPECT_EQ(cable.at("rest_length_m"), 0.58);
  EXPECT_EQ(robot.at("cables").at(3).at("model"), "envelope");
  EXPECT_EQ(robot.at("links")[0], "world");
}

}  // namespace
}  // namespace cast::api
