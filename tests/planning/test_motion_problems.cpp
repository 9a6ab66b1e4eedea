// The generated motion problems (support/motion_problems.hpp): deterministic from the seed, valid
// ends in the documented pattern, and an independent check that finds contacts where they are.

#include "support/bar_lab.hpp"
#include "support/collision_fixture.hpp"
#include "support/meshes.hpp"
#include "support/motion_problems.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

namespace cast::testing {
namespace {

ProblemOptions fewProblems() {
  ProblemOptions options;
  options.scenes = 2;
  options.problems = 6;
  return options;
}

TEST(MotionProblems, TheSameSeedGivesTheSameScenesAndProblems) {
  const ProblemFamily a = generateFamily("clutter", fewProblems());
  const ProblemFamily b = generateFamily("clutter", fewProblems());
  ASSERT_EQ(a.scenes.size(), b.scenes.size());
  for (std::size_t s = 0; s < a.scenes.size(); ++s) {
    ASSERT_EQ(a.scenes[s].obstacles.size(), b.scenes[s].obstacles.size());
    for (std::size_t o = 0; o < a.scenes[s].obstacles.size(); ++o) {
      EXPECT_EQ(a.scenes[s].obstacles[o].first, b.scenes[s].obstacles[o].first);
      EXPECT_EQ(a.scenes[s].obstacles[o].second.vertices, b.scenes[s].obstacles[o].second.vertices);
    }
  }
  ASSERT_EQ(a.problems.size(), b.problems.size());
  for (std::size_t k = 0; k < a.problems.size(); ++k) {
    EXPECT_EQ(a.problems[k].name, b.problems[k].name);
    EXPECT_EQ(a.problems[k].start, b.problems[k].start);
    EXPECT_EQ(a.problems[k].goal, b.problems[k].goal);
  }
}

TEST(MotionProblems, EndsAreValidAndFollowThePattern) {
  const ProblemFamily family = generateFamily("shelves", fewProblems());
  const robot::RobotModel& model = *barLab();
  ASSERT_EQ(family.problems.size(), 6u);
  for (std::size_t k = 0; k < family.problems.size(); ++k) {
    const MotionProblem& problem = family.problems[k];
    const ProblemScene& scene = family.scenes[problem.scene];
    EXPECT_EQ(problem.scene, k % 2) << problem.name;
    EXPECT_TRUE(scene.valid(problem.start)) << problem.name;
    EXPECT_TRUE(scene.valid(problem.goal)) << problem.name;
    const std::vector<int> moving = problem.joints(model);
    EXPECT_EQ(moving.size(), k % 3 == 2 ? 18u : 9u) << problem.name;
    for (int j = 0; j < model.dof(); ++j) {
      if (std::find(moving.begin(), moving.end(), j) == moving.end()) {
        EXPECT_EQ(problem.goal[j], problem.start[j]) << problem.name << " joint " << j;
      }
    }
    if ((k / 3) % 2 == 0) {
      EXPECT_TRUE(problem.long_move) << problem.name;
    }
  }
}

TEST(MotionProblems, AnUnknownFamilyIsNamed) {
  try {
    generateFamily("kitchen");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "generateFamily: unknown family 'kitchen' (expected one of tables, shelves, "
                 "portals, wall, pillars, clutter)");
  }
}

// robot1's Z axis lowers its gripper from 0.41 m above a block into it.
planning::TimedTrajectory lowering(double dz) {
  const Eigen::VectorXd start = reachingDown();
  Eigen::VectorXd end = start;
  end[2] += dz;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(start.size());
  planning::TimedTrajectory trajectory;
  trajectory.samples = {{0.0, start, zero, zero}, {1.0, end, zero, zero}};
  trajectory.duration_s = 1.0;
  return trajectory;
}

TEST(DenseMeshCheck, FindsTheFirstContactAlongATrajectory) {
  // robot1's TCP is near (5.47, 2.0, 1.56) in reachingDown(); the block's top is at 1.15.
  const DenseMeshCheck check(barLab(), {{"block", placedBox({0.6, 0.6, 0.3}, {5.47, 2.0, 1.0})}});
  EXPECT_EQ(check.contactAt(reachingDown()), "");
  // The gripper's jaws reach 3 cm beyond its TCP: they touch after 0.38 m of the 0.5 m.
  EXPECT_EQ(check.firstContact(lowering(-0.5)), "t = 0.76 s: robot1_gripper / block");
  EXPECT_EQ(check.firstContact(lowering(0.5)), "");
}

TEST(DenseMeshCheck, RejectsANonPositiveStep) {
  try {
    DenseMeshCheck(barLab(), {}, 0.0);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "DenseMeshCheck: max_step_m must be > 0, got 0");
  }
}

}  // namespace
}  // namespace cast::testing
