// Every way a URDF is rejected: a typed UrdfError whose message names the element.

#include "cast/robot/kinematics.hpp"
#include "cast/robot/urdf_loader.hpp"

#include "cast/robot/robot_spheres.hpp"

#include <gtest/gtest.h>

#include <tuple>

#include <cmath>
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
  const auto e = rejected("\n<link name='a'/>\n<link name='b' <joint/>\n");
  EXPECT_EQ(e.kind(), Kind::kMalformedXml);
  EXPECT_EQ(e.element(), "document");
  EXPECT_NE(std::string(e.what()).find("malformed XML at line 3"), std::string::npos) << e.what();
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
  EXPECT_STREQ(e.what(), "URDF link 'a': is part of a kinematic cycle (a -> b -> a)");
}

TEST_F(UrdfErrors, SecondRoot) {
  const auto e = rejected(kLinks + revolute("j1", "a", "b"));
  EXPECT_EQ(e.kind(), Kind::kNotATree);
  EXPECT_STREQ(e.what(),
               "URDF link 'c': is a second root (the first is 'a'): every link but one needs a "
               "parent joint");
}

TEST_F(UrdfErrors, UnsupportedUrdfJointType) {
  const auto e = rejected(kLinks +
                          "<joint name='free' type='floating'><parent link='a'/><child link='b'/>"
                          "</joint>");
  EXPECT_EQ(e.kind(), Kind::kUnknownJointType);
  EXPECT_STREQ(e.what(),
               "URDF joint 'free': unsupported joint type 'floating' (CAST plans revolute, "
               "continuous, prismatic and fixed joints)");
}

TEST_F(UrdfErrors, DuplicateJoint) {
  const auto e = rejected(kLinks + revolute("j1", "a", "b") + revolute("j1", "b", "c"));
  EXPECT_EQ(e.kind(), Kind::kDuplicateName);
  EXPECT_STREQ(e.what(), "URDF joint 'j1': defined twice");
}

TEST_F(UrdfErrors, ActuatedJointWithoutLimit) {
  // urdfdom itself rejects a revolute joint without <limit>; CAST also requires one (for the
  // velocity) on continuous joints, which urdfdom allows.
  auto e = rejected(kLinks +
                    "<joint name='j1' type='revolute'><parent link='a'/><child link='b'/>"
                    "</joint>" +
                    revolute("j2", "b", "c"));
  EXPECT_EQ(e.kind(), Kind::kInvalidUrdf);
  EXPECT_NE(std::string(e.what()).find("[j1]"), std::string::npos) << e.what();
  e = rejected(kLinks +
               "<joint name='spin' type='continuous'><parent link='a'/><child link='b'/>"
               "<axis xyz='0 0 1'/></joint>" +
               revolute("j2", "b", "c"));
  EXPECT_EQ(e.kind(), Kind::kInvalidLimits);
  EXPECT_EQ(e.element(), "joint 'spin'");
}

TEST_F(UrdfErrors, JointToUnknownLink) {
  const auto e = rejected(kLinks + revolute("j1", "a", "zz"));
  EXPECT_EQ(e.kind(), Kind::kUnknownLink);
  EXPECT_STREQ(e.what(), "URDF joint 'j1': child link 'zz' is not defined");
}

TEST_F(UrdfErrors, DuplicateLink) {
  const auto e = rejected("<link name='a'/><link name='a'/>");
  EXPECT_EQ(e.kind(), Kind::kDuplicateName);
  EXPECT_STREQ(e.what(), "URDF link 'a': defined twice");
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

TEST_F(UrdfErrors, APackageIsFoundByNameBesideTheUrdfsFolderOrItsRobotsFolder) {
  // As compas_fab's robot library keeps a cell: ROBOT/urdf/x.urdf, its meshes in ROBOT/NAME/
  // (abb_irb4600_40_255) or in NAME/ beside ROBOT/ (ur_description).
  namespace fs = std::filesystem;
  fs::create_directories(dir_ / "robot" / "urdf");
  fs::create_directories(dir_ / "robot" / "inside" / "meshes");
  fs::create_directories(dir_ / "beside" / "meshes");
  fs::copy_file(dir_ / "part.obj", dir_ / "robot" / "inside" / "meshes" / "part.obj");
  fs::copy_file(dir_ / "part.obj", dir_ / "beside" / "meshes" / "part.obj");
  const std::string body =
      "<robot name='r'><link name='a'/><link name='b'><collision><geometry>"
      "<mesh filename='package://inside/meshes/part.obj'/></geometry></collision></link>"
      "<link name='c'><collision><geometry><mesh filename='package://beside/meshes/part.obj'/>"
      "</geometry></collision></link>" +
      revolute("j1", "a", "b") + revolute("j2", "b", "c") + "</robot>";
  const fs::path urdf = dir_ / "robot" / "urdf" / "robot.urdf";
  std::ofstream(urdf) << body;
  const auto model = loadRobotModelFile(urdf);
  EXPECT_TRUE(fs::equivalent(model->links()[*model->findLink("b")].collision_meshes[0].file,
                             dir_ / "robot" / "inside" / "meshes" / "part.obj"));
  EXPECT_TRUE(fs::equivalent(model->links()[*model->findLink("c")].collision_meshes[0].file,
                             dir_ / "beside" / "meshes" / "part.obj"));
  // A package folder given explicitly wins over the search.
  fs::create_directories(dir_ / "elsewhere" / "meshes");
  fs::copy_file(dir_ / "part.obj", dir_ / "elsewhere" / "meshes" / "part.obj");
  UrdfOptions options;
  options.package_dirs["beside"] = dir_ / "elsewhere";
  const auto given = loadRobotModelFile(urdf, options);
  EXPECT_EQ(given->links()[*given->findLink("c")].collision_meshes[0].file,
            dir_ / "elsewhere" / "meshes" / "part.obj");
  // One that is nowhere: the error says where it looked and how to give it.
  fs::remove_all(dir_ / "beside");
  try {
    loadRobotModelFile(urdf);
    ADD_FAILURE() << "a missing package was accepted";
  } catch (const UrdfError& e) {
    EXPECT_EQ(e.kind(), Kind::kMissingMesh);
    EXPECT_EQ(e.element(), "link 'c'");
    const std::string what = e.what();
    EXPECT_NE(what.find("package 'beside' is not known (looked for " +
                        (dir_ / "robot" / "urdf" / "beside").string()),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("--package-dir beside=DIR"), std::string::npos) << what;
  }
}

TEST_F(UrdfErrors, PrimitiveCollisionShapesAreMeshedAsTheirShapes) {
  // As the panda's fingers (boxes) and self-collision capsules (cylinders and spheres) have them.
  const std::string body =
      "<link name='a'/><link name='b'><collision><origin xyz='0.1 0 0'/><geometry>"
      "<box size='0.2 0.4 0.6'/></geometry></collision><collision><geometry>"
      "<cylinder radius='0.05' length='0.3'/></geometry></collision><collision><geometry>"
      "<sphere radius='0.07'/></geometry></collision></link><link name='c'/>" +
      revolute("j1", "a", "b") + revolute("j2", "b", "c");
  const auto model = loadRobotModelFile(write(body));
  const auto& pieces = model->links()[*model->findLink("b")].collision_meshes;
  ASSERT_EQ(pieces.size(), 3u);
  EXPECT_EQ(pieces[0].shape, CollisionMesh::Shape::kBox);
  EXPECT_TRUE(pieces[0].size.isApprox(Eigen::Vector3d(0.2, 0.4, 0.6)));
  EXPECT_EQ(pieces[1].shape, CollisionMesh::Shape::kCylinder);
  EXPECT_TRUE(pieces[1].size.isApprox(Eigen::Vector3d(0.05, 0.3, 0.0)));
  EXPECT_EQ(pieces[2].shape, CollisionMesh::Shape::kSphere);
  EXPECT_DOUBLE_EQ(pieces[2].size.x(), 0.07);
  const geometry::TriangleMesh mesh = linkCollisionMesh(*model, *model->findLink("b"));
  const Eigen::AlignedBox3d box = geometry::bounds(mesh);
  EXPECT_NEAR(box.max().x(), 0.2, 1e-12);  // the box, moved by its origin, is the widest
  EXPECT_NEAR(box.max().z(), 0.3, 1e-12);
  EXPECT_NEAR(box.min().y(), -0.2, 1e-12);

  const auto flat = rejected(
      "<link name='a'/><link name='b'><collision><geometry><box size='0.2 0 0.6'/></geometry>"
      "</collision></link><link name='c'/>" +
      revolute("j1", "a", "b") + revolute("j2", "b", "c"));
  EXPECT_EQ(flat.element(), "link 'b'");
  EXPECT_NE(std::string(flat.what()).find("box needs positive finite sizes"), std::string::npos)
      << flat.what();
}

// A mimic joint (the panda's second finger) follows its leader: no stacked index of its own, its
// link placed at multiplier * leader + offset, its Jacobian column the leader's (checked by finite
// differences); one that cannot follow is a typed error naming it.
TEST_F(UrdfErrors, AMimicJointFollowsItsLeader) {
  auto finger = [](const std::string& name, const std::string& child, const std::string& extra) {
    return "<joint name='" + name + "' type='prismatic'><parent link='a'/><child link='" + child +
           "'/><origin xyz='0.1 0 0'/><axis xyz='0 1 0'/>"
           "<limit lower='0' upper='0.04' velocity='0.2' effort='1'/>" +
           extra + "</joint>";
  };
  const std::string base = kLinks + "<link name='d'/>";
  const auto model = loadRobotModelFile(
      write(base + finger("f1", "b", "") +
            finger("f2", "c", "<mimic joint='f1' multiplier='-2' offset='0.01'/>") +
            revolute("j3", "c", "d")));
  ASSERT_EQ(model->dof(), 2);  // f1 and j3
  const Joint& f2 = model->joints()[*model->findJoint("f2")];
  EXPECT_EQ(f2.q_index, -1);
  EXPECT_EQ(f2.mimic_of, *model->findJoint("f1"));
  const int c = *model->findLink("c");
  const int d = *model->findLink("d");
  EXPECT_EQ(std::vector<int>(model->supportingJoints(d).begin(), model->supportingJoints(d).end()),
            (std::vector<int>{0, 1}));
  KinematicsWorkspace ws(*model);
  Eigen::VectorXd q(2);
  q << 0.03, 0.4;
  forwardKinematics(*model, ws, q);
  EXPECT_NEAR(ws.X_WL(c).translation().y(), -2.0 * 0.03 + 0.01, 1e-12);
  EXPECT_NEAR(ws.X_WL(*model->findLink("b")).translation().y(), 0.03, 1e-12);
  const Eigen::Vector3d p_L(0.05, 0.02, 0.3);
  Eigen::Matrix3Xd J(3, 2);
  pointJacobian(*model, ws, d, p_L, J);
  for (int i = 0; i < 2; ++i) {
    const double h = 1e-6;
    Eigen::VectorXd up = q, down = q;
    up[i] += h;
    down[i] -= h;
    forwardKinematics(*model, ws, up);
    const Eigen::Vector3d p_up = ws.X_WL(d) * p_L;
    forwardKinematics(*model, ws, down);
    const Eigen::Vector3d p_down = ws.X_WL(d) * p_L;
    EXPECT_LT((J.col(i) - (p_up - p_down) / (2 * h)).norm(), 1e-6) << "column " << i;
  }
  EXPECT_NEAR(J(1, 0), -2.0, 1e-12);  // the mimic's rate per unit of its leader

  auto refusal = [&](const std::string& joints) { return rejected(base + joints); };
  const auto unknown = refusal(finger("f1", "b", "") + finger("f2", "c", "<mimic joint='nope'/>") +
                               revolute("j3", "c", "d"));
  EXPECT_EQ(unknown.kind(), Kind::kUnknownJoint);
  EXPECT_EQ(unknown.element(), "joint 'f2'");
  EXPECT_STREQ(unknown.what(), "URDF joint 'f2': mimics joint 'nope', which is not defined");
  const auto of_fixed =
      refusal("<joint name='f1' type='fixed'><parent link='a'/><child link='b'/></joint>" +
              finger("f2", "c", "<mimic joint='f1'/>") + revolute("j3", "c", "d"));
  EXPECT_EQ(of_fixed.kind(), Kind::kInvalidUrdf);
  EXPECT_NE(std::string(of_fixed.what()).find("which is fixed"), std::string::npos)
      << of_fixed.what();
  const auto below =
      refusal(finger("f1", "b", "") + revolute("j2", "b", "c") +
              "<joint name='j3' type='revolute'><parent link='c'/><child link='d'/>"
              "<axis xyz='0 0 1'/><limit lower='-1' upper='1' velocity='1' effort='1'/>"
              "<mimic joint='f1'/></joint>");
  EXPECT_EQ(below.element(), "joint 'j3'");
  EXPECT_NE(std::string(below.what()).find("a leader above its mimic is not supported"),
            std::string::npos)
      << below.what();
}

// SRDF groups: chains (base to tip), joints, links (their parent joint), subgroups; fixed joints
// and groups without an actuated joint left out; every bad reference a typed error naming it.
TEST_F(UrdfErrors, SrdfGroupsJoinTheModelAndBadOnesAreNamed) {
  const std::string urdf = kLinks + "<link name='d'/>" + revolute("j1", "a", "b") +
                           revolute("j2", "b", "c") +
                           "<joint name='j3' type='fixed'><parent link='c'/><child link='d'/>"
                           "</joint>";
  auto load = [&](const std::string& groups) {
    UrdfOptions options;
    options.srdf = "<robot name='r'>" + groups + "<disable_collisions link1='a' link2='b' " +
                   "reason='Adjacent'/></robot>";
    return loadRobotModelFile(write(urdf), options);
  };
  const auto model = load(
      "<group name='arm'><chain base_link='a' tip_link='d'/></group>"
      "<group name='both'><group name='wrist'/><joint name='j1'/></group>"
      "<group name='wrist'><link name='c'/></group>"
      "<group name='tool'><link name='d'/><joint name='j3'/></group>");
  ASSERT_EQ(model->groups().size(), 3u);  // 'tool' has no actuated joint
  EXPECT_EQ(model->findGroup("arm")->q_indices, (std::vector<int>{0, 1}));
  EXPECT_EQ(model->findGroup("both")->q_indices, (std::vector<int>{1, 0}));
  EXPECT_EQ(model->findGroup("wrist")->q_indices, (std::vector<int>{1}));
  EXPECT_EQ(model->findGroup("tool"), nullptr);

  auto refused = [&](const std::string& groups) {
    try {
      load(groups);
    } catch (const UrdfError& e) {
      return e;
    }
    ADD_FAILURE() << "SRDF accepted: " << groups;
    return UrdfError(Kind::kInvalidUrdf, "", "");
  };
  const UrdfError unknown_joint = refused("<group name='g'><joint name='j9'/></group>");
  EXPECT_EQ(unknown_joint.kind(), Kind::kUnknownJoint);
  EXPECT_STREQ(unknown_joint.what(), "SRDF group 'g': joint 'j9' is not in the URDF");
  const UrdfError unknown_link = refused("<group name='g'><link name='z'/></group>");
  EXPECT_EQ(unknown_link.kind(), Kind::kUnknownLink);
  const UrdfError upside_down =
      refused("<group name='g'><chain base_link='c' tip_link='a'/></group>");
  EXPECT_EQ(upside_down.kind(), Kind::kInvalidSrdf);
  EXPECT_STREQ(upside_down.what(),
               "SRDF group 'g': is not a chain: link 'a' does not descend from 'c'");
  const UrdfError cycle =
      refused("<group name='g'><group name='h'/></group><group name='h'><group name='g'/></group>");
  EXPECT_EQ(cycle.kind(), Kind::kInvalidSrdf);
  EXPECT_NE(std::string(cycle.what()).find("contains itself through its subgroups"),
            std::string::npos);
  EXPECT_EQ(refused("<group name='g'><group name='nope'/></group>").kind(), Kind::kInvalidSrdf);
  EXPECT_EQ(refused("<group name='g'><joint name='j1'/></group><group name='g'/>").kind(),
            Kind::kDuplicateName);
  UrdfOptions malformed;
  malformed.srdf = "<robot><group name='g'>";
  try {
    loadRobotModelFile(write(urdf), malformed);
    ADD_FAILURE() << "malformed SRDF accepted";
  } catch (const UrdfError& e) {
    EXPECT_EQ(e.kind(), Kind::kMalformedXml);
    EXPECT_EQ(std::string(e.what()).rfind("SRDF document: malformed XML", 0), 0u) << e.what();
  }
}

// SRDF end effectors (tools at their parent link, the <cast> block's TCP winning), group states
// and collision rules (disabled pairs, a disable_default_collisions link's pairs less the
// re-enabled ones), each bad reference named.
TEST_F(UrdfErrors, SrdfEndEffectorsStatesAndDisabledPairsJoinTheModel) {
  const std::string urdf = kLinks + "<link name='d'/>" + revolute("j1", "a", "b") +
                           revolute("j2", "b", "c") +
                           "<joint name='j3' type='fixed'><parent link='c'/><child link='d'/>"
                           "</joint>";
  const std::string groups = "<group name='arm'><chain base_link='a' tip_link='d'/></group>";
  auto load = [&](const std::string& rest, const std::string& cast = "") {
    UrdfOptions options;
    options.srdf = "<robot name='r'>" + groups + rest + "</robot>";
    std::string with_cast = urdf;
    if (!cast.empty()) with_cast += "<cast>" + cast + "</cast>";
    return loadRobotModelFile(write(with_cast), options);
  };
  const auto model = load(
      "<end_effector name='flange' parent_link='d' group='arm'/>"
      "<end_effector name='tip' parent_link='d' group='arm' parent_group='arm'/>"
      "<group_state name='home' group='arm'><joint name='j1' value='0.25'/>"
      "<joint name='j2' value='-0.5'/><joint name='j3' value='0'/></group_state>"
      "<disable_collisions link1='a' link2='c' reason='Never'/>"
      "<disable_collisions link1='c' link2='c' reason='Never'/>"
      "<disable_default_collisions link='d'/>"
      "<enable_collisions link1='d' link2='b'/>");
  ASSERT_EQ(model->tools().size(), 2u);
  EXPECT_EQ(model->tools()[0].name, "flange");
  EXPECT_EQ(model->tools()[0].group, "arm");
  EXPECT_EQ(model->tools()[0].link, *model->findLink("d"));
  EXPECT_TRUE(model->tools()[0].X_LT.isApprox(Eigen::Isometry3d::Identity()));
  const NamedState* home = model->findNamedState("arm", "home");
  ASSERT_NE(home, nullptr);
  EXPECT_EQ(home->values, (std::vector<std::pair<int, double>>{{0, 0.25}, {1, -0.5}}));
  EXPECT_EQ(model->findNamedState("arm", "away"), nullptr);
  std::vector<std::tuple<std::string, std::string, std::string>> pairs;
  for (const DisabledCollision& d : model->disabledCollisions()) {
    pairs.emplace_back(model->links()[d.a].name, model->links()[d.b].name, d.reason);
  }
  EXPECT_EQ(pairs, (std::vector<std::tuple<std::string, std::string, std::string>>{
                       {"a", "c", "Never"}, {"a", "d", "Default"}, {"c", "d", "Default"}}));

  // The <cast> block's tool of the same name keeps its TCP.
  const auto with_tcp = load("<end_effector name='flange' parent_link='d' group='arm'/>",
                             "<group name='g'><joint name='j1'/></group>"
                             "<tool name='flange' group='g' link='d'><tcp xyz='0 0 0.2'/></tool>");
  ASSERT_EQ(with_tcp->tools().size(), 1u);
  EXPECT_DOUBLE_EQ(with_tcp->tools()[0].X_LT.translation().z(), 0.2);

  auto refused = [&](const std::string& rest) {
    try {
      load(rest);
    } catch (const UrdfError& e) {
      return e;
    }
    ADD_FAILURE() << "SRDF accepted: " << rest;
    return UrdfError(Kind::kInvalidUrdf, "", "");
  };
  const UrdfError unknown = refused("<disable_collisions link1='a' link2='z' reason='Never'/>");
  EXPECT_EQ(unknown.kind(), Kind::kUnknownLink);
  EXPECT_STREQ(unknown.what(), "SRDF <disable_collisions>: link 'z' is not in the URDF");
  const UrdfError state =
      refused("<group_state name='home' group='arm'><joint name='j9' value='0'/></group_state>");
  EXPECT_EQ(state.kind(), Kind::kUnknownJoint);
  EXPECT_STREQ(state.what(), "SRDF group_state 'home' of 'arm': joint 'j9' is not in the URDF");
  EXPECT_EQ(refused("<group_state name='home' group='arm'><joint name='j1' value='9'/>"
                    "</group_state>")
                .kind(),
            Kind::kInvalidLimits);
  EXPECT_EQ(refused("<group_state name='home' group='arm'><joint name='j1' value='x'/>"
                    "</group_state>")
                .kind(),
            Kind::kInvalidSrdf);
  EXPECT_EQ(
      refused("<end_effector name='e' parent_link='d' group='arm' parent_group='none'/>").kind(),
      Kind::kInvalidSrdf);
}

// Visual geometry is read for drawing: a visual mesh not found is a warning and is left out; a
// link with visual geometry only is planned with it, with a warning.
TEST_F(UrdfErrors, VisualMeshesAreDrawnAndMissingOnesAreWarnings) {
  const std::string body =
      "<link name='a'/>"
      "<link name='b'><visual><geometry><mesh filename='gone.dae'/></geometry></visual>"
      "<visual><origin xyz='0 0 1'/><geometry><mesh filename='part.obj'/></geometry></visual>"
      "<collision><geometry><box size='1 1 1'/></geometry></collision></link>"
      "<link name='c'><visual><geometry><sphere radius='0.2'/></geometry></visual></link>" +
      revolute("j1", "a", "b") + revolute("j2", "b", "c");
  std::vector<std::string> warnings;
  const auto model = loadRobotModelFile(write(body), {}, &warnings);
  const Link& b = model->links()[*model->findLink("b")];
  ASSERT_EQ(b.visual_meshes.size(), 1u);
  EXPECT_EQ(b.visual_meshes[0].file, dir_ / "part.obj");
  EXPECT_EQ(b.collision_meshes.size(), 1u);
  EXPECT_EQ(b.collision_meshes[0].shape, CollisionMesh::Shape::kBox);
  const Link& c = model->links()[*model->findLink("c")];
  ASSERT_EQ(c.collision_meshes.size(), 1u);  // its visual sphere stands in
  EXPECT_EQ(c.collision_meshes[0].shape, CollisionMesh::Shape::kSphere);
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_NE(warnings[0].find("link 'b': visual mesh file 'gone.dae' not found"), std::string::npos)
      << warnings[0];
  EXPECT_NE(warnings[1].find("link 'c' has no collision geometry"), std::string::npos)
      << warnings[1];
  // Drawn: the visual mesh where there is one (the triangle lifted by its origin), else the
  // collision geometry.
  const geometry::TriangleMesh drawn = linkVisualMesh(*model, *model->findLink("b"));
  ASSERT_EQ(drawn.triangles.size(), 1u);
  EXPECT_DOUBLE_EQ(drawn.vertices[0].z(), 1.0);
  EXPECT_EQ(linkVisualMesh(*model, *model->findLink("c")).triangles.size(),
            linkCollisionMesh(*model, *model->findLink("c")).triangles.size());
}

// An uploaded cell's meshes are given one by one under the URIs the URDF writes: nothing else is
// looked up, and a collision URI not given is an error naming the link and the URI.
TEST_F(UrdfErrors, GivenMeshFilesAreTheOnlyOnes) {
  const std::string body =
      "<link name='a'/><link name='b'><collision><geometry>"
      "<mesh filename='package://cell/meshes/b.stl'/></geometry></collision></link>" +
      revolute("j1", "a", "b");
  UrdfOptions options;
  options.mesh_files.emplace();
  (*options.mesh_files)["package://cell/meshes/b.stl"] = dir_ / "part.obj";
  const auto model = loadRobotModel("<robot name='r'>" + body + "</robot>", options);
  EXPECT_EQ(model->links()[*model->findLink("b")].collision_meshes[0].file, dir_ / "part.obj");
  options.mesh_files->clear();  // given, but not this one
  options.package_dirs["cell"] = dir_;
  try {
    loadRobotModel("<robot name='r'>" + body + "</robot>", options);
    ADD_FAILURE() << "accepted";
  } catch (const UrdfError& e) {
    EXPECT_EQ(e.kind(), Kind::kMissingMesh);
    EXPECT_EQ(std::string(e.what()),
              "URDF link 'b': mesh 'package://cell/meshes/b.stl' is not among the meshes given");
  }
}

// A <cast> block given apart from the URDF reads as the URDF's own would, its errors say so,
// and it cannot come twice; its tools can name the SRDF's groups.
TEST_F(UrdfErrors, ACastBlockGivenApartNamesItselfInItsErrors) {
  const std::string urdf = "<robot name='r'>" + kLinks + revolute("j1", "a", "b") +
                           revolute("j2", "b", "c") + "</robot>";
  UrdfOptions options;
  options.srdf =
      "<robot name='r'><group name='arm'><chain base_link='a' tip_link='c'/></group>"
      "</robot>";
  options.cast_xml =
      "<cast><tool name='pen' group='arm' link='c'><tcp xyz='0 0 0.1'/></tool>"
      "<acceleration joint='j2' limit='4'/></cast>";
  const auto model = loadRobotModel(urdf, options);
  ASSERT_EQ(model->tools().size(), 1u);
  EXPECT_EQ(model->tools()[0].group, "arm");
  EXPECT_DOUBLE_EQ(model->tools()[0].X_LT.translation().z(), 0.1);
  EXPECT_DOUBLE_EQ(model->actuatedJoint(1).limits.acceleration, 4.0);

  options.cast_xml = "<cast><tool name='pen' group='legs' link='c'/></cast>";
  try {
    loadRobotModel(urdf, options);
    ADD_FAILURE() << "accepted";
  } catch (const UrdfError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("cast block tool 'pen': group 'legs'", 0), 0u)
        << e.what();
  }
  options.cast_xml = "<cast><acceleration joint='j2' limit='4'/></cast>";
  const std::string both = "<robot name='r'>" + kLinks + revolute("j1", "a", "b") +
                           revolute("j2", "b", "c") + "<cast/></robot>";
  try {
    loadRobotModel(both, options);
    ADD_FAILURE() << "accepted";
  } catch (const UrdfError& e) {
    EXPECT_EQ(e.kind(), Kind::kInvalidCastBlock);
    EXPECT_NE(std::string(e.what()).find("give it once"), std::string::npos) << e.what();
  }
}

// A link whose collisions the SRDF disables by default stays out of the world (MoveIt's default
// entry covers it), as the panda's self-collision capsules do.
TEST_F(UrdfErrors, ADefaultDisabledLinkDoesNotMeetTheScene) {
  const std::string urdf = "<robot name='r'>" + kLinks + revolute("j1", "a", "b") +
                           revolute("j2", "b", "c") + "</robot>";
  UrdfOptions options;
  options.srdf =
      "<robot name='r'><disable_default_collisions link='b'/>"
      "<enable_collisions link1='b' link2='a'/></robot>";
  const auto model = loadRobotModel(urdf, options);
  EXPECT_FALSE(model->links()[*model->findLink("b")].meetsScene());
  EXPECT_TRUE(model->links()[*model->findLink("c")].meetsScene());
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

  e = rejected(tree + "<cast/><cast/>");
  EXPECT_STREQ(e.what(), "URDF <cast>: appears more than once");

  e = rejected(tree +
               "<cast><group name='g'><joint name='j1'/></group>"
               "<tool name='t' group='g' link='c'/><tool name='t' group='g' link='b'/>"
               "</cast>");
  EXPECT_STREQ(e.what(), "URDF tool 't': defined twice");

  e = rejected(tree +
               "<cast><acceleration joint='j1' limit='2'/>"
               "<acceleration joint='j1' limit='3'/></cast>");
  EXPECT_STREQ(e.what(), "URDF acceleration of joint 'j1': given twice");
}

TEST_F(UrdfErrors, CablesNameTheirAttachmentsInputsAndParameters) {
  const std::string tree = kLinks + revolute("j1", "a", "b") + revolute("j2", "b", "c");
  const std::string group = "<group name='arm'><joint name='j1'/><joint name='j2'/></group>";
  const auto cable = [&](const std::string& attributes, const std::string& children) {
    return tree + "<cast>" + group + "<cable name='hose' group='arm' frame='a' " + attributes +
           ">" + children + "</cable></cast>";
  };
  const std::string numbers =
      "rest_length='1.25' radius='0.04' mass_per_m='1.5' bending_stiffness='0'";
  const std::string ends = "<attach link='b' xyz='0.1 0 0.05'/><attach link='c' xyz='0 0 0.1'/>";
  const auto model = loadRobotModelFile(write(cable(numbers, ends + "<input joint='j2'/>")));
  ASSERT_EQ(model->cables().size(), 1u);
  const Cable& hose = model->cables()[0];
  EXPECT_EQ(hose.name, "hose");
  EXPECT_EQ(hose.group, "arm");
  EXPECT_EQ(hose.frame_link, 0);
  EXPECT_EQ(hose.link_a, 1);
  EXPECT_TRUE(hose.p_a.isApprox(Eigen::Vector3d(0.1, 0, 0.05)));
  EXPECT_EQ(hose.link_b, 2);
  EXPECT_EQ(hose.inputs, (std::vector<int>{1}));
  EXPECT_DOUBLE_EQ(hose.rest_length_m, 1.25);
  EXPECT_DOUBLE_EQ(hose.bending_stiffness_Nm2, 0.0);  // a chain: allowed
  EXPECT_EQ(hose.model, Cable::Model::kCurve);        // the default
  const auto enveloped =
      loadRobotModelFile(write(cable("model='envelope' " + numbers, ends + "<input joint='j2'/>")));
  EXPECT_EQ(enveloped->cables()[0].model, Cable::Model::kEnvelope);

  auto e = rejected(cable("rest_length='-1' radius='0.04' mass_per_m='1.5' bending_stiffness='0'",
                          ends + "<input joint='j2'/>"));
  EXPECT_EQ(e.kind(), Kind::kInvalidCastBlock);
  EXPECT_STREQ(e.what(), "URDF cable 'hose': rest_length=\"-1\" must be a positive finite number");
  e = rejected(cable("rest_length='1' radius='nan' mass_per_m='1.5' bending_stiffness='0'",
                     ends + "<input joint='j2'/>"));
  EXPECT_NE(std::string(e.what()).find("radius"), std::string::npos) << e.what();
  e = rejected(
      cable("rest_length='1' radius='0.04' mass_per_m='1.5'", ends + "<input joint='j2'/>"));
  EXPECT_STREQ(e.what(), "URDF cable 'hose': missing attribute 'bending_stiffness'");
  e = rejected(cable("model='spline' " + numbers, ends + "<input joint='j2'/>"));
  EXPECT_STREQ(e.what(), "URDF cable 'hose': model=\"spline\" must be \"curve\" or \"envelope\"");
  e = rejected(cable(numbers, "<attach link='b' xyz='0 0 0'/><input joint='j2'/>"));
  EXPECT_STREQ(e.what(), "URDF cable 'hose': needs two <attach link xyz>");
  e = rejected(cable(numbers, ends + "<attach link='a' xyz='0 0 0'/><input joint='j2'/>"));
  EXPECT_STREQ(e.what(), "URDF cable 'hose': has three <attach>");
  e = rejected(cable(numbers,
                     "<attach link='z' xyz='0 0 0'/><attach link='c' xyz='0 0 0'/>"
                     "<input joint='j2'/>"));
  EXPECT_EQ(e.kind(), Kind::kUnknownLink);
  e = rejected(cable(numbers, ends));
  EXPECT_STREQ(e.what(), "URDF cable 'hose': needs at least one <input joint>");
  e = rejected(cable(numbers, ends + "<input joint='j2'/><input joint='j2'/>"));
  EXPECT_STREQ(e.what(), "URDF cable 'hose': lists input joint 'j2' twice");
  e = rejected(tree +
               "<cast><group name='arm'><joint name='j1'/></group><cable name='hose' "
               "group='arm' frame='a' " +
               numbers + ">" + ends + "<input joint='j2'/></cable></cast>");
  EXPECT_STREQ(e.what(), "URDF cable 'hose': input joint 'j2' is not in group 'arm'");
  e = rejected(tree + "<cast><cable name='hose' group='arm' frame='a' " + numbers + ">" + ends +
               "<input joint='j2'/></cable>" + group + "</cast>");
  EXPECT_NE(std::string(e.what()).find("define groups before cables"), std::string::npos)
      << e.what();
}

TEST_F(UrdfErrors, TcpAcceptsAnyWhitespace) {
  const auto model = loadRobotModelFile(
      write(kLinks + revolute("j1", "a", "b") + revolute("j2", "b", "c") +
            "<cast><group name='g'><joint name='j1'/></group><tool name='t' group='g' link='c'>"
            "<tcp xyz='0\t0  0.25 ' rpy=' 0 0 0'/></tool></cast>"));
  EXPECT_TRUE(model->tools()[0].X_LT.translation().isApprox(Eigen::Vector3d(0, 0, 0.25)));
}

TEST_F(UrdfErrors, GeneralAxesContinuousLimitsAndMeshPlacement) {
  // j1 revolute about (0.6, 0, -0.8) after an origin rotated Rz(pi/2); j2 prismatic along
  // (1,1,1)/sqrt(3); j3 continuous. Poses worked out by hand: rotation by pi about a is
  // 2 a a^T - I = [[-0.28,0,-0.96],[0,-1,0],[-0.96,0,0.28]], R_b = Rz(pi/2) (2aa^T - I).
  const std::string links =
      kLinks +
      "<link name='d'><collision><origin xyz='0.1 0.2 0.3' rpy='0 0 0'/><geometry>"
      "<mesh filename='file://" +
      (dir_ / "part.obj").string() + "' scale='0.001 0.001 0.002'/></geometry></collision></link>";
  const auto model = loadRobotModelFile(
      write(links + "<joint name='j1' type='revolute'><parent link='a'/><child link='b'/>"
                    "<origin xyz='1 0 0' rpy='0 0 1.5707963267948966'/><axis xyz='0.6 0 -0.8'/>"
                    "<limit lower='-4' upper='4' velocity='1' effort='0'/></joint>"
                    "<joint name='j2' type='prismatic'><parent link='b'/><child link='c'/>"
                    "<origin xyz='0 0 1'/><axis xyz='1 1 1'/>"
                    "<limit lower='0' upper='2' velocity='1' effort='0'/></joint>"
                    "<joint name='j3' type='continuous'><parent link='c'/><child link='d'/>"
                    "<axis xyz='0 0 1'/><limit velocity='2' effort='0'/></joint>"));
  ASSERT_EQ(model->dof(), 3);
  EXPECT_DOUBLE_EQ(model->actuatedJoint(2).limits.lower, -2.0 * 3.141592653589793);
  EXPECT_DOUBLE_EQ(model->actuatedJoint(2).limits.upper, 2.0 * 3.141592653589793);
  const CollisionMesh& mesh = model->links()[*model->findLink("d")].collision_meshes[0];
  EXPECT_EQ(mesh.file, dir_ / "part.obj");
  EXPECT_TRUE(mesh.scale.isApprox(Eigen::Vector3d(0.001, 0.001, 0.002)));
  EXPECT_TRUE(mesh.X_LG.translation().isApprox(Eigen::Vector3d(0.1, 0.2, 0.3)));

  KinematicsWorkspace ws(*model);
  forwardKinematics(*model, ws, Eigen::Vector3d(3.141592653589793, std::sqrt(3.0), 0.0));
  Eigen::Matrix3d R_b;
  R_b << 0, 1, 0, -0.28, 0, -0.96, -0.96, 0, 0.28;
  const Eigen::Isometry3d& X_b = ws.X_WL(*model->findLink("b"));
  EXPECT_LT((X_b.linear() - R_b).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((X_b.translation() - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
  // p_c = p_b + R_b (0,0,1) + R_b (1,1,1) = (2, -2.2, -0.4).
  const Eigen::Vector3d p_c = ws.X_WL(*model->findLink("c")).translation();
  EXPECT_LT((p_c - Eigen::Vector3d(2, -2.2, -0.4)).norm(), 1e-12) << p_c.transpose();
}

}  // namespace
}  // namespace cast::robot
