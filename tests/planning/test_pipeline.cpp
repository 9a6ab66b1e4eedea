// The whole motion pipeline on bar_lab: IK -> RRT-Connect -> GPMP -> timing -> mesh
// certification, and each failure status.

#include "cast/cable/cable_model.hpp"
#include "cast/planning/pipeline.hpp"
#include "support/meshes.hpp"
#include "support/workspace_fixture.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <string>
#include <vector>

namespace cast::planning {
namespace {

const geometry::TriangleMesh& crate() {
  static const geometry::TriangleMesh mesh = testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.45});
  return mesh;
}

planning::Workspace& crateWorkspace() {
  static planning::Workspace workspace = testing::barLabWorkspace({{"crate", crate()}});
  return workspace;
}

MotionScene robot1Scene() {
  return crateWorkspace().motionScene({}, {"robot1"}, {});
}

Eigen::VectorXd startConfiguration() {
  Eigen::VectorXd q = testing::reachingDown();
  q[0] = 3.5;
  return q;
}

TEST(Pipeline, PlansACertifiedTimedMotionToAConfiguration) {
  const MotionScene scene = robot1Scene();
  const Eigen::VectorXd start = startConfiguration();
  Eigen::VectorXd robot1 = start.head(9);
  robot1[0] = 5.5;  // across the crate
  const PlanResult result =
      planMotion(scene, start, {{"robot1", GroupGoal::toConfiguration(robot1)}});
  ASSERT_EQ(result.status, PlanStatus::kSucceeded) << result.message;
  EXPECT_TRUE(result.certificate.collision_free);
  EXPECT_GT(result.certificate.obstacle.distance_m, 0.0);
  const auto& samples = result.trajectory.samples;
  ASSERT_GE(samples.size(), 2u);
  EXPECT_LT((samples.front().q - start).norm(), 1e-9);
  EXPECT_LT((samples.back().q.head(9) - robot1).norm(), 1e-3);
  EXPECT_LT((samples.back().q.tail(9) - start.tail(9)).norm(), 1e-3);  // robot2 stays
  for (std::size_t k = 1; k < samples.size(); ++k) ASSERT_GT(samples[k].t, samples[k - 1].t);
  for (const std::string& w : result.warnings) {
    EXPECT_NE(w.find("below the target"), std::string::npos) << w;
  }
  EXPECT_GT(result.timing.total_ms, 0.0);
}

// With bar_lab's committed cable models the cable term is in the plan (and keeps its cables
// clear: its final cost is reported); asking for it explicitly without models is refused, naming
// the option.
TEST(Pipeline, TheCableTermIsOnWithModelsAndAnExplicitOneNeedsThem) {
  MotionScene scene = robot1Scene();
  const Eigen::VectorXd start = startConfiguration();
  Eigen::VectorXd robot1 = start.head(9);
  robot1[0] = 5.5;
  PlanOptions options;
  options.require_cable = true;
  try {
    planMotion(scene, start, {{"robot1", GroupGoal::toConfiguration(robot1)}}, options);
    FAIL() << "planned the cable term without cable models";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "cable: robot 'bar_lab' has no cable models, so its cables cannot be kept clear; "
              "omit cable or set it to false");
  }
  scene.cables =
      cable::findCableModels(scene.robot->robot(), robot::builtinRobotsDir() / "bar_lab");
  ASSERT_TRUE(scene.cables);
  const PlanResult result =
      planMotion(scene, start, {{"robot1", GroupGoal::toConfiguration(robot1)}}, options);
  ASSERT_EQ(result.status, PlanStatus::kSucceeded) << result.message;
  EXPECT_EQ(result.final_costs.byTerm().count("cable"), 1u);
  EXPECT_LT(result.final_costs["cable"], 1e-6);
}

TEST(Pipeline, PlansToAToolFrameByIk) {
  const MotionScene scene = robot1Scene();
  const Eigen::VectorXd start = startConfiguration();
  Eigen::VectorXd target = start;
  target[0] = 5.0;
  target[1] = 2.5;
  const auto& model = scene.robot->robot();
  robot::KinematicsWorkspace ws(model);
  const Eigen::Isometry3d X_WT = toolPose(model, ws, *model.findToolOfGroup("robot1"), target);
  const PlanResult result = planMotion(scene, start, {{"robot1", GroupGoal::toFrame(X_WT)}});
  ASSERT_EQ(result.status, PlanStatus::kSucceeded) << result.message;
  const Eigen::Isometry3d reached =
      toolPose(model, ws, *model.findToolOfGroup("robot1"), result.trajectory.samples.back().q);
  EXPECT_LT((reached.translation() - X_WT.translation()).norm(), 2e-3);
}

TEST(Pipeline, FailureStatuses) {
  const MotionScene scene = robot1Scene();
  const Eigen::VectorXd start = startConfiguration();
  // Start inside the crate.
  Eigen::VectorXd inside = start;
  inside[0] = 4.5;
  inside[2] = 0.9;  // lowered onto the crate
  EXPECT_EQ(planMotion(scene, inside, {}).status, PlanStatus::kStartStateInCollision);
  // A goal inside the crate.
  Eigen::VectorXd robot1 = inside.head(9);
  EXPECT_EQ(planMotion(scene, start, {{"robot1", GroupGoal::toConfiguration(robot1)}}).status,
            PlanStatus::kGoalInCollision);
  // An unreachable tool frame.
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(6, 3, -2);
  PlanOptions options;
  options.ik.seeds = 2;
  const PlanResult no_ik = planMotion(scene, start, {{"robot1", GroupGoal::toFrame(far)}}, options);
  EXPECT_EQ(no_ik.status, PlanStatus::kNoIkSolution);
  EXPECT_NE(no_ik.message.find("best residual"), std::string::npos) << no_ik.message;
  EXPECT_STREQ(planStatusName(PlanStatus::kInvalidMotionPlan), "INVALID_MOTION_PLAN");
  EXPECT_THROW(planMotion(scene, start, {{"robot3", GroupGoal{}}}), std::invalid_argument);
}

TEST(Pipeline, ACancelDuringCertificationStopsIt) {
  const MotionScene scene = robot1Scene();
  const Eigen::VectorXd start = startConfiguration();
  Eigen::VectorXd robot1 = start.head(9);
  robot1[0] = 5.5;
  std::atomic<bool> cancel = false;
  PlanOptions options;
  options.termination = Termination::onCancel(cancel);
  // A long trajectory (slow, at 1000 Hz: tens of thousands of samples to densify and check).
  options.timing.speed_scale = 0.02;
  options.timing.rate_hz = 1000.0;
  // The cancel comes as certification starts: it must stop there, not after it: no dense
  // configuration made, no exact distance beyond the first look.
  options.progress = [&](const std::string& stage, double) {
    if (stage == "certify") cancel = true;
  };
  const PlanResult result =
      planMotion(scene, start, {{"robot1", GroupGoal::toConfiguration(robot1)}}, options);
  EXPECT_EQ(result.status, PlanStatus::kPreempted) << result.message;
  EXPECT_EQ(result.certificate.ended, Certificate::Ended::kCancelled);
  EXPECT_LE(result.certificate.exact_queries, 16u);
  EXPECT_EQ(result.certificate.configurations, 0u);
  EXPECT_TRUE(result.trajectory.samples.empty());
}

// PlanOptions::termination is combined with the time limit's deadline: an outer deadline that has
// passed ends the plan as TIMED_OUT (across the crate: the seed must search, and no attempt
// runs), a cancel flag set before it starts as PREEMPTED before the seed; the statuses come from
// the stages' own (the seed's kTimeout, the plan's cancel), not from the clock.
TEST(Pipeline, TheCallersTerminationStopsThePlanWithItsReason) {
  const MotionScene scene = robot1Scene();
  const Eigen::VectorXd start = startConfiguration();
  Eigen::VectorXd robot1 = start.head(9);
  robot1[0] = 5.5;
  PlanOptions late;
  late.termination = Termination::at(Termination::Clock::now() - std::chrono::seconds(1));
  const PlanResult timed_out =
      planMotion(scene, start, {{"robot1", GroupGoal::toConfiguration(robot1)}}, late);
  EXPECT_EQ(timed_out.status, PlanStatus::kTimedOut) << timed_out.message;
  EXPECT_EQ(timed_out.message.rfind("RRT-Connect: no path found", 0), 0u) << timed_out.message;
  EXPECT_TRUE(timed_out.trajectory.samples.empty());

  const std::atomic<bool> cancel = true;
  PlanOptions cancelled;
  cancelled.termination = Termination::onCancel(cancel);
  std::vector<std::string> stages;
  cancelled.progress = [&](const std::string& stage, double) { stages.push_back(stage); };
  const PlanResult stopped =
      planMotion(scene, start, {{"robot1", GroupGoal::toConfiguration(robot1)}}, cancelled);
  EXPECT_EQ(stopped.status, PlanStatus::kPreempted);
  EXPECT_EQ(stopped.message, "cancelled before the RRT seed");
  EXPECT_EQ(stages, std::vector<std::string>{"ik"});
}

TEST(Pipeline, TheOptimizersIterationCapIsItsTermination) {
  const PlanOptions options;
  ASSERT_TRUE(options.gpmp.optimizer.termination.maxIterations().has_value());
  EXPECT_EQ(*options.gpmp.optimizer.termination.maxIterations(), 30);
  EXPECT_FALSE(options.gpmp.optimizer.termination.deadline().has_value());
  EXPECT_FALSE(options.termination.stopping());
}

TEST(Pipeline, ScriptedMovesAreCertifiedNotOptimized) {
  // robot1's TCP over the crate (gantry x 4.5) 0.16 above its top (gantry z 1.2): lowering the
  // gantry by 0.5 drives the gripper into it.
  Eigen::VectorXd over = startConfiguration();
  over[0] = 4.5;
  over[2] = 1.2;
  const MotionScene scene = robot1Scene();
  ASSERT_TRUE(sphereStateValid(*scene.robot, *scene.field, over));
  const PlanResult lowered = scriptedMotion(scene, over, 2, -0.5);
  EXPECT_EQ(lowered.status, PlanStatus::kInvalidMotionPlan);
  EXPECT_NE(lowered.message.find("touches 'crate'"), std::string::npos) << lowered.message;
  EXPECT_TRUE(lowered.trajectory.samples.empty());
  // The same move allowed to touch the crate passes; the trajectory is timed rest to rest.
  const MotionScene touching = crateWorkspace().motionScene({}, {"robot1"}, {"crate"});
  const PlanResult allowed = scriptedMotion(touching, over, 2, -0.5);
  ASSERT_EQ(allowed.status, PlanStatus::kSucceeded) << allowed.message;
  const auto& samples = allowed.trajectory.samples;
  EXPECT_LT((samples.front().q - over).norm(), 1e-12);
  EXPECT_NEAR(samples.back().q[2], 0.7, 1e-9);
  EXPECT_LT(samples.front().qd.norm(), 1e-12);
  EXPECT_LT(samples.back().qd.norm(), 1e-9);
  for (std::size_t k = 0; k < samples.size(); ++k) {
    for (int j = 0; j < 18; ++j) {
      if (j != 2) {
        EXPECT_NEAR(samples[k].q[j], over[j], 1e-12);
      }
    }
  }
  EXPECT_EQ(scriptedMotion(scene, over, 2, -2.0).status, PlanStatus::kGoalInCollision);
  EXPECT_THROW(scriptedMotion(scene, over, 18, 0.1), std::invalid_argument);
}

TEST(Pipeline, FrameGoalsKeepRoomForScriptedMoves) {
  // The same TCP target with the gantry Z required to stay >= 0.6 above its lower limit.
  const MotionScene scene = robot1Scene();
  const Eigen::VectorXd start = startConfiguration();
  Eigen::VectorXd target = start;
  target[0] = 5.0;
  target[1] = 2.6;
  target[2] = 0.4;
  const auto& model = scene.robot->robot();
  robot::KinematicsWorkspace ws(model);
  const Eigen::Isometry3d X_WT = toolPose(model, ws, *model.findToolOfGroup("robot1"), target);
  GroupGoal goal = GroupGoal::toFrame(X_WT);
  goal.joint_bounds[2] = {0.6, model.actuatedJoint(2).limits.upper};
  const PlanResult result = planMotion(scene, start, {{"robot1", goal}});
  ASSERT_EQ(result.status, PlanStatus::kSucceeded) << result.message;
  EXPECT_GE(result.goal[2], 0.6);
  const Eigen::Isometry3d reached =
      toolPose(model, ws, *model.findToolOfGroup("robot1"), result.trajectory.samples.back().q);
  EXPECT_LT((reached.translation() - X_WT.translation()).norm(), 1e-3);
}

TEST(Pipeline, CollisionMessagesNameTheLinks) {
  const MotionScene scene = robot1Scene();
  Eigen::VectorXd inside = startConfiguration();
  inside[0] = 4.5;
  inside[2] = 0.9;
  const PlanResult r = planMotion(scene, inside, {});
  ASSERT_EQ(r.status, PlanStatus::kStartStateInCollision);
  EXPECT_NE(r.message.find("into the scene"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("robot1_"), std::string::npos) << r.message;
  EXPECT_EQ(sphereConflict(*scene.robot, *scene.field, startConfiguration()), "");
}

}  // namespace
}  // namespace cast::planning
