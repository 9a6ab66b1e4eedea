// The RRT-Connect seed: it finds a way around a box on the straight line, the path re-validated
// independently on the meshes (FCL) after resampling and timing; invalid starts fail; only
// exact solutions count.

#include "cast/planning/certification.hpp"
#include "cast/planning/rrt_seed.hpp"
#include "cast/planning/time_parameterization.hpp"
#include "support/collision_fixture.hpp"
#include "support/meshes.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>

namespace cast::planning {
namespace {

std::shared_ptr<const geometry::DistanceField> fieldOf(const geometry::TriangleMesh& box) {
  geometry::FieldOptions options;
  options.region = Eigen::AlignedBox3d(Eigen::Vector3d(1, -1, 0), Eigen::Vector3d(10, 7, 3));
  return std::make_shared<const geometry::DistanceField>(
      geometry::DistanceField::build({{"crate", box}}, options));
}

TEST(RrtSeed, GoesAroundABoxAndTheMeshesAgree) {
  const auto robot = testing::barLabCollision();
  const geometry::TriangleMesh crate = testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.45});
  const auto field = fieldOf(crate);
  Eigen::VectorXd start = testing::reachingDown();
  Eigen::VectorXd goal = start;
  start[0] = 3.5;
  goal[0] = 5.5;
  ASSERT_TRUE(sphereStateValid(*robot, *field, start));
  ASSERT_TRUE(sphereStateValid(*robot, *field, goal));

  const RrtResult result = rrtConnect(*robot, *field, start, goal);
  ASSERT_TRUE(result.solved()) << result.message;
  EXPECT_EQ(result.status, RrtStatus::kExactSolution);
  ASSERT_GE(result.path.size(), 2u);
  EXPECT_EQ(result.path.front(), start);
  EXPECT_EQ(result.path.back(), goal);

  const std::vector<Eigen::VectorXd> states = resamplePath(result.path, 41, 10.0);
  ASSERT_EQ(states.size(), 41u);
  EXPECT_LT((states.front().head(18) - start).norm(), 1e-12);
  EXPECT_LT((states.back().head(18) - goal).norm(), 1e-12);
  EXPECT_EQ(states.front().tail(18).norm(), 0.0);
  EXPECT_EQ(states.back().tail(18).norm(), 0.0);

  // Independent check on the meshes along the shortcut path (linear between waypoints).
  TimedTrajectory waypoints;
  for (std::size_t i = 0; i < result.path.size(); ++i) {
    waypoints.samples.push_back({static_cast<double>(i), result.path[i], Eigen::VectorXd::Zero(18),
                                 Eigen::VectorXd::Zero(18)});
  }
  const MeshCertifier certifier(testing::barLab());
  CertifyScene scene;
  scene.obstacles.push_back(std::make_shared<const geometry::MeshBvh>(crate, "crate"));
  const Certificate certificate = certifier.certify(*robot, scene, waypoints);
  EXPECT_TRUE(certificate.collision_free) << certificate.violation;
}

TEST(RrtSeed, TheSameQueryAndSeedGiveTheSamePath) {
  const auto robot = testing::barLabCollision();
  const auto field = fieldOf(testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.45}));
  Eigen::VectorXd start = testing::reachingDown();
  Eigen::VectorXd goal = start;
  start[0] = 3.5;
  goal[0] = 5.5;
  goal[3] = 0.4;
  RrtOptions seeded;
  seeded.seed = 7;
  const RrtResult first = rrtConnect(*robot, *field, start, goal, seeded);
  // Other searches in between (another seed) do not change what seed 7 gives.
  RrtOptions other;
  other.seed = 8;
  const RrtResult different = rrtConnect(*robot, *field, start, goal, other);
  const RrtResult again = rrtConnect(*robot, *field, start, goal, seeded);
  ASSERT_TRUE(first.solved() && again.solved() && different.solved());
  ASSERT_EQ(first.path.size(), again.path.size());
  for (std::size_t i = 0; i < first.path.size(); ++i) EXPECT_EQ(first.path[i], again.path[i]);
}

TEST(RrtSeed, AStartInCollisionFails) {
  const auto robot = testing::barLabCollision();
  const auto field = fieldOf(testing::placedBox({0.6, 0.6, 0.6}, {5.47, 2.0, 1.5}));
  const Eigen::VectorXd start = testing::reachingDown();  // the tool is inside the box
  ASSERT_FALSE(sphereStateValid(*robot, *field, start));
  Eigen::VectorXd goal = start;
  goal[0] = 2.0;
  RrtOptions options;
  options.termination = Termination::after(0.5);
  const RrtResult result = rrtConnect(*robot, *field, start, goal, options);
  EXPECT_FALSE(result.solved());
  EXPECT_EQ(result.status, RrtStatus::kInvalidStart) << rrtStatusName(result.status);
  EXPECT_TRUE(result.path.empty());
  EXPECT_THROW(rrtConnect(*robot, *field, start, Eigen::VectorXd::Zero(17)), std::invalid_argument);
}

// The search's stop condition comes back as its status: a deadline already past is a timeout, a
// cancel flag set is a cancel (with both, the cancel), and neither gives a path.
TEST(RrtSeed, TheTerminationsReasonIsTheStatus) {
  const auto robot = testing::barLabCollision();
  const auto field = fieldOf(testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.45}));
  Eigen::VectorXd start = testing::reachingDown();
  Eigen::VectorXd goal = start;
  start[0] = 3.5;
  goal[0] = 5.5;  // the crate is in the way: the direct motion is no path, a search is needed
  RrtOptions late;
  late.termination = Termination::at(Termination::Clock::now() - std::chrono::seconds(1));
  const RrtResult timed_out = rrtConnect(*robot, *field, start, goal, late);
  EXPECT_EQ(timed_out.status, RrtStatus::kTimeout) << rrtStatusName(timed_out.status);
  EXPECT_TRUE(timed_out.path.empty());
  EXPECT_NE(timed_out.message.find("no path found"), std::string::npos) << timed_out.message;

  const std::atomic<bool> cancel = true;
  RrtOptions cancelled;
  cancelled.termination = Termination::onCancel(cancel) || late.termination;
  const RrtResult stopped = rrtConnect(*robot, *field, start, goal, cancelled);
  EXPECT_EQ(stopped.status, RrtStatus::kCancelled) << rrtStatusName(stopped.status);
  EXPECT_TRUE(stopped.path.empty());

  EXPECT_STREQ(rrtStatusName(RrtStatus::kExactSolution), "exact_solution");
  EXPECT_STREQ(rrtStatusName(RrtStatus::kTimeout), "timeout");
  EXPECT_STREQ(rrtStatusName(RrtStatus::kCancelled), "cancelled");
  EXPECT_STREQ(rrtStatusName(RrtStatus::kInvalidStart), "invalid_start");
  EXPECT_STREQ(rrtStatusName(RrtStatus::kInvalidGoal), "invalid_goal");
  EXPECT_STREQ(rrtStatusName(RrtStatus::kFailed), "failed");
}

}  // namespace
}  // namespace cast::planning
