// The loaded bar_lab model against the facts and assumptions of ROBOT.md.

#include "support/bar_lab.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace cast::robot {
namespace {

struct ExpectedJoint {
  std::string name;
  JointType type;
  double lower, upper, velocity, acceleration;
};

// ROBOT.md: the kinematic table plus our assumptions (gantry 1.0 m/s and 1.0 m/s^2; arm joints
// 1-3 3.0 rad/s^2, joints 4-6 6.0 rad/s^2), in the stacked order.
std::vector<ExpectedJoint> expectedJoints() {
  std::vector<ExpectedJoint> joints;
  for (int k = 1; k <= 2; ++k) {
    const std::string r = "robot" + std::to_string(k);
    const double x_upper = k == 1 ? 13.0 : 14.4;
    joints.push_back({"bridge" + std::to_string(k) + "_joint_EA_X", JointType::kPrismatic, 0.0,
                      x_upper, 1.0, 1.0});
    joints.push_back({r + "_joint_EA_Y", JointType::kPrismatic, 0.0, 7.3, 1.0, 1.0});
    joints.push_back({r + "_joint_EA_Z", JointType::kPrismatic, 0.0, 1.75, 1.0, 1.0});
    joints.push_back({r + "_joint_1", JointType::kRevolute, -2.96706, 2.96706, 2.618, 3.0});
    joints.push_back({r + "_joint_2", JointType::kRevolute, -1.13446, 2.44346, 2.618, 3.0});
    joints.push_back({r + "_joint_3", JointType::kRevolute, -3.14159, 1.22173, 2.618, 3.0});
    joints.push_back({r + "_joint_4", JointType::kRevolute, -5.23599, 5.23599, 6.2832, 6.0});
    joints.push_back({r + "_joint_5", JointType::kRevolute, -2.26893, 2.26893, 6.2832, 6.0});
    joints.push_back({r + "_joint_6", JointType::kRevolute, -5.23599, 5.23599, 7.854, 6.0});
  }
  return joints;
}

TEST(BarLabModel, HasEighteenActuatedJointsInStackedOrderWithDocumentedLimits) {
  const auto model = testing::barLab();
  const std::vector<ExpectedJoint> expected = expectedJoints();
  ASSERT_EQ(model->dof(), 18);
  for (int i = 0; i < 18; ++i) {
    const Joint& joint = model->actuatedJoint(i);
    SCOPED_TRACE(joint.name);
    EXPECT_EQ(joint.name, expected[i].name);
    EXPECT_EQ(joint.type, expected[i].type);
    EXPECT_EQ(joint.q_index, i);
    EXPECT_DOUBLE_EQ(joint.limits.lower, expected[i].lower);
    EXPECT_DOUBLE_EQ(joint.limits.upper, expected[i].upper);
    EXPECT_DOUBLE_EQ(joint.limits.velocity, expected[i].velocity);
    EXPECT_DOUBLE_EQ(joint.limits.acceleration, expected[i].acceleration);
  }
}

TEST(BarLabModel, GroupsAreTheTwoNineJointHalves) {
  const auto model = testing::barLab();
  ASSERT_EQ(model->groups().size(), 2u);
  const Group* robot1 = model->findGroup("robot1");
  const Group* robot2 = model->findGroup("robot2");
  ASSERT_NE(robot1, nullptr);
  ASSERT_NE(robot2, nullptr);
  EXPECT_EQ(robot1->q_indices, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8}));
  EXPECT_EQ(robot2->q_indices, (std::vector<int>{9, 10, 11, 12, 13, 14, 15, 16, 17}));
  EXPECT_EQ(model->findGroup("robot3"), nullptr);
}

TEST(BarLabModel, ToolsSitOnTool0WithTheirTcp) {
  const auto model = testing::barLab();
  const Tool* gripper = model->findToolOfGroup("robot1");
  const Tool* nailer = model->findToolOfGroup("robot2");
  ASSERT_NE(gripper, nullptr);
  ASSERT_NE(nailer, nullptr);
  EXPECT_EQ(gripper->name, "timber_gripper");
  EXPECT_EQ(model->links()[gripper->link].name, "robot1_tool0");
  EXPECT_TRUE(gripper->X_LT.translation().isApprox(Eigen::Vector3d(0, 0, 0.30)));
  EXPECT_TRUE(gripper->X_LT.linear().isIdentity());
  EXPECT_EQ(nailer->name, "nail_gun");
  EXPECT_EQ(model->links()[nailer->link].name, "robot2_tool0");
  EXPECT_TRUE(nailer->X_LT.translation().isApprox(Eigen::Vector3d(0, 0, 0.38)));
  EXPECT_TRUE(nailer->X_LT.linear().isIdentity());
}

TEST(BarLabModel, EveryMovingLinkAndTheGantryHaveCollisionMeshes) {
  const auto model = testing::barLab();
  std::vector<std::string> with_meshes = {"columns", "x_rail", "robot1_gripper", "robot2_nailgun"};
  for (int k = 1; k <= 2; ++k) {
    const std::string r = "robot" + std::to_string(k);
    with_meshes.push_back("bridge" + std::to_string(k));
    for (const char* suffix : {"_xy_cart", "_base", "_base_link", "_link_1", "_link_2", "_link_3",
                               "_link_4", "_link_5", "_link_6"}) {
      with_meshes.push_back(r + suffix);
    }
  }
  for (const std::string& name : with_meshes) {
    SCOPED_TRACE(name);
    const std::optional<int> link = model->findLink(name);
    ASSERT_TRUE(link.has_value());
    ASSERT_EQ(model->links()[*link].collision_meshes.size(), 1u);
    EXPECT_TRUE(std::filesystem::is_regular_file(model->links()[*link].collision_meshes[0].file));
  }
  // world, two tool0 frames: no geometry; everything else listed above.
  EXPECT_EQ(model->links().size(), with_meshes.size() + 3);
}

TEST(BarLabModel, SupportOfAToolIsItsOwnGroup) {
  const auto model = testing::barLab();
  const auto support1 = model->supportingJoints(*model->findLink("robot1_gripper"));
  const auto support2 = model->supportingJoints(*model->findLink("robot2_tool0"));
  EXPECT_EQ(std::vector<int>(support1.begin(), support1.end()),
            (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8}));
  EXPECT_EQ(std::vector<int>(support2.begin(), support2.end()),
            (std::vector<int>{9, 10, 11, 12, 13, 14, 15, 16, 17}));
  EXPECT_TRUE(model->supportingJoints(*model->findLink("x_rail")).empty());
}

TEST(BarLabModel, EachArmCarriesItsDressPack) {
  // ROBOT.md, "Cable housings": per arm a forearm run from a bracket on link_4 to one on link_5,
  // predicted in link_1 from joints 2..6, and the wrist-to-tool loop from that bracket to the
  // tool's inlet on link_6, enveloped in link_5 over joints 5 and 6. Same hose: radius 0.04 m,
  // 1.5 kg/m, EI 3 N m^2.
  const auto barlab = testing::barLab();
  const RobotModel& model = *barlab;
  ASSERT_EQ(model.cables().size(), 4u);
  const auto link = [&](int index) { return model.links()[static_cast<std::size_t>(index)].name; };
  for (int k = 0; k < 2; ++k) {
    const std::string r = "robot" + std::to_string(k + 1);
    const Cable& run = model.cables()[static_cast<std::size_t>(2 * k)];
    EXPECT_EQ(run.name, r + "_cable");
    EXPECT_EQ(run.group, r);
    EXPECT_EQ(run.model, Cable::Model::kCurve);
    EXPECT_EQ(link(run.link_a), r + "_link_4");
    EXPECT_TRUE(run.p_a.isApprox(Eigen::Vector3d(0.20, 0.35, 0.0)));
    EXPECT_EQ(link(run.link_b), r + "_link_5");
    EXPECT_TRUE(run.p_b.isApprox(Eigen::Vector3d(0.06, 0.35, 0.0)));
    EXPECT_EQ(link(run.frame_link), r + "_link_1");
    ASSERT_EQ(run.inputs.size(), 5u);
    for (int j = 0; j < 5; ++j) {
      EXPECT_EQ(model.actuatedJoint(run.inputs[static_cast<std::size_t>(j)]).name,
                r + "_joint_" + std::to_string(j + 2));
    }
    EXPECT_DOUBLE_EQ(run.rest_length_m, 0.58);

    const Cable& loop = model.cables()[static_cast<std::size_t>(2 * k + 1)];
    EXPECT_EQ(loop.name, r + "_tool_loop");
    EXPECT_EQ(loop.model, Cable::Model::kEnvelope);
    EXPECT_EQ(link(loop.link_a), r + "_link_5");
    EXPECT_TRUE(loop.p_a.isApprox(run.p_b));  // the wrist bracket holds both
    EXPECT_EQ(link(loop.link_b), r + "_link_6");
    EXPECT_TRUE(loop.p_b.isApprox(Eigen::Vector3d(0.09, 0.0, 0.21)));
    EXPECT_EQ(link(loop.frame_link), r + "_link_5");
    EXPECT_DOUBLE_EQ(loop.rest_length_m, 0.80);  // not ROBOT.md's 0.45: see generate.py
    for (const Cable* hose : {&run, &loop}) {
      EXPECT_DOUBLE_EQ(hose->radius_m, 0.04);
      EXPECT_DOUBLE_EQ(hose->mass_per_m_kg, 1.5);
      EXPECT_DOUBLE_EQ(hose->bending_stiffness_Nm2, 3.0);
    }
  }
}

TEST(BarLabModel, WithinLimitsChecksEveryValue) {
  const auto model = testing::barLab();
  Eigen::VectorXd q = Eigen::VectorXd::Zero(18);
  EXPECT_TRUE(model->withinLimits(q));
  q[4] = 2.5;  // robot1_joint_2 upper is 2.44346
  EXPECT_FALSE(model->withinLimits(q));
  q[4] = -1.2;  // lower is -1.13446
  EXPECT_FALSE(model->withinLimits(q));
  q[4] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(model->withinLimits(q));
  EXPECT_FALSE(model->withinLimits(Eigen::VectorXd::Zero(17)));
}

}  // namespace
}  // namespace cast::robot
