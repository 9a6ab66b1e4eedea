// Running an assembly: maneuvers chain from where the previous ended, a pick carries an object
// along, a place puts it into the scene where it was carried, scripted moves get room from the
// goal before them, and the run stops at the first failure with the step and maneuver named.

#include "cast/planning/assembly.hpp"
#include "support/meshes.hpp"
#include "support/workspace_fixture.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <mutex>
#include <optional>

namespace cast::planning {
namespace {

// A 0.3 m bar just below robot1's jaws at reachingDown(), on a small stand.
Eigen::Vector3d barCentre(const Eigen::VectorXd& q) {
  const auto& model = *testing::barLab();
  robot::KinematicsWorkspace ws(model);
  return toolPose(model, ws, *model.findToolOfGroup("robot1"), q).translation() -
         Eigen::Vector3d(0, 0, 0.08);
}

Maneuver scripted(const std::string& name, int joint, double delta,
                  std::vector<std::string> allow = {}) {
  Maneuver m;
  m.name = name;
  m.scripted = ScriptedMove{"robot1", joint, delta};
  m.allow_contact = std::move(allow);
  return m;
}

// Robot1 lifts a bar off its stand, carries it 0.8 m along -y, lowers it and puts it down.
struct BarMove {
  Eigen::Vector3d centre;
  std::vector<std::pair<std::string, geometry::TriangleMesh>> objects;
  AssemblyTask task;
};
BarMove moveTheBar() {
  BarMove out;
  const Eigen::VectorXd start = testing::reachingDown();
  out.centre = barCentre(start);
  const Eigen::Vector3d stand_centre = out.centre - Eigen::Vector3d(0, 0, 0.03 + 0.25);
  out.objects = {{"bar", testing::placedBox({0.3, 0.06, 0.06}, out.centre)},
                 {"stand", testing::placedBox({0.2, 0.2, 0.5}, stand_centre)}};
  out.task.start = start;
  AssemblyStep step;
  step.name = "move the bar";
  Maneuver lift = scripted("lift", 2, 0.2, {"stand"});
  lift.pick = Pick{"bar", "robot1_tool0"};
  step.maneuvers.push_back(lift);
  Maneuver carry;
  carry.name = "carry";
  Eigen::VectorXd there = start.head(9);
  there[1] -= 0.8;  // along y, clear of the stand
  there[2] += 0.2;
  carry.goal["robot1"] = GroupGoal::toConfiguration(there);
  step.maneuvers.push_back(carry);
  step.maneuvers.push_back(scripted("lower", 2, -0.2));
  step.place = {"bar"};
  out.task.steps.push_back(step);
  return out;
}

// A second step: off the bar, to a tool frame (its IK solved in the chain, with a scripted
// move after it that its answer must leave a way for), up.
void addBackToAFrame(BarMove& move) {
  AssemblyStep back;
  back.name = "back";
  const auto& model = *testing::barLab();
  robot::KinematicsWorkspace ws(model);
  Eigen::VectorXd over = move.task.start;
  over[1] -= 0.4;
  over[2] += 0.3;
  Maneuver to_frame;
  to_frame.name = "to a frame";
  to_frame.goal["robot1"] =
      GroupGoal::toFrame(toolPose(model, ws, *model.findToolOfGroup("robot1"), over));
  back.maneuvers.push_back(scripted("off the bar", 2, 0.2, {"bar"}));
  back.maneuvers.push_back(to_frame);
  back.maneuvers.push_back(scripted("up", 2, 0.1));
  move.task.steps.push_back(back);
}

TEST(Assembly, PicksCarriesAndPlaces) {
  const BarMove move = moveTheBar();
  const Eigen::Vector3d& centre = move.centre;
  const AssemblyTask& task = move.task;
  Workspace workspace = testing::barLabWorkspace(move.objects);

  std::vector<std::string> progress;
  int observed = 0;
  const AssemblyResult result = runAssembly(
      workspace, task,
      [&](std::size_t, std::size_t, const std::string& text) { progress.push_back(text); },
      [&](const ManeuverResult&, const MotionScene& scene, const Eigen::VectorXd&) {
        ++observed;
        EXPECT_EQ(scene.certify.carried.size(), 1u);  // the bar rides along in every maneuver
      });
  ASSERT_TRUE(result.succeeded) << result.failure;
  ASSERT_EQ(result.maneuvers.size(), 3u);
  EXPECT_EQ(observed, 3);
  EXPECT_EQ(progress.back(), "done");
  EXPECT_TRUE(result.maneuvers[0].scripted);
  EXPECT_FALSE(result.maneuvers[1].scripted);
  // Each maneuver starts where the previous ended.
  for (std::size_t m = 1; m < result.maneuvers.size(); ++m) {
    EXPECT_LT((result.maneuvers[m].plan.trajectory.samples.front().q -
               result.maneuvers[m - 1].plan.trajectory.samples.back().q)
                  .norm(),
              1e-9);
  }
  // The bar is back in the scene where robot1 put it: 0.8 m along -y.
  EXPECT_TRUE(workspace.hasObject("bar"));
  EXPECT_LT(workspace.field().distance(centre + Eigen::Vector3d(0, -0.8, 0)), 0.0);
  EXPECT_GT(workspace.field().distance(centre + Eigen::Vector3d(0, 0, 0.03)), 0.0);
  ASSERT_EQ(result.steps.size(), 1u);
  EXPECT_EQ(result.steps[0].planned, 1);
  EXPECT_EQ(result.steps[0].scripted, 2);
  EXPECT_GT(result.steps[0].offline_generation_s, 0.0);
  EXPECT_GT(result.steps[0].mesh_obstacle_m, 0.0);
  EXPECT_GE(result.steps[0].place_update_ms, 0.0);
}

// Once the chain of configurations is resolved (IK of every goal, the scripted deltas, the picks
// and places, in order), every maneuver is planned on its own: the same result, bit for bit,
// whatever the number of workers; progress counts the maneuvers planned.
TEST(Assembly, TheResultIsTheSameWhateverTheNumberOfWorkers) {
  BarMove move = moveTheBar();
  addBackToAFrame(move);

  auto run = [&](int workers, std::vector<std::size_t>* counts) {
    Workspace workspace = testing::barLabWorkspace(move.objects);
    return runAssembly(
        workspace, move.task,
        [&](std::size_t done, std::size_t, const std::string& text) {
          if (counts != nullptr && text != "done") counts->push_back(done);
        },
        {}, workers);
  };
  std::vector<std::size_t> counts;
  const AssemblyResult one = run(1, nullptr);
  const AssemblyResult three = run(3, &counts);
  ASSERT_TRUE(one.succeeded) << one.failure;
  ASSERT_TRUE(three.succeeded) << three.failure;
  ASSERT_EQ(one.maneuvers.size(), 6u);
  ASSERT_EQ(three.maneuvers.size(), one.maneuvers.size());
  EXPECT_EQ(counts, (std::vector<std::size_t>{1, 2, 3, 4, 5, 6}));
  for (std::size_t m = 0; m < one.maneuvers.size(); ++m) {
    const auto& a = one.maneuvers[m].plan.trajectory.samples;
    const auto& b = three.maneuvers[m].plan.trajectory.samples;
    ASSERT_EQ(a.size(), b.size()) << m;
    for (std::size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(a[k].t, b[k].t);
      EXPECT_EQ(a[k].q, b[k].q) << "maneuver " << m << ", sample " << k;
      EXPECT_EQ(a[k].qd, b[k].qd);
    }
    if (m > 0) {  // each starts where the one before ended
      EXPECT_LT((a.front().q - one.maneuvers[m - 1].plan.trajectory.samples.back().q).norm(), 1e-9);
    }
  }
  EXPECT_EQ(one.final_configuration, three.final_configuration);
  ASSERT_EQ(three.steps.size(), 2u);
  EXPECT_EQ(three.steps[1].planned, 1);

  // A failure is the same failure, and nothing after it is reported: back down into the bar.
  Maneuver into_the_bar;
  into_the_bar.name = "into the bar";
  Eigen::VectorXd low = one.maneuvers[2].plan.trajectory.samples.back().q.head(9);
  low[2] -= 0.1;
  into_the_bar.goal["robot1"] = GroupGoal::toConfiguration(low);
  move.task.steps[1].maneuvers[1] = into_the_bar;
  const AssemblyResult failed_one = run(1, nullptr);
  const AssemblyResult failed_two = run(2, nullptr);
  EXPECT_FALSE(failed_two.succeeded);
  EXPECT_EQ(failed_two.failure, failed_one.failure);
  EXPECT_NE(failed_two.failure.find("maneuver 'into the bar': GOAL_IN_COLLISION"),
            std::string::npos)
      << failed_two.failure;
  EXPECT_EQ(failed_two.maneuvers.size(), 5u);  // the two steps' maneuvers up to it
  EXPECT_EQ(failed_two.steps.size(), 2u);
}

// What a maneuver's scene is made of, to compare a replayed one with the one planned in.
struct SceneFacts {
  std::size_t spheres = 0;
  std::vector<std::string> obstacles;
  std::vector<std::string> carried;
  std::vector<double> distances;  // of the field at fixed points
  std::vector<std::string> allow_contact;
};
SceneFacts factsOf(const MotionScene& scene, const Eigen::Vector3d& centre) {
  SceneFacts facts;
  facts.spheres = scene.robot->spheres().spheres().size();
  for (const auto& tree : scene.certify.obstacles) facts.obstacles.push_back(tree->name());
  for (const CarriedMesh& c : scene.certify.carried) facts.carried.push_back(c.mesh->name());
  for (const Eigen::Vector3d& offset :
       {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, -0.8, 0), Eigen::Vector3d(0, -0.4, 0.3)}) {
    facts.distances.push_back(scene.field->distance(centre + offset));
  }
  facts.allow_contact = scene.certify.allow_contact;
  return facts;
}

// What another server does with a maneuver it took (ManeuverShare, ManeuverPlanner): odd
// maneuvers are "taken elsewhere" and planned by a ManeuverPlanner of their own workspace from
// the starts offered; one of them is given back (planned here after all).
class ElsewhereShare final : public ManeuverShare {
 public:
  ElsewhereShare(const BarMove& move) : move_(move) {
    planner_.emplace(std::make_shared<Workspace>(testing::barLabWorkspace(move.objects)),
                     std::make_shared<const AssemblyTask>(move.task));
  }
  void offer(std::size_t index, const Eigen::VectorXd& start,
             const std::optional<Eigen::VectorXd>& goal, bool open) override {
    const std::lock_guard lock(mutex_);
    EXPECT_EQ(index, starts_.size());
    starts_.push_back(start);
    goals_.push_back(goal);
    if (!open) closed.push_back(index);
  }
  bool take(std::size_t index) override {
    const std::lock_guard lock(mutex_);
    asked.push_back(index);
    return index % 2 == 0;
  }
  std::optional<PlanResult> await(std::size_t index) override {
    const std::lock_guard lock(mutex_);
    if (index == 3) return std::nullopt;
    awaited.push_back(index);
    return planner_->plan(starts_, index, move_.task.options, goals_[index]);
  }

  std::vector<std::size_t> closed, asked, awaited;
  std::optional<ManeuverPlanner> planner_;

 private:
  const BarMove& move_;
  std::mutex mutex_;
  std::vector<Eigen::VectorXd> starts_;

 public:
  std::vector<std::optional<Eigen::VectorXd>> goals_;
};

TEST(Assembly, ManeuversPlannedElsewhereGiveTheSameResult) {
  BarMove move = moveTheBar();
  addBackToAFrame(move);

  Workspace alone = testing::barLabWorkspace(move.objects);
  const AssemblyResult expected = runAssembly(alone, move.task);
  ElsewhereShare share(move);
  Workspace here = testing::barLabWorkspace(move.objects);
  const AssemblyResult shared = runAssembly(here, move.task, {}, {}, 2, &share);
  ASSERT_TRUE(expected.succeeded) << expected.failure;
  ASSERT_TRUE(shared.succeeded) << shared.failure;
  ASSERT_EQ(shared.maneuvers.size(), 6u);
  // "up" was planned by the frame goal's check: offered closed, never asked for.
  EXPECT_EQ(share.closed, std::vector<std::size_t>{5});
  std::sort(share.asked.begin(), share.asked.end());
  EXPECT_EQ(share.asked, (std::vector<std::size_t>{0, 1, 2, 3, 4}));
  EXPECT_EQ(share.awaited, (std::vector<std::size_t>{1}));
  EXPECT_EQ(share.planner_->next(), 1u);
  for (std::size_t m = 0; m < expected.maneuvers.size(); ++m) {
    const auto& a = expected.maneuvers[m].plan.trajectory.samples;
    const auto& b = shared.maneuvers[m].plan.trajectory.samples;
    ASSERT_EQ(a.size(), b.size()) << m;
    for (std::size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(a[k].t, b[k].t);
      EXPECT_EQ(a[k].q, b[k].q) << "maneuver " << m << ", sample " << k;
      EXPECT_EQ(a[k].qd, b[k].qd);
    }
  }
  // Planned maneuvers are offered with the goals the chain resolved, scripted ones without.
  ASSERT_EQ(share.goals_.size(), 6u);
  EXPECT_FALSE(share.goals_[0]);
  EXPECT_EQ(share.goals_[1], expected.maneuvers[1].plan.goal);
  EXPECT_EQ(share.goals_[4], expected.maneuvers[4].plan.goal);
  // The frame goal planned elsewhere: from its own walk (its IK solved again, or from the
  // chain's answer), the same as here.
  std::vector<Eigen::VectorXd> starts;
  for (const ManeuverResult& m : expected.maneuvers) {
    starts.push_back(m.plan.trajectory.samples.front().q);
  }
  const PlanResult frame = share.planner_->plan(starts, 4, move.task.options);
  ASSERT_EQ(frame.status, PlanStatus::kSucceeded) << frame.message;
  EXPECT_EQ(frame.goal, expected.maneuvers[4].plan.goal);
  EXPECT_EQ(frame.trajectory.samples.back().q,
            expected.maneuvers[4].plan.trajectory.samples.back().q);
  const PlanResult from_goal = share.planner_->plan(starts, 4, move.task.options, share.goals_[4]);
  ASSERT_EQ(from_goal.status, PlanStatus::kSucceeded) << from_goal.message;
  EXPECT_EQ(from_goal.trajectory.samples.size(), frame.trajectory.samples.size());
  for (std::size_t k = 0; k < frame.trajectory.samples.size(); ++k) {
    EXPECT_EQ(from_goal.trajectory.samples[k].q, frame.trajectory.samples[k].q) << k;
  }
  EXPECT_THROW(share.planner_->plan(starts, 2, move.task.options), std::invalid_argument);
  EXPECT_THROW(share.planner_->plan(starts, 6, move.task.options), std::invalid_argument);
}

TEST(Assembly, ReplayRebuildsEachManeuversSceneWithoutPlanning) {
  BarMove move = moveTheBar();
  AssemblyStep after;  // a step after the place: its scene has the bar back in the field
  after.name = "after";
  after.maneuvers.push_back(scripted("nudge", 1, 0.05));
  move.task.steps.push_back(after);
  Workspace planned_in = testing::barLabWorkspace(move.objects);
  std::vector<SceneFacts> planned;
  const AssemblyResult result =
      runAssembly(planned_in, move.task, {},
                  [&](const ManeuverResult&, const MotionScene& scene, const Eigen::VectorXd&) {
                    planned.push_back(factsOf(scene, move.centre));
                  });
  ASSERT_TRUE(result.succeeded) << result.failure;
  ASSERT_EQ(result.maneuvers.size(), 4u);
  std::vector<Eigen::VectorXd> starts;
  for (const ManeuverResult& m : result.maneuvers) {
    starts.push_back(m.plan.trajectory.samples.front().q);
  }
  for (std::size_t i = 0; i < starts.size(); ++i) {
    Workspace fresh = testing::barLabWorkspace(move.objects);
    const ReplayedManeuver replay = replayAssembly(fresh, move.task, starts, i);
    const SceneFacts replayed = factsOf(replay.motion, move.centre);
    EXPECT_EQ(replay.carried.size(), planned[i].carried.size()) << "maneuver " << i;
    EXPECT_EQ(replayed.spheres, planned[i].spheres) << "maneuver " << i;
    EXPECT_EQ(replayed.obstacles, planned[i].obstacles) << "maneuver " << i;
    EXPECT_EQ(replayed.carried, planned[i].carried) << "maneuver " << i;
    EXPECT_EQ(replayed.allow_contact, planned[i].allow_contact) << "maneuver " << i;
    for (std::size_t k = 0; k < replayed.distances.size(); ++k) {
      EXPECT_NEAR(replayed.distances[k], planned[i].distances[k], 1e-12) << "maneuver " << i;
    }
  }
  // The bar is carried in the first three and back in the scene, 0.8 m along -y, in the last.
  EXPECT_EQ(planned[2].carried, std::vector<std::string>{"bar"});
  EXPECT_TRUE(planned[3].carried.empty());
  EXPECT_LT(planned[3].distances[1], 0.0);
  EXPECT_GT(planned[0].distances[1], 0.0);

  Workspace fresh = testing::barLabWorkspace(move.objects);
  EXPECT_THROW(replayAssembly(fresh, move.task, starts, 4), std::invalid_argument);
  EXPECT_THROW(replayAssembly(fresh, move.task, std::span(starts).first(2), 2),
               std::invalid_argument);
}

TEST(Assembly, StopsAtTheFirstFailureAndNamesIt) {
  Workspace workspace =
      testing::barLabWorkspace({{"crate", testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.45})}});
  AssemblyTask task;
  task.start = testing::reachingDown();
  task.start[0] = 4.5;  // over the crate
  task.start[2] = 1.2;
  AssemblyStep step;
  step.name = "first";
  step.maneuvers.push_back(scripted("sideways", 1, 0.1));
  step.maneuvers.push_back(scripted("down onto the crate", 2, -0.5));
  step.maneuvers.push_back(scripted("never run", 1, 0.1));
  task.steps.push_back(step);
  const AssemblyResult result = runAssembly(workspace, task);
  EXPECT_FALSE(result.succeeded);
  ASSERT_EQ(result.maneuvers.size(), 2u);
  EXPECT_EQ(result.maneuvers[1].plan.status, PlanStatus::kInvalidMotionPlan);
  EXPECT_NE(result.failure.find("step 'first', maneuver 'down onto the crate'"), std::string::npos)
      << result.failure;
  EXPECT_NE(result.failure.find("INVALID_MOTION_PLAN"), std::string::npos);
  EXPECT_NEAR(result.final_configuration[1], task.start[1] + 0.1, 1e-9);
  task.steps[0].place = {"crate"};  // not carried
  task.steps[0].maneuvers.resize(1);
  EXPECT_THROW(runAssembly(workspace, task), std::invalid_argument);
}

}  // namespace
}  // namespace cast::planning
