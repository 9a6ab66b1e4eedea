// The cable envelopes in the certificate (certification.hpp, SphereBody): a box placed where
// robot1's tool loop is, but none of its links are, is caught and named; without it the loop,
// which lies round its own wrist and tool, passes (it is not checked against its own arm).

#include "cast/planning/certification.hpp"
#include "cast/planning/gpmp.hpp"
#include "cast/planning/robot_geometry.hpp"
#include "cast/robot/builtin_robots.hpp"
#include "support/collision_fixture.hpp"
#include "support/meshes.hpp"

#include <gtest/gtest.h>

#include <algorithm>

namespace cast::planning {
namespace {

TimedTrajectory sweep() {
  const auto robot = testing::barLab();
  Eigen::VectorXd start = testing::reachingDown();
  Eigen::VectorXd goal = start;
  start[0] = 3.5;
  goal[0] = 5.5;
  return timeParameterize(*robot, straightLine(start, goal, 6, 5.0), 1.0);
}

std::vector<SphereBody> barLabEnvelopes() {
  const auto robot = testing::barLab();
  return envelopeBodies(*robot,
                        cable::loadCableEnvelopes(*robot, robot::builtinRobotsDir() / "bar_lab"));
}

TEST(EnvelopeCertification, CatchesAHousingContactTheLinksDoNotHave) {
  const auto robot = testing::barLab();
  const MeshCertifier bare(robot);
  const MeshCertifier with_loops(robot, barLabEnvelopes());
  ASSERT_EQ(with_loops.sphereBodies().size(), 2u);
  const SphereBody& loop = with_loops.sphereBodies()[0];
  ASSERT_EQ(loop.name, "robot1_tool_loop");
  const TimedTrajectory trajectory = sweep();

  // Without an obstacle the loops pass: they lie round their own wrist and tool.
  const Certificate free = with_loops.certify(*testing::barLabCollision(), {}, trajectory);
  EXPECT_TRUE(free.collision_free) << free.violation;

  // A 4 cm box at a loop sphere's centre (world, at the sweep's middle sample), choosing the
  // sphere farthest from link_5's origin whose box the links' meshes clear.
  robot::KinematicsWorkspace ws(*robot);
  const TimedSample& middle = trajectory.samples[trajectory.samples.size() / 2];
  robot::forwardKinematics(*robot, ws, middle.q);
  std::vector<geometry::Sphere> order = loop.spheres;
  std::sort(order.begin(), order.end(),
            [](const auto& a, const auto& b) { return a.center.norm() > b.center.norm(); });
  bool planted = false;
  for (const geometry::Sphere& sphere : order) {
    const Eigen::Vector3d p_W = ws.X_WL(loop.link) * sphere.center;
    CertifyScene scene;
    scene.obstacles.push_back(std::make_shared<const geometry::MeshBvh>(
        testing::placedBox({0.04, 0.04, 0.04}, p_W), "hose_catcher"));
    const Certificate links_only = bare.certify(*testing::barLabCollision(), scene, trajectory);
    if (!links_only.collision_free) continue;
    planted = true;
    const Certificate c = with_loops.certify(*testing::barLabCollision(), scene, trajectory);
    EXPECT_FALSE(c.collision_free);
    EXPECT_FALSE(c.passed());
    EXPECT_NE(c.violation.find("robot1_tool_loop touches 'hose_catcher'"), std::string::npos)
        << c.violation;
    EXPECT_EQ(c.obstacle.link, "robot1_tool_loop");
    EXPECT_EQ(c.obstacle.distance_m, 0.0);
    // The clearance at that configuration names the loop too.
    const std::vector<Eigen::VectorXd> at{middle.q};
    const auto clearance =
        with_loops.clearances(*testing::barLabCollision(), scene, trajectory, at);
    EXPECT_EQ(clearance[0].obstacle.link, "robot1_tool_loop");
    EXPECT_EQ(clearance[0].obstacle.distance_m, 0.0);
    break;
  }
  EXPECT_TRUE(planted) << "no loop sphere whose centre the links clear";
}

TEST(EnvelopeCertification, RefusesASphereBodyOnAnUnknownLink) {
  try {
    const MeshCertifier certifier(testing::barLab(), {{9999, "hose", {{{0, 0, 0}, 0.1}}}});
    FAIL() << "no error";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("sphere body 'hose': link 9999"), std::string::npos);
  }
}

}  // namespace
}  // namespace cast::planning
