// The workspace of an assembly: picking takes an object out of the field and onto a link (its
// spheres, its self-collision pairs, its certification mesh), placing puts it back where it was
// carried to, and a motion of one group leaves the other group's links out of the obstacle
// checks.

#include "cast/planning/workspace.hpp"
#include "support/meshes.hpp"
#include "support/workspace_fixture.hpp"

#include <gtest/gtest.h>

namespace cast::planning {
namespace {

// A 0.3 m bar 0.08 below robot1's TCP at reachingDown() (its top 2 cm below the jaw tips).
Eigen::Vector3d barCentre() {
  const auto& model = *testing::barLab();
  robot::KinematicsWorkspace ws(model);
  return toolPose(model, ws, *model.findToolOfGroup("robot1"), testing::reachingDown())
             .translation() -
         Eigen::Vector3d(0, 0, 0.08);
}

int linkIndex(const std::string& name) {
  return *testing::barLab()->findLink(name);
}

TEST(Workspace, PickAndPlaceMoveAnObjectBetweenTheFieldAndALink) {
  const Eigen::Vector3d centre = barCentre();
  Workspace workspace =
      testing::barLabWorkspace({{"bar", testing::placedBox({0.3, 0.06, 0.06}, centre)}});
  ASSERT_LT(workspace.field().distance(centre), 0.0);
  const Eigen::VectorXd q = testing::reachingDown();
  const CarriedObject bar = workspace.pick("bar", "robot1_tool0", q);
  EXPECT_FALSE(workspace.hasObject("bar"));
  EXPECT_GE(workspace.field().distance(centre), 0.49);  // nothing else is near (truncated)
  EXPECT_EQ(bar.link, linkIndex("robot1_tool0"));
  robot::KinematicsWorkspace ws(workspace.robot());
  robot::forwardKinematics(workspace.robot(), ws, q);
  // Object frame = identity (the mesh was given in world): X_WL X_LO = I.
  EXPECT_TRUE((ws.X_WL(bar.link) * bar.X_LO).isApprox(Eigen::Isometry3d::Identity(), 1e-9));
  EXPECT_FALSE(bar.spheres.empty());
  const auto& touching = bar.touching_links;
  EXPECT_NE(std::find(touching.begin(), touching.end(), linkIndex("robot1_gripper")),
            touching.end());

  // Carried: its spheres join robot1_tool0, paired with robot2's links but not the gripper.
  const MotionScene carrying = workspace.motionScene({&bar, 1}, {"robot1"}, {});
  EXPECT_EQ(carrying.robot->spheres().spheres().size(),
            testing::barLabSpheres().spheres().size() + bar.spheres.size());
  bool with_robot2 = false, with_gripper = false;
  for (const auto& pair : carrying.robot->pairs()) {
    const bool tool0 = pair.link_a == bar.link || pair.link_b == bar.link;
    const int other = pair.link_a == bar.link ? pair.link_b : pair.link_a;
    if (tool0 && other == linkIndex("robot2_nailgun")) with_robot2 = true;
    if (tool0 && other == linkIndex("robot1_gripper")) with_gripper = true;
  }
  EXPECT_TRUE(with_robot2);
  EXPECT_FALSE(with_gripper);
  ASSERT_EQ(carrying.certify.carried.size(), 1u);
  EXPECT_EQ(carrying.certify.carried[0].mesh->name(), "bar");

  // Placed 0.5 m along y: the field has it there and not where it was.
  Eigen::VectorXd moved = q;
  moved[1] += 0.5;
  EXPECT_GE(workspace.place(bar, moved), 0.0);
  EXPECT_TRUE(workspace.hasObject("bar"));
  EXPECT_LT(workspace.field().distance(centre + Eigen::Vector3d(0, 0.5, 0)), 0.0);
  EXPECT_GT(workspace.field().distance(centre), 0.1);
  EXPECT_THROW(workspace.place(bar, moved), std::invalid_argument);  // already in the scene
  EXPECT_THROW(workspace.pick("roof", "robot1_tool0", q), std::invalid_argument);
  EXPECT_THROW(workspace.pick("bar", "robot1_hand", q), std::invalid_argument);
}

TEST(Workspace, AMotionOfOneGroupChecksOnlyItsLinksAgainstTheScene) {
  Workspace workspace =
      testing::barLabWorkspace({{"crate", testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.45})}});
  const MotionScene robot2 = workspace.motionScene({}, {"robot2"}, {"crate"});
  const auto& model = workspace.robot();
  const auto spheres = robot2.robot->spheres().spheres();
  ASSERT_FALSE(robot2.robot->obstacleSpheres().empty());
  for (int k : robot2.robot->obstacleSpheres()) {
    const std::string& link = model.links()[spheres[static_cast<std::size_t>(k)].link].name;
    EXPECT_EQ(link.rfind("robot2_", 0), 0u) << link;
  }
  // Pairs of two robot1 links cannot change while only robot2 moves.
  for (const auto& pair : robot2.robot->pairs()) {
    const bool a1 = model.links()[pair.link_a].name.rfind("robot1_", 0) == 0;
    const bool b1 = model.links()[pair.link_b].name.rfind("robot1_", 0) == 0;
    EXPECT_FALSE(a1 && b1);
  }
  EXPECT_EQ(robot2.certify.allow_contact, std::vector<std::string>{"crate"});
  EXPECT_EQ(robot2.certify.obstacles.size(), 1u);
  EXPECT_THROW(workspace.motionScene({}, {"robot3"}, {}), std::invalid_argument);
}

}  // namespace
}  // namespace cast::planning
