// Mesh-level certification of timed trajectories: a sweep through a box is caught and named;
// a sweep past it is free with a mesh clearance no smaller than the sphere-level one (spheres
// contain the meshes) and checks dense enough for 1 cm steps.

#include "cast/planning/certification.hpp"
#include "cast/planning/gpmp.hpp"
#include "support/collision_fixture.hpp"
#include "support/meshes.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <tuple>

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

TEST(Certification, ClearancesAtConfigurationsMatchTheCertificate) {
  // The sweep over the lower crate: at the configuration where the certificate found its
  // obstacle minimum the clearance is that minimum, with the same pair and witness points that far
  // apart; at every sample it is no lower than the certificate's minima (less the tolerance).
  const MeshCertifier certifier(testing::barLab());
  const CertifyScene scene =
      sceneOf("crate", testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.05}));
  const TimedTrajectory trajectory = sweep(3.5, 5.5);
  CertifyOptions exact;
  exact.tolerance_m = 0.0;
  const Certificate c = certifier.certify(*testing::barLabCollision(), scene, trajectory, exact);
  ASSERT_TRUE(c.passed()) << c.violation;
  std::vector<Eigen::VectorXd> configurations;
  for (const TimedSample& s : trajectory.samples) configurations.push_back(s.q);
  // The configuration of the obstacle minimum: x of bridge1 is linear in time along the sweep.
  const double f = c.obstacle.time_s / trajectory.samples.back().t;
  Eigen::VectorXd at_minimum = trajectory.samples.front().q;
  at_minimum[0] = 3.5 + f * 2.0;
  configurations.push_back(at_minimum);
  const std::vector<ConfigurationClearance> clearances =
      certifier.clearances(*testing::barLabCollision(), scene, trajectory, configurations);
  ASSERT_EQ(clearances.size(), configurations.size());
  for (const ConfigurationClearance& k : clearances) {
    EXPECT_GE(k.obstacle.distance_m, c.obstacle.distance_m - 1e-9);
    EXPECT_GE(k.self.distance_m, c.self.distance_m - 1e-9);
    EXPECT_GE(k.arm.distance_m, c.arm.distance_m - 1e-9);
    for (const ClosestPair* pair : {&k.obstacle, &k.self, &k.arm}) {
      if (pair->distance_m >= 0.5) continue;
      EXPECT_FALSE(pair->link.empty());
      EXPECT_NEAR((pair->p_W_link - pair->p_W_other).norm(), pair->distance_m, 1e-6);
    }
  }
  const ClosestPair& lowest = clearances.back().obstacle;
  EXPECT_NEAR(lowest.distance_m, c.obstacle.distance_m, 2e-3);
  EXPECT_EQ(lowest.link, "robot1_gripper");
  EXPECT_EQ(lowest.other, "crate");
  // The crate's top is at z 1.2: the witness point on it is there, the gripper's above it.
  EXPECT_NEAR(lowest.p_W_other.z(), 1.2, 1e-6);
  EXPECT_NEAR(lowest.p_W_link.z() - lowest.p_W_other.z(), lowest.distance_m, 1e-6);

  EXPECT_THROW(certifier.clearances(*testing::barLabCollision(), scene, trajectory,
                                    std::vector<Eigen::VectorXd>{Eigen::VectorXd::Zero(17)}),
               std::invalid_argument);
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

TEST(Certification, CatchesAPlantedCollision) {
  // A free sweep far from the crate, then one sample edited to lower robot1 onto it.
  const MeshCertifier certifier(testing::barLab());
  const CertifyScene scene =
      sceneOf("crate", testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.05}));
  TimedTrajectory trajectory = sweep(4.0, 5.8);
  ASSERT_TRUE(certifier.certify(*testing::barLabCollision(), scene, trajectory).passed());
  const std::size_t k = trajectory.samples.size() / 2;
  trajectory.samples[k].q[0] = 4.5;  // robot1's TCP over the crate
  trajectory.samples[k].q[2] = 0.6;  // and lowered into it
  const Certificate c = certifier.certify(*testing::barLabCollision(), scene, trajectory);
  EXPECT_FALSE(c.collision_free);
  EXPECT_FALSE(c.passed());
  EXPECT_NE(c.violation.find("touches 'crate'"), std::string::npos) << c.violation;
  // The contact is found on the way to or at the planted sample, not before the previous one.
  const double t = std::stod(c.violation.substr(4));
  EXPECT_GT(t, trajectory.samples[k - 1].t - 1e-9);
  EXPECT_LE(t, trajectory.samples[k + 1].t + 1e-9);
}

TEST(Certification, CatchesBrokenLimits) {
  const MeshCertifier certifier(testing::barLab());
  const auto& model = *testing::barLab();
  TimedTrajectory trajectory = sweep(3.5, 4.5);
  ASSERT_TRUE(certifier.certify(*testing::barLabCollision(), {}, trajectory).within_limits);
  TimedTrajectory fast = trajectory;
  fast.samples[3].qdd[4] = 1.5 * model.actuatedJoint(4).limits.acceleration;
  Certificate c = certifier.certify(*testing::barLabCollision(), {}, fast);
  EXPECT_FALSE(c.within_limits);
  EXPECT_NE(c.violation.find("robot1_joint_2 acceleration"), std::string::npos) << c.violation;
  TimedTrajectory quick = trajectory;
  quick.samples[2].qd[0] = -2.0 * model.actuatedJoint(0).limits.velocity;
  c = certifier.certify(*testing::barLabCollision(), {}, quick);
  EXPECT_NE(c.violation.find("bridge1_joint_EA_X velocity"), std::string::npos) << c.violation;
  TimedTrajectory outside = trajectory;
  outside.samples.back().q[5] = model.actuatedJoint(5).limits.lower - 0.01;
  c = certifier.certify(*testing::barLabCollision(), {}, outside);
  EXPECT_NE(c.violation.find("robot1_joint_3 position"), std::string::npos) << c.violation;
}

TEST(Certification, AllowedContactsAndCarriedObjects) {
  const MeshCertifier certifier(testing::barLab());
  // Through the crate, with the crate allowed: free.
  CertifyScene through = sceneOf("crate", testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.45}));
  through.allow_contact = {"crate"};
  const Certificate allowed =
      certifier.certify(*testing::barLabCollision(), through, sweep(3.5, 5.5));
  EXPECT_TRUE(allowed.passed()) << allowed.violation;
  EXPECT_NE(allowed.obstacle.other, "crate");
  // Over the lower crate (0.327 m clear) carrying a 0.5 m post below the TCP: the post hits it.
  CertifyScene carrying = sceneOf("crate", testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.05}));
  const int tool0 = *testing::barLab()->findLink("robot1_tool0");
  Eigen::Isometry3d X_LO = Eigen::Isometry3d::Identity();
  X_LO.translation() = Eigen::Vector3d(0, 0, 0.30 + 0.25);  // tool z points down
  carrying.carried.push_back({tool0, X_LO,
                              std::make_shared<const geometry::MeshBvh>(
                                  testing::placedBox({0.06, 0.06, 0.5}, {0, 0, 0}), "post")});
  const Certificate c = certifier.certify(*testing::barLabCollision(), carrying, sweep(3.5, 5.5));
  EXPECT_FALSE(c.collision_free);
  EXPECT_NE(c.violation.find("post touches 'crate'"), std::string::npos) << c.violation;
  carrying.allow_contact = {"post"};
  EXPECT_TRUE(certifier.certify(*testing::barLabCollision(), carrying, sweep(3.5, 5.5)).passed());
}

TEST(Certification, TheToleranceKeepsTheMinimaAndSavesExactDistances) {
  // A long sweep over the lower crate with the wrist turning (its own pairs hold the arm minimum),
  // certified with the default tolerance and with none: the minima agree within the tolerance
  // (never below the exact ones), with far fewer exact distances.
  const auto robot = testing::barLab();
  Eigen::VectorXd start = testing::reachingDown();
  Eigen::VectorXd goal = start;
  start[0] = 3.5;
  goal[0] = 6.5;
  goal[6] += 2.0;   // robot1_joint_4
  goal[8] += 3.0;   // robot1_joint_6
  goal[12] -= 0.5;  // robot2_joint_1
  const TimedTrajectory trajectory =
      timeParameterize(*robot, straightLine(start, goal, 8, 8.0), 8.0 / 7);
  const MeshCertifier certifier(robot);
  const CertifyScene scene =
      sceneOf("crate", testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.05}));
  CertifyOptions exact;
  exact.tolerance_m = 0.0;
  const Certificate reference =
      certifier.certify(*testing::barLabCollision(), scene, trajectory, exact);
  const Certificate c = certifier.certify(*testing::barLabCollision(), scene, trajectory);
  ASSERT_TRUE(reference.passed() && c.passed()) << reference.violation << c.violation;
  EXPECT_EQ(c.tolerance_m, 1e-3);
  EXPECT_EQ(c.configurations, reference.configurations);
  for (const auto& [name, ours, truth] :
       {std::tuple{"obstacle", c.obstacle, reference.obstacle},
        std::tuple{"self", c.self, reference.self}, std::tuple{"arm", c.arm, reference.arm}}) {
    EXPECT_GE(ours.distance_m, truth.distance_m) << name;
    EXPECT_LE(ours.distance_m, truth.distance_m + c.tolerance_m) << name;
  }
  EXPECT_LT(reference.arm.distance_m, 0.05);  // the wrist pair is close: the case that matters
  EXPECT_LT(2 * c.exact_queries, reference.exact_queries)
      << c.exact_queries << " vs " << reference.exact_queries;
}

TEST(Certification, StopsAtItsDeadlineOrACancelBeforeAnyMoreWork) {
  // The long sweep with the wrist turning needs hundreds of exact distances; stopped at once, it
  // densifies nothing, computes at most the 16 distances between two looks at the clock, and does
  // not pass. (Densification and the limit checks look every 256 and 1024 samples.)
  const auto robot = testing::barLab();
  Eigen::VectorXd start = testing::reachingDown();
  Eigen::VectorXd goal = start;
  start[0] = 3.5;
  goal[0] = 6.5;
  goal[8] += 3.0;  // robot1_joint_6
  const TimedTrajectory trajectory =
      timeParameterize(*robot, straightLine(start, goal, 8, 8.0), 8.0 / 7);
  const MeshCertifier certifier(robot);
  const CertifyScene scene =
      sceneOf("crate", testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.05}));
  const Certificate whole = certifier.certify(*testing::barLabCollision(), scene, trajectory);
  ASSERT_TRUE(whole.passed()) << whole.violation;
  EXPECT_EQ(whole.ended, Certificate::Ended::kComplete);
  ASSERT_GT(whole.exact_queries, 32u);

  CertifyOptions late;
  late.termination = Termination::at(std::chrono::steady_clock::now());
  const Certificate timed_out =
      certifier.certify(*testing::barLabCollision(), scene, trajectory, late);
  EXPECT_FALSE(timed_out.passed());
  EXPECT_EQ(timed_out.ended, Certificate::Ended::kAtDeadline);
  EXPECT_LE(timed_out.exact_queries, 16u);
  // Nothing is done after the deadline: no dense configuration made, no limit checked.
  EXPECT_EQ(timed_out.configurations, 0u);
  EXPECT_GT(whole.configurations, 100u);
  EXPECT_NE(timed_out.violation.find("certification stopped at the time limit"), std::string::npos)
      << timed_out.violation;

  const std::atomic<bool> cancel = true;
  CertifyOptions cancelled;
  cancelled.termination = Termination::onCancel(cancel);
  const Certificate stopped =
      certifier.certify(*testing::barLabCollision(), scene, trajectory, cancelled);
  EXPECT_FALSE(stopped.passed());
  EXPECT_EQ(stopped.ended, Certificate::Ended::kCancelled);
  EXPECT_LE(stopped.exact_queries, 16u);
  EXPECT_EQ(stopped.configurations, 0u);
  EXPECT_NE(stopped.violation.find("a cancel"), std::string::npos) << stopped.violation;
}

}  // namespace
}  // namespace cast::planning
