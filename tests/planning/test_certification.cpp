// Mesh-level certification of timed trajectories: a sweep through a box is caught and named;
// a sweep past it is free with a mesh clearance no smaller than the sphere-level one (spheres
// contain the meshes) and checks dense enough for 1 cm steps.

#include "cast/planning/certification.hpp"
#include "cast/planning/gpmp.hpp"
#include "support/collision_fixture.hpp"
#include "support/meshes.hpp"

#include <gtest/gtest.h>

namespace cast::planning {
namespace {

TimedTrajectory sweep(double x_from, double x_to) {
  const auto robot = testing::barLab();
  Eigen::VectorXd start = testing::reachingDown();
  Eigen::VectorXd goal = start;
  start[0] = x_from;
  goal[0] = x_to;
  return timeParameterize(*robot, straightLine(start, goal, 6, 5.0), 1.0);
}

CertifyScene sceneOf(const std::string& id, const geometry::TriangleMesh& mesh) {
  CertifyScene scene;
  scene.obstacles.push_back(std::make_shared<const geometry::MeshBvh>(mesh, id));
  return scene;
}

TEST(Certification, CatchesAndNamesAContact) {
  // robot1's TCP moves along x at z 1.56 through the top of this box.
  const MeshCertifier certifier(testing::barLab());
  const CertifyScene scene =
      sceneOf("crate", testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.45}));
  const Certificate c = certifier.certify(*testing::barLabCollision(), scene, sweep(3.5, 5.5));
  EXPECT_FALSE(c.collision_free);
  EXPECT_NE(c.violation.find("touches 'crate'"), std::string::npos) << c.violation;
  EXPECT_NE(c.violation.find("robot1_"), std::string::npos) << c.violation;
  EXPECT_EQ(c.obstacle.distance_m, 0.0);
  EXPECT_EQ(c.obstacle.other, "crate");
}

TEST(Certification, FreeSweepReportsTheExactClearance) {
  // The same sweep over a lower box: the gripper's jaws (bottom at z 1.857 - 0.33 = 1.527) pass
  // 0.327 m above its top (z 1.2).
  const MeshCertifier certifier(testing::barLab());
  const CertifyScene scene =
      sceneOf("crate", testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.05}));
  const TimedTrajectory trajectory = sweep(3.5, 5.5);
  const Certificate c = certifier.certify(*testing::barLabCollision(), scene, trajectory);
  EXPECT_TRUE(c.collision_free) << c.violation;
  EXPECT_TRUE(c.violation.empty());
  EXPECT_NEAR(c.obstacle.distance_m, 0.327, 0.005);
  EXPECT_EQ(c.obstacle.other, "crate");
  EXPECT_EQ(c.obstacle.link, "robot1_gripper");
  EXPECT_GT(c.self.distance_m, 0.0);
  EXPECT_GE(c.configurations, trajectory.samples.size());
}

TEST(Certification, StepsAreDenseEnoughForFastMotions) {
  // A fast joint-1 swing between two samples far apart is subdivided.
  const auto robot = testing::barLab();
  Eigen::VectorXd a = testing::reachingDown();
  Eigen::VectorXd b = a;
  b[3] = 1.0;  // robot1_joint_1 turns 1 rad
  TimedTrajectory trajectory;
  trajectory.samples = {{0.0, a, Eigen::VectorXd::Zero(18), Eigen::VectorXd::Zero(18)},
                        {1.0, b, Eigen::VectorXd::Zero(18), Eigen::VectorXd::Zero(18)}};
  trajectory.duration_s = 1.0;
  const MeshCertifier certifier(testing::barLab());
  const Certificate c = certifier.certify(*testing::barLabCollision(), {}, trajectory);
  // 1 rad at up to ~3.5 m from the axis: hundreds of 1 cm steps.
  EXPECT_GT(c.configurations, 300u);
  EXPECT_TRUE(c.collision_free) << c.violation;
}

}  // namespace
}  // namespace cast::planning
