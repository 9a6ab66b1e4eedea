// The planner over many random problems on bar_lab: success rates above a threshold, and every
// trajectory it returns re-validated here, independently of its certifier, by a dense check of
// every link mesh against the scene, the floor and the other arm.

#include "cast/planning/pipeline.hpp"
#include "support/meshes.hpp"
#include "support/motion_problems.hpp"
#include "support/workspace_fixture.hpp"

#include <gtest/gtest.h>

#include <random>

namespace cast::planning {
namespace {

const geometry::TriangleMesh& crate() {
  static const geometry::TriangleMesh mesh = testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.45});
  return mesh;
}

Workspace& crateWorkspace() {
  static Workspace workspace = testing::barLabWorkspace({{"crate", crate()}});
  return workspace;
}

const testing::DenseMeshCheck& independentCheck() {
  static const testing::DenseMeshCheck check(testing::barLab(), {{"crate", crate()}});
  return check;
}

// A random collision-free configuration of `group` near the work area.
Eigen::VectorXd randomGoal(const MotionScene& scene, const Eigen::VectorXd& start,
                           const std::string& group, std::mt19937& rng) {
  const auto& model = scene.robot->robot();
  const robot::Group& g = *model.findGroup(group);
  std::uniform_real_distribution<double> x(3.0, 8.0), y(1.0, 4.0), z(0.4, 1.5), turn(-0.6, 0.6);
  for (int attempt = 0; attempt < 200; ++attempt) {
    Eigen::VectorXd q = start;
    q[g.q_indices[0]] = x(rng);
    q[g.q_indices[1]] = y(rng);
    q[g.q_indices[2]] = z(rng);
    for (std::size_t j = 3; j < 9; ++j) q[g.q_indices[j]] += turn(rng);
    if (model.withinLimits(q) && sphereStateValid(*scene.robot, *scene.field, q)) {
      Eigen::VectorXd out(9);
      for (std::size_t j = 0; j < 9; ++j) out[static_cast<Eigen::Index>(j)] = q[g.q_indices[j]];
      return out;
    }
  }
  ADD_FAILURE() << "no random goal found";
  return start.head(9);
}

TEST(PlannerStatistics, RandomTransitsOfOneArmAroundACrate) {
  const MotionScene scene = crateWorkspace().motionScene({}, {"robot1"}, {});
  Eigen::VectorXd start = testing::reachingDown();
  start[0] = 3.5;
  int succeeded = 0;
  const int trials = 8;
  for (int trial = 0; trial < trials; ++trial) {
    std::mt19937 rng(100 + trial);
    const Eigen::VectorXd goal = randomGoal(scene, start, "robot1", rng);
    PlanOptions options;
    options.ik.random_seed = static_cast<unsigned>(trial);
    const PlanResult result =
        planMotion(scene, start, {{"robot1", GroupGoal::toConfiguration(goal)}}, options);
    if (result.status != PlanStatus::kSucceeded) continue;
    ++succeeded;
    EXPECT_EQ(independentCheck().firstContact(result.trajectory), "") << "trial " << trial;
    EXPECT_LT((result.trajectory.samples.back().q.head(9) - goal).cwiseAbs().maxCoeff(), 1e-6);
  }
  EXPECT_GE(succeeded, trials - 1) << succeeded << " of " << trials;
}

TEST(PlannerStatistics, RandomTransitsOfBothArms) {
  const MotionScene scene = crateWorkspace().motionScene({}, {"robot1", "robot2"}, {});
  Eigen::VectorXd start = testing::reachingDown();
  start[0] = 3.5;
  start[10] = 3.0;  // robot2 away from the fence
  int succeeded = 0;
  const int trials = 4;
  for (int trial = 0; trial < trials; ++trial) {
    std::mt19937 rng(200 + trial);
    const Eigen::VectorXd goal1 = randomGoal(scene, start, "robot1", rng);
    Eigen::VectorXd with1 = start;
    with1.head(9) = goal1;
    Eigen::VectorXd goal2 = randomGoal(scene, with1, "robot2", rng);
    goal2[0] = std::max(goal2[0], goal1[0] + 1.5);  // the bridges cannot pass each other
    const PlanResult result = planMotion(scene, start,
                                         {{"robot1", GroupGoal::toConfiguration(goal1)},
                                          {"robot2", GroupGoal::toConfiguration(goal2)}});
    if (result.status == PlanStatus::kGoalInCollision) continue;  // the pair of goals clashed
    if (result.status != PlanStatus::kSucceeded) {
      ADD_FAILURE() << "trial " << trial << ": " << planStatusName(result.status) << " "
                    << result.message;
      continue;
    }
    ++succeeded;
    EXPECT_EQ(independentCheck().firstContact(result.trajectory), "") << "trial " << trial;
  }
  EXPECT_GE(succeeded, trials / 2) << succeeded << " of " << trials;
}

}  // namespace
}  // namespace cast::planning
