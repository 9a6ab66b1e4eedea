// Every way a URDF is rejected: a typed UrdfError whose message names the element.

#include "cast/robot/urdf_loader.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace cast::robot {
namespace {

using Kind = UrdfError::Kind;

class UrdfErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("cast_urdf_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::create_directories(dir_);
    std::ofstream(dir_ / "part.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::filesystem::path write(const std::string& body) {
    const auto path = dir_ / "robot.urdf";
    std::ofstream(path) << "<robot name='r'>" << body << "</robot>";
    return path;
  }

  // Loads `body` and returns the error it must raise.
  UrdfError rejected(const std::string& body) {
    try {
      loadRobotModelFile(write(body));
    } catch (const UrdfError& e) {
      return e;
    }
    ADD_FAILURE() << "URDF was accepted: " << body;
    return UrdfError(Kind::kInvalidUrdf, "", "");
  }

  std::filesystem::path dir_;
};

std::string revolute(const std::string& name, const std::string& parent, const std::string& child,
                     const std::string& axis = "0 0 1",
                     const std::string& limit = "lower='-1' upper='1' velocity='1' effort='0'") {
  return "<joint name='" + name + "' type='revolute'><parent link='" + parent + "'/><child link='" +
         child + "'/><axis xyz='" + axis + "'/><limit " + limit + "/></joint>";
}

const std::string kLinks = "<link name='a'/><link name='b'/><link name='c'/>";

TEST_F(UrdfErrors, AcceptsAValidTwoJointChain) {
  const auto model = loadRobotModelFile(
      write(kLinks + revolute("j1", "a", "b") + revolute("j2", "b", "c", "1 0 0")));
  EXPECT_EQ(model->dof(), 2);
  EXPECT_EQ(model->name(), "r");
}

TEST_F(UrdfErrors, MissingFile) {
  try {
    loadRobotModelFile(dir_ / "nope.urdf");
    FAIL();
  } catch (const UrdfError& e) {
    EXPECT_EQ(e.kind(), Kind::kMissingFile);
    EXPECT_NE(std::string(e.what()).find("nope.urdf"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not found"), std::string::npos) << e.what();
  }
}

TEST_F(UrdfErrors, MalformedXmlGivesTheLine) {
  const auto e = rejected("<link name='a'><link>");
  EXPECT_EQ(e.kind(), Kind::kMalformedXml);
  EXPECT_NE(std::string(e.what()).find("malformed XML at line 1"), std::string::npos) << e.what();
}

TEST_F(UrdfErrors, UnknownJointType) {
  const auto e = rejected(kLinks +
                          "<joint name='j1' type='hinge'><parent link='a'/><child link='b'/>"
                          "</joint>");
  EXPECT_EQ(e.kind(), Kind::kUnknownJointType);
  EXPECT_EQ(e.element(), "joint 'j1'");
  EXPECT_STREQ(e.what(),
               "URDF joint 'j1': unknown joint type 'hinge' (expected revolute, continuous, "
               "prismatic or fixed)");
}

TEST_F(UrdfErrors, LinkWithTwoParents) {
  const auto e = rejected(kLinks + revolute("j1", "a", "c") + revolute("j2", "b", "c"));
  EXPECT_EQ(e.kind(), Kind::kTwoParents);
  EXPECT_STREQ(e.what(), "URDF link 'c': has two parents: joints 'j1' and 'j2'");
}

TEST_F(UrdfErrors, Cycle) {
  const auto e = rejected(kLinks + revolute("j1", "a", "b") + revolute("j2", "b", "c") +
                          revolute("j3", "c", "a"));
  EXPECT_EQ(e.kind(), Kind::kCycle);
  EXPECT_NE(std::string(e.what()).find("kinematic cycle"), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("a -> "), std::string::npos) << e.what();
}

TEST_F(UrdfErrors, CycleBesideAValidRoot) {
  const auto e = rejected("<link name='root'/>" + kLinks + revolute("j1", "a", "b") +
                          revolute("j2", "b", "a") + revolute("j3", "root", "c"));
  EXPECT_EQ(e.kind(), Kind::kCycle);
}

TEST_F(UrdfErrors, SecondRoot) {
  const auto e = rejected(kLinks + revolute("j1", "a", "b"));
  EXPECT_EQ(e.kind(), Kind::kNotATree);
  EXPECT_EQ(e.element(), "link 'c'");
}

TEST_F(UrdfErrors, JointToUnknownLink) {
  const auto e = rejected(kLinks + revolute("j1", "a", "zz"));
  EXPECT_EQ(e.kind(), Kind::kUnknownLink);
  EXPECT_STREQ(e.what(), "URDF joint 'j1': child link 'zz' is not defined");
}

TEST_F(UrdfErrors, DuplicateLink) {
  const auto e = rejected("<link name='a'/><link name='a'/>");
  EXPECT_EQ(e.kind(), Kind::kDuplicateName);
  EXPECT_EQ(e.element(), "link 'a'");
}

TEST_F(UrdfErrors, MissingMeshFile) {
  const auto e = rejected(
      "<link name='a'/><link name='b'><collision><geometry><mesh filename='missing.stl'/>"
      "</geometry></collision></link>" +
      revolute("j1", "a", "b"));
  EXPECT_EQ(e.kind(), Kind::kMissingMesh);
  EXPECT_EQ(e.element(), "link 'b'");
  EXPECT_NE(std::string(e.what()).find("mesh file 'missing.stl' not found"), std::string::npos)
      << e.what();
}

TEST_F(UrdfErrors, MeshResolvesRelativeToTheUrdfAndThroughPackages) {
  const std::string links =
      "<link name='a'/><link name='b'><collision><geometry><mesh filename='part.obj'/>"
      "</geometry></collision></link><link name='c'><collision><geometry>"
      "<mesh filename='package://cell/part.obj'/></geometry></collision></link>";
  const std::string joints = revolute("j1", "a", "b") + revolute("j2", "b", "c");
  UrdfOptions options;
  options.package_dirs["cell"] = dir_;
  const auto model = loadRobotModelFile(write(links + joints), options);
  EXPECT_EQ(model->links()[*model->findLink("b")].collision_meshes[0].file, dir_ / "part.obj");
  EXPECT_EQ(model->links()[*model->findLink("c")].collision_meshes[0].file, dir_ / "part.obj");

  const auto e = rejected(links + joints);  // no package_dirs
  EXPECT_EQ(e.kind(), Kind::kMissingMesh);
  EXPECT_NE(std::string(e.what()).find("package 'cell' is not known"), std::string::npos);
}

TEST_F(UrdfErrors, ZeroAxis) {
  const auto e = rejected(kLinks + revolute("j1", "a", "b", "0 0 0") + revolute("j2", "b", "c"));
  EXPECT_EQ(e.kind(), Kind::kZeroAxis);
  EXPECT_STREQ(e.what(), "URDF joint 'j1': axis must be a non-zero finite vector");
}

TEST_F(UrdfErrors, LowerAboveUpper) {
  const auto e = rejected(
      kLinks + revolute("j1", "a", "b") +
      revolute("j2", "b", "c", "0 1 0", "lower='1.5' upper='-0.5' velocity='1' effort='0'"));
  EXPECT_EQ(e.kind(), Kind::kInvalidLimits);
  EXPECT_STREQ(e.what(), "URDF joint 'j2': limit lower 1.5 > upper -0.5");
}

TEST_F(UrdfErrors, NonPositiveVelocity) {
  const auto e = rejected(
      kLinks + revolute("j1", "a", "b", "0 0 1", "lower='-1' upper='1' velocity='0' effort='0'") +
      revolute("j2", "b", "c"));
  EXPECT_EQ(e.kind(), Kind::kInvalidLimits);
  EXPECT_EQ(e.element(), "joint 'j1'");
}

TEST_F(UrdfErrors, OtherUrdfdomRejectionsCarryItsMessage) {
  const auto e = rejected(kLinks + revolute("j1", "a", "b", "0 nan 1") + revolute("j2", "b", "c"));
  EXPECT_EQ(e.kind(), Kind::kInvalidUrdf);
  EXPECT_NE(std::string(e.what()).find("rejected by urdfdom"), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("j1"), std::string::npos) << e.what();
}

TEST_F(UrdfErrors, CastBlockGroupsToolsAndAccelerations) {
  const std::string tree = kLinks + revolute("j1", "a", "b") + revolute("j2", "b", "c");
  const auto model = loadRobotModelFile(
      write(tree +
            "<cast><group name='arm'><joint name='j2'/><joint name='j1'/></group>"
            "<tool name='t' group='arm' link='c'><tcp xyz='0 0 0.5' rpy='0 0 1.5707963267948966'/>"
            "</tool><acceleration joint='j2' limit='4.5'/></cast>"));
  EXPECT_EQ(model->findGroup("arm")->q_indices, (std::vector<int>{1, 0}));
  EXPECT_DOUBLE_EQ(model->actuatedJoint(1).limits.acceleration, 4.5);
  EXPECT_DOUBLE_EQ(model->actuatedJoint(0).limits.acceleration, 1.0);  // default = velocity / s
  const Tool* tool = model->findToolOfGroup("arm");
  ASSERT_NE(tool, nullptr);
  EXPECT_TRUE(tool->X_LT.translation().isApprox(Eigen::Vector3d(0, 0, 0.5)));
  EXPECT_TRUE(tool->X_LT.linear().col(0).isApprox(Eigen::Vector3d(0, 1, 0)));

  auto e = rejected(tree + "<cast><group name='arm'><joint name='j9'/></group></cast>");
  EXPECT_EQ(e.kind(), Kind::kUnknownJoint);
  EXPECT_STREQ(e.what(), "URDF group 'arm': joint 'j9' is not defined");

  e = rejected(tree + "<cast><acceleration joint='j1' limit='-2'/></cast>");
  EXPECT_EQ(e.kind(), Kind::kInvalidLimits);
  EXPECT_EQ(e.element(), "acceleration of joint 'j1'");

  e = rejected(tree + "<cast><tool name='t' group='none' link='c'/></cast>");
  EXPECT_EQ(e.kind(), Kind::kInvalidCastBlock);

  e = rejected(tree +
               "<cast><group name='g'><joint name='j1'/></group>"
               "<tool name='t' group='g' link='c'><tcp xyz='0 0'/></tool></cast>");
  EXPECT_EQ(e.kind(), Kind::kInvalidCastBlock);
  EXPECT_NE(std::string(e.what()).find("three finite numbers"), std::string::npos) << e.what();

  e = rejected(tree + "<cast><colour/></cast>");
  EXPECT_EQ(e.kind(), Kind::kInvalidCastBlock);
}

TEST_F(UrdfErrors, PrimitiveCollisionGeometryIsRejected) {
  const auto e = rejected(
      "<link name='a'/><link name='b'><collision><geometry><box size='1 1 1'/>"
      "</geometry></collision></link>" +
      revolute("j1", "a", "b"));
  EXPECT_EQ(e.kind(), Kind::kInvalidUrdf);
  EXPECT_EQ(e.element(), "link 'b'");
}

}  // namespace
}  // namespace cast::robot
