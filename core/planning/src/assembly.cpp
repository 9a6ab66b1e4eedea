#include "cast/planning/assembly.hpp"

#include "pipeline_internal.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>

namespace cast::planning {
namespace {

std::vector<std::string> movingGroups(const Maneuver& m) {
  std::vector<std::string> groups;
  if (m.scripted) groups.push_back(m.scripted->group);
  for (const auto& [name, goal] : m.goal) groups.push_back(name);
  return groups;
}

// Bounds that leave room for the scripted moves of `group` after maneuver (step, index), up to
// the group's next planned maneuver: every running sum of their deltas keeps each joint within
// its limits.
std::map<int, std::pair<double, double>> roomFor(const robot::RobotModel& model,
                                                 const AssemblyTask& task, std::size_t step,
                                                 std::size_t index, const std::string& group) {
  std::map<int, double> sum, low, high;
  bool done = false;
  for (std::size_t s = step; s < task.steps.size() && !done; ++s) {
    const auto& maneuvers = task.steps[s].maneuvers;
    for (std::size_t m = (s == step ? index + 1 : 0); m < maneuvers.size() && !done; ++m) {
      const Maneuver& next = maneuvers[m];
      if (!next.scripted) {
        done = next.goal.count(group) != 0;
        continue;
      }
      if (next.scripted->group != group) continue;
      const int j = next.scripted->joint;
      sum[j] += next.scripted->delta;
      low[j] = std::min(low[j], sum[j]);
      high[j] = std::max(high[j], sum[j]);
    }
  }
  std::map<int, std::pair<double, double>> bounds;
  for (const auto& [j, total] : sum) {
    const robot::JointLimits& limits = model.actuatedJoint(j).limits;
    bounds[j] = {limits.lower - low[j] + 1e-6, limits.upper - high[j] - 1e-6};
  }
  return bounds;
}

StepSummary summarize(const std::string& name, const std::vector<ManeuverResult>& maneuvers,
                      std::size_t step) {
  StepSummary s;
  s.name = name;
  double cable_sum = 0.0;
  int cable_count = 0;
  for (const ManeuverResult& m : maneuvers) {
    if (m.step != step || m.plan.status != PlanStatus::kSucceeded) continue;
    if (m.scripted) {
      ++s.scripted;
      continue;
    }
    ++s.planned;
    s.rrt_init_ms += m.plan.timing.seed_ms;
    s.offline_generation_s += m.plan.timing.total_ms / 1000.0;
    s.sphere_obstacle_m += m.plan.sphere_clearance.obstacle_m;
    s.sphere_self_m += m.plan.sphere_clearance.self_m;
    s.mesh_obstacle_m += m.plan.certificate.obstacle.distance_m;
    s.mesh_self_m += m.plan.certificate.self.distance_m;
    if (std::isfinite(m.plan.certificate.cable.distance_m)) {
      cable_sum += m.plan.certificate.cable.distance_m;
      ++cable_count;
    }
  }
  if (cable_count > 0) s.mesh_cable_m = cable_sum / cable_count;
  if (s.planned > 0) {
    s.sphere_obstacle_m /= s.planned;
    s.sphere_self_m /= s.planned;
    s.mesh_obstacle_m /= s.planned;
    s.mesh_self_m /= s.planned;
  }
  return s;
}

// The task's maneuvers in order, one at a time: each maneuver's pick is done in the workspace
// when the walk reaches it (pickUp), each step's places after its last maneuver (advance).
class ChainWalk {
 public:
  ChainWalk(Workspace& workspace, const AssemblyTask& task)
      : workspace_(workspace), task_(task), q_(task.start) {
    finishSteps({});
  }

  bool done() const { return step_ >= task_.steps.size(); }
  /// The current maneuver's step, its place in the step and in the whole task.
  std::size_t step() const { return step_; }
  std::size_t inStep() const { return in_step_; }
  std::size_t index() const { return index_; }
  const Maneuver& maneuver() const { return task_.steps[step_].maneuvers[in_step_]; }
  const Eigen::VectorXd& start() const { return q_; }
  const std::vector<CarriedObject>& carried() const { return carried_; }

  /// Does the current maneuver's pick (once).
  void pickUp() {
    if (picked_) return;
    picked_ = true;
    const Maneuver& m = maneuver();
    if (m.pick) carried_.push_back(workspace_.pick(m.pick->object, m.pick->link, q_));
  }
  /// The current maneuver's scene (after its pick).
  MotionScene scene() {
    pickUp();
    const Maneuver& m = maneuver();
    return workspace_.motionScene(carried_, movingGroups(m), m.allow_contact);
  }
  /// Past the current maneuver, which ended at `end`; `placed(step, ms)` is told each step's
  /// field update time once its places are done.
  void advance(Eigen::VectorXd end, const std::function<void(std::size_t, double)>& placed) {
    pickUp();
    q_ = std::move(end);
    ++in_step_;
    ++index_;
    picked_ = false;
    finishSteps(placed);
  }

 private:
  // The places of every step the walk is at the end of.
  void finishSteps(const std::function<void(std::size_t, double)>& placed) {
    while (!done() && in_step_ >= task_.steps[step_].maneuvers.size()) {
      const AssemblyStep& step = task_.steps[step_];
      double place_ms = 0.0;
      for (const std::string& id : step.place) {
        const auto it = std::find_if(carried_.begin(), carried_.end(),
                                     [&](const CarriedObject& c) { return c.object == id; });
        if (it == carried_.end()) {
          throw std::invalid_argument("assembly: step '" + step.name + "' places '" + id +
                                      "', which is not carried");
        }
        place_ms += workspace_.place(*it, q_);
        carried_.erase(it);
      }
      if (placed) placed(step_, place_ms);
      ++step_;
      in_step_ = 0;
    }
  }

  Workspace& workspace_;
  const AssemblyTask& task_;
  Eigen::VectorXd q_;
  std::vector<CarriedObject> carried_;
  std::size_t step_ = 0, in_step_ = 0, index_ = 0;
  bool picked_ = false;
};

// What a frame goal's leaves-way check answered for each goal it was asked about: the scripted
// moves after it, planned (all succeeded), or nothing (one failed). Asked from the chain and
// again when the maneuver is planned (any thread).
struct CheckedGoals {
  std::mutex mutex;
  std::map<std::string, std::optional<std::vector<PlanResult>>> by_goal;
};

// A configuration's exact bits, as a map key.
std::string goalKey(const Eigen::VectorXd& q) {
  return std::string(reinterpret_cast<const char*>(q.data()),
                     static_cast<std::size_t>(q.size()) * sizeof(double));
}

void checkStart(const robot::RobotModel& model, const AssemblyTask& task) {
  if (task.start.size() != model.dof()) {
    throw std::invalid_argument("assembly: expected a start of " + std::to_string(model.dof()) +
                                " joint values");
  }
}

// One maneuver of the chain as it is planned: its goals bounded to leave room for the scripted
// moves of their groups after it and, for a frame goal followed in its step by scripted moves of
// its groups (until a pick or another maneuver), required to leave those moves a certified way
// from its IK answer (their scenes are the ones the walk gives them). Each goal's answer is kept
// in `checked`: asked again for the same goal (when the maneuver is planned, its IK solved again
// as in the chain) it is not computed again, and the accepted goal's moves are the results of
// those maneuvers (their scenes and starts are these).
struct Link {
  std::size_t step = 0;
  const Maneuver* maneuver = nullptr;
  std::map<std::string, GroupGoal> goal;
  MotionScene scene;
  Eigen::VectorXd start;
  std::shared_ptr<CheckedGoals> checked;  // null without scripted moves after it
  PlanResult plan;                        // filled in by whoever plans it
};

// The link of the walk's current maneuver; `options` (the task's) must outlive it.
Link linkAt(ChainWalk& walk, Workspace& workspace, const AssemblyTask& task,
            const PlanOptions& options) {
  const std::size_t s = walk.step();
  const Maneuver& maneuver = walk.maneuver();
  Link link{s, &maneuver, maneuver.goal, walk.scene(), walk.start(), nullptr, {}};
  std::vector<std::pair<MotionScene, ScriptedMove>> after;
  const std::vector<Maneuver>& in_step = task.steps[s].maneuvers;
  for (std::size_t k = walk.inStep() + 1; k < in_step.size(); ++k) {
    const Maneuver& next = in_step[k];
    if (!next.scripted || next.pick || maneuver.goal.count(next.scripted->group) == 0) break;
    after.emplace_back(
        workspace.motionScene(walk.carried(), movingGroups(next), next.allow_contact),
        *next.scripted);
  }
  std::function<bool(const Eigen::VectorXd&)> leaves_way;
  if (!after.empty()) {
    link.checked = std::make_shared<CheckedGoals>();
    leaves_way = [after, &options, checked = link.checked](const Eigen::VectorXd& goal) {
      const std::string key = goalKey(goal);
      {
        const std::lock_guard lock(checked->mutex);
        const auto it = checked->by_goal.find(key);
        if (it != checked->by_goal.end()) return it->second.has_value();
      }
      std::optional<std::vector<PlanResult>> moves(std::in_place);
      Eigen::VectorXd at = goal;
      for (const auto& [next_scene, move] : after) {
        moves->push_back(scriptedMotion(next_scene, at, move.joint, move.delta, options));
        if (moves->back().status != PlanStatus::kSucceeded) {
          moves.reset();
          break;
        }
        at[move.joint] += move.delta;
      }
      const bool ok = moves.has_value();
      const std::lock_guard lock(checked->mutex);
      checked->by_goal.emplace(key, std::move(moves));
      return ok;
    };
  }
  for (auto& [group, target] : link.goal) {
    if (!target.tcp_frame) continue;
    if (leaves_way) target.leaves_way = leaves_way;
    for (const auto& [joint, room] : roomFor(workspace.robot(), task, s, walk.inStep(), group)) {
      const auto [it, added] = target.joint_bounds.emplace(joint, room);
      if (!added) {
        it->second = {std::max(it->second.first, room.first),
                      std::min(it->second.second, room.second)};
      }
    }
  }
  return link;
}

PlanResult planLink(const Link& link, const PlanOptions& options) {
  const Maneuver& m = *link.maneuver;
  return m.scripted
             ? scriptedMotion(link.scene, link.start, m.scripted->joint, m.scripted->delta, options)
             : planMotion(link.scene, link.start, link.goal, options);
}

}  // namespace

AssemblyResult runAssembly(Workspace& workspace, const AssemblyTask& task,
                           const AssemblyProgress& progress, const AssemblyObserver& observer,
                           int workers, ManeuverShare* share) {
  const robot::RobotModel& model = workspace.robot();
  checkStart(model, task);
  std::size_t total = 0;
  for (const AssemblyStep& step : task.steps) total += step.maneuvers.size();

  // 1. The chain, in order: every maneuver's scene and start, each start the end of the one
  // before (a planned maneuver ends at its goal, IK solved here as planMotion solves it; a
  // scripted one at its start moved by its delta). It stops where no end can be known (no IK
  // solution, a move out of the limits): that maneuver fails when planned below.
  // The chain grows while its first maneuvers are planned already (2. below); a deque keeps
  // every link where it is as it grows. Under chain_mutex: its size, known_moves, next_link,
  // walked.
  std::deque<Link> chain;
  std::mutex chain_mutex;
  std::condition_variable chain_grew;
  bool walked = false;
  std::size_t next_link = 0;
  std::vector<double> place_ms(task.steps.size(), 0.0);
  // Scripted moves already planned by a goal's leaves-way check, by their index in the chain.
  std::map<std::size_t, PlanResult> known_moves;
  const auto walkChain = [&] {
    ChainWalk walk(workspace, task);
    while (!walk.done()) {
      Link link = linkAt(walk, workspace, task, task.options);
      Eigen::VectorXd end = link.start;
      bool known = true;
      if (link.maneuver->scripted) {
        end[link.maneuver->scripted->joint] += link.maneuver->scripted->delta;
        known = model.withinLimits(end);
      } else if (model.withinLimits(link.start)) {
        const internal::GoalStage ik =
            internal::solveGoal(link.scene, link.start, link.goal, task.options.ik);
        known = ik.status.ok();
        end = ik.goal;
      } else {
        known = false;
      }
      const std::size_t index = walk.index();
      if (share != nullptr) {
        bool planned = false;
        {
          const std::lock_guard lock(chain_mutex);
          planned = known_moves.count(index) != 0;
        }
        // A maneuver whose end is unknown fails: here, with the message it fails with alone.
        const bool resolved = known && !link.maneuver->scripted;
        share->offer(index, link.start, resolved ? std::optional(end) : std::nullopt,
                     known && !planned);
      }
      {
        const std::lock_guard lock(chain_mutex);
        const std::shared_ptr<CheckedGoals> checked = link.checked;
        chain.push_back(std::move(link));
        if (known && checked) {
          const std::lock_guard checked_lock(checked->mutex);
          const auto it = checked->by_goal.find(goalKey(end));
          if (it != checked->by_goal.end() && it->second) {
            for (std::size_t j = 0; j < it->second->size(); ++j) {
              known_moves.emplace(index + 1 + j, (*it->second)[j]);
            }
          }
        }
      }
      chain_grew.notify_all();
      if (!known) return;
      walk.advance(std::move(end), [&](std::size_t s, double ms) { place_ms[s] = ms; });
    }
  };
  // 2. Every maneuver of the chain planned on its own, on `workers` threads, each as soon as its
  // link is known (the chain is walked on this thread meanwhile), or by whoever took it from
  // `share`: each depends only on its scene, start and goal, so the results are the same
  // whatever their number. Maneuvers after one that failed are not started.
  std::atomic<std::size_t> first_failure{std::numeric_limits<std::size_t>::max()};
  std::mutex progress_mutex;
  std::size_t done = 0;
  std::exception_ptr error;
  std::vector<std::size_t> elsewhere;  // taken from the share by other servers
  const auto planned = [&](std::size_t i, const Link& link) {
    if (link.plan.status != PlanStatus::kSucceeded) {
      std::size_t seen = first_failure.load();
      while (i < seen && !first_failure.compare_exchange_weak(seen, i)) {
      }
    }
    if (progress) {
      const std::lock_guard lock(progress_mutex);
      progress(++done, total, task.steps[link.step].name + ": " + link.maneuver->name);
    }
  };
  const auto failed = [&](std::size_t i) {
    const std::lock_guard lock(progress_mutex);
    if (!error) error = std::current_exception();
    first_failure = std::min(first_failure.load(), i);
  };
  const auto work = [&] {
    while (true) {
      std::size_t i = 0;
      Link* link = nullptr;
      std::optional<PlanResult> known;
      {
        std::unique_lock lock(chain_mutex);
        chain_grew.wait(lock, [&] { return next_link < chain.size() || walked; });
        if (next_link >= chain.size()) return;  // walked, and every link taken
        i = next_link++;
        link = &chain[i];
        const auto it = known_moves.find(i);
        if (it != known_moves.end()) known = it->second;
      }
      if (i > first_failure.load()) continue;
      try {
        if (!known && share != nullptr && !share->take(i)) {
          const std::lock_guard lock(progress_mutex);
          elsewhere.push_back(i);
          continue;
        }
        link->plan = known ? std::move(*known) : planLink(*link, task.options);
      } catch (...) {
        failed(i);
        continue;
      }
      planned(i, *link);
    }
  };
  std::vector<std::thread> threads;
  for (int t = 1; t < std::max(workers, 1); ++t) threads.emplace_back(work);
  std::exception_ptr walk_error;
  try {
    walkChain();
  } catch (...) {
    walk_error = std::current_exception();
  }
  {
    const std::lock_guard lock(chain_mutex);
    walked = true;
    if (walk_error) next_link = chain.size();  // nothing more is started
  }
  chain_grew.notify_all();
  if (!walk_error) work();
  for (std::thread& thread : threads) thread.join();
  // The maneuvers other servers took, in order: their results, or planned here after all.
  std::sort(elsewhere.begin(), elsewhere.end());
  for (const std::size_t i : elsewhere) {
    if (walk_error || error || i > first_failure.load()) break;
    Link& link = chain[i];
    try {
      std::optional<PlanResult> there = share->await(i);
      link.plan = there ? std::move(*there) : planLink(link, task.options);
    } catch (...) {
      failed(i);
      break;
    }
    planned(i, link);
  }
  if (walk_error) std::rethrow_exception(walk_error);
  if (error) std::rethrow_exception(error);

  // 3. The results in order, up to the first failure, as one maneuver after the other gives them.
  AssemblyResult result;
  result.final_configuration = task.start;
  const auto summarizeSteps = [&](std::size_t steps) {
    for (std::size_t s = 0; s < steps; ++s) {
      StepSummary summary = summarize(task.steps[s].name, result.maneuvers, s);
      summary.place_update_ms = place_ms[s];
      result.steps.push_back(summary);
    }
  };
  for (std::size_t i = 0; i < chain.size(); ++i) {
    const Link& link = chain[i];
    ManeuverResult out{link.step, link.maneuver->name, link.maneuver->scripted.has_value(),
                       std::move(chain[i].plan)};
    const bool ok = out.plan.status == PlanStatus::kSucceeded;
    if (observer) observer(out, link.scene, link.start);
    result.maneuvers.push_back(std::move(out));
    if (!ok) {
      const PlanResult& failed_plan = result.maneuvers.back().plan;
      result.failure = "step '" + task.steps[link.step].name + "', maneuver '" +
                       link.maneuver->name + "': " + planStatusName(failed_plan.status) + ": " +
                       failed_plan.message;
      summarizeSteps(link.step);  // the steps before it, placed
      result.steps.push_back(summarize(task.steps[link.step].name, result.maneuvers, link.step));
      if (progress) progress(done, total, "failed: " + result.failure);
      return result;
    }
    result.final_configuration = result.maneuvers.back().plan.trajectory.samples.back().q;
  }
  summarizeSteps(task.steps.size());
  result.succeeded = true;
  if (progress) progress(done, total, "done");
  return result;
}

namespace {

// The walk to maneuver `index` (starts[k] the start of maneuver k): picks and places replayed.
void walkTo(ChainWalk& walk, std::span<const Eigen::VectorXd> starts, std::size_t index) {
  if (starts.size() <= index) {
    throw std::invalid_argument("assembly replay: maneuver " + std::to_string(index) +
                                " needs the starts of maneuvers 0-" + std::to_string(index) +
                                ", got " + std::to_string(starts.size()));
  }
  if (index < walk.index()) {
    throw std::invalid_argument("assembly replay: maneuver " + std::to_string(index) +
                                " is behind the walk (at maneuver " + std::to_string(walk.index()) +
                                ")");
  }
  while (!walk.done() && walk.index() < index) walk.advance(starts[walk.index() + 1], {});
  if (walk.done()) {
    throw std::invalid_argument("assembly replay: the task has no maneuver " +
                                std::to_string(index));
  }
}

}  // namespace

ReplayedManeuver replayAssembly(Workspace& workspace, const AssemblyTask& task,
                                std::span<const Eigen::VectorXd> starts, std::size_t index) {
  checkStart(workspace.robot(), task);
  ChainWalk walk(workspace, task);
  walkTo(walk, starts, index);
  MotionScene scene = walk.scene();
  return {std::move(scene), walk.carried()};
}

struct ManeuverPlanner::Walk {
  ChainWalk chain;
};

ManeuverPlanner::ManeuverPlanner(std::shared_ptr<Workspace> workspace,
                                 std::shared_ptr<const AssemblyTask> task)
    : workspace_(std::move(workspace)), task_(std::move(task)) {
  checkStart(workspace_->robot(), *task_);
  walk_ = std::make_unique<Walk>(Walk{ChainWalk(*workspace_, *task_)});
}

ManeuverPlanner::~ManeuverPlanner() = default;

std::size_t ManeuverPlanner::next() const {
  return walk_->chain.index();
}

PlanResult ManeuverPlanner::plan(std::span<const Eigen::VectorXd> starts, std::size_t index,
                                 const PlanOptions& options,
                                 const std::optional<Eigen::VectorXd>& goal) {
  walkTo(walk_->chain, starts, index);
  Link link = linkAt(walk_->chain, *workspace_, *task_, options);
  if (goal && !link.maneuver->scripted) {
    // The chain's IK answer: the same goal configuration planMotion's IK would give.
    const robot::RobotModel& model = workspace_->robot();
    if (goal->size() != model.dof()) {
      throw std::invalid_argument("maneuver planner: a goal of " + std::to_string(goal->size()) +
                                  " joint values, expected " + std::to_string(model.dof()));
    }
    for (auto& [group, target] : link.goal) {
      const std::vector<int>& joints = model.findGroup(group)->q_indices;
      Eigen::VectorXd values(static_cast<Eigen::Index>(joints.size()));
      for (std::size_t j = 0; j < joints.size(); ++j) {
        values[static_cast<Eigen::Index>(j)] = (*goal)[joints[j]];
      }
      target = GroupGoal::toConfiguration(values);
    }
  }
  return planLink(link, options);
}

}  // namespace cast::planning
