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

// The task's maneuvers in order, each maneuver's pick done in `workspace` before it and each
// step's places after its last maneuver. `visit(step, index, maneuver, scene, carried, start)`
// returns the configuration the maneuver ended at, or nullopt to stop the walk there;
// `placed(step, ms)` is told each step's field update time once its places are done.
using ManeuverVisit = std::function<std::optional<Eigen::VectorXd>(
    std::size_t, std::size_t, const Maneuver&, const MotionScene&,
    const std::vector<CarriedObject>&, const Eigen::VectorXd&)>;

void walkAssembly(Workspace& workspace, const AssemblyTask& task, const ManeuverVisit& visit,
                  const std::function<void(std::size_t, double)>& placed) {
  Eigen::VectorXd q = task.start;
  std::vector<CarriedObject> carried;
  for (std::size_t s = 0; s < task.steps.size(); ++s) {
    const AssemblyStep& step = task.steps[s];
    for (std::size_t m = 0; m < step.maneuvers.size(); ++m) {
      const Maneuver& maneuver = step.maneuvers[m];
      if (maneuver.pick) {
        carried.push_back(workspace.pick(maneuver.pick->object, maneuver.pick->link, q));
      }
      const MotionScene scene =
          workspace.motionScene(carried, movingGroups(maneuver), maneuver.allow_contact);
      std::optional<Eigen::VectorXd> end = visit(s, m, maneuver, scene, carried, q);
      if (!end) return;
      q = std::move(*end);
    }
    double place_ms = 0.0;
    for (const std::string& id : step.place) {
      const auto it = std::find_if(carried.begin(), carried.end(),
                                   [&](const CarriedObject& c) { return c.object == id; });
      if (it == carried.end()) {
        throw std::invalid_argument("assembly: step '" + step.name + "' places '" + id +
                                    "', which is not carried");
      }
      place_ms += workspace.place(*it, q);
      carried.erase(it);
    }
    placed(s, place_ms);
  }
}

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

}  // namespace

AssemblyResult runAssembly(Workspace& workspace, const AssemblyTask& task,
                           const AssemblyProgress& progress, const AssemblyObserver& observer,
                           int workers) {
  const robot::RobotModel& model = workspace.robot();
  checkStart(model, task);
  std::size_t total = 0;
  for (const AssemblyStep& step : task.steps) total += step.maneuvers.size();

  // 1. The chain, in order: every maneuver's scene and start, each start the end of the one
  // before (a planned maneuver ends at its goal, IK solved here as planMotion solves it; a
  // scripted one at its start moved by its delta). It stops where no end can be known (no IK
  // solution, a move out of the limits): that maneuver fails when planned below.
  struct Link {
    std::size_t step = 0;
    const Maneuver* maneuver = nullptr;
    std::map<std::string, GroupGoal> goal;
    MotionScene scene;
    Eigen::VectorXd start;
    PlanResult plan;  // filled in by the worker that plans it
  };
  // The chain grows while its first maneuvers are planned already (2. below); a deque keeps
  // every link where it is as it grows. Under chain_mutex: its size, known_moves, next_link, walked.
  std::deque<Link> chain;
  std::mutex chain_mutex;
  std::condition_variable chain_grew;
  bool walked = false;
  std::size_t next_link = 0;
  std::vector<double> place_ms(task.steps.size(), 0.0);
  // Scripted moves already planned by a goal's leaves-way check, by their index in the chain.
  std::map<std::size_t, PlanResult> known_moves;
  const auto chained = [&](std::size_t s, std::size_t m, const Maneuver& maneuver,
                           const MotionScene& scene, const std::vector<CarriedObject>& carried,
                           const Eigen::VectorXd& q) -> std::optional<Eigen::VectorXd> {
    Link link{s, &maneuver, maneuver.goal, scene, q, {}};
    // The scripted moves right after it in its step, of the groups it moves, until a pick or
    // another maneuver: the IK's answer must leave them a certified way (their scenes are
    // the ones the walk gives them).
    std::vector<std::pair<MotionScene, ScriptedMove>> after;
    for (std::size_t k = m + 1; k < task.steps[s].maneuvers.size(); ++k) {
      const Maneuver& next = task.steps[s].maneuvers[k];
      if (!next.scripted || next.pick || maneuver.goal.count(next.scripted->group) == 0) break;
      after.emplace_back(workspace.motionScene(carried, movingGroups(next), next.allow_contact),
                         *next.scripted);
    }
    // Each goal's answer is kept: asked again for the same goal (when the maneuver is planned
    // below, its IK solved again as here) it is not computed again, and the accepted goal's
    // moves are the results of those maneuvers (their scenes and starts are these).
    const PlanOptions& options = task.options;
    auto checked = std::make_shared<CheckedGoals>();
    const auto leaves_way = [after, &options, checked](const Eigen::VectorXd& goal) {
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
    for (auto& [group, target] : link.goal) {
      if (!target.tcp_frame) continue;
      if (!after.empty()) target.leaves_way = leaves_way;
      for (const auto& [joint, room] : roomFor(model, task, s, m, group)) {
        const auto [it, added] = target.joint_bounds.emplace(joint, room);
        if (!added) {
          it->second = {std::max(it->second.first, room.first),
                        std::min(it->second.second, room.second)};
        }
      }
    }
    Eigen::VectorXd end = q;
    bool known = true;
    if (maneuver.scripted) {
      end[maneuver.scripted->joint] += maneuver.scripted->delta;
      known = model.withinLimits(end);
    } else if (model.withinLimits(q)) {
      const internal::GoalStage ik = internal::solveGoal(scene, q, link.goal, task.options.ik);
      known = ik.status.ok();
      end = ik.goal;
    } else {
      known = false;
    }
    {
      const std::lock_guard lock(chain_mutex);
      chain.push_back(std::move(link));
      if (known && !after.empty()) {
        const std::lock_guard checked_lock(checked->mutex);
        const auto it = checked->by_goal.find(goalKey(end));
        if (it != checked->by_goal.end() && it->second) {
          for (std::size_t j = 0; j < it->second->size(); ++j) {
            known_moves.emplace(chain.size() + j, (*it->second)[j]);
          }
        }
      }
    }
    chain_grew.notify_all();
    if (!known) return std::nullopt;
    return end;
  };
  // 2. Every maneuver of the chain planned on its own, on `workers` threads, each as soon as its
  // link is known (the chain is walked on this thread meanwhile): each depends only on its
  // scene, start and goal, so the results are the same whatever their number. Maneuvers after
  // one that failed are not started.
  std::atomic<std::size_t> first_failure{std::numeric_limits<std::size_t>::max()};
  std::mutex progress_mutex;
  std::size_t done = 0;
  std::exception_ptr error;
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
        link->plan = known ? std::move(*known)
                     : link->maneuver->scripted
                         ? scriptedMotion(link->scene, link->start, link->maneuver->scripted->joint,
                                          link->maneuver->scripted->delta, task.options)
                         : planMotion(link->scene, link->start, link->goal, task.options);
      } catch (...) {
        const std::lock_guard lock(progress_mutex);
        if (!error) error = std::current_exception();
        first_failure = std::min(first_failure.load(), i);
        continue;
      }
      if (link->plan.status != PlanStatus::kSucceeded) {
        std::size_t seen = first_failure.load();
        while (i < seen && !first_failure.compare_exchange_weak(seen, i)) {
        }
      }
      if (progress) {
        const std::lock_guard lock(progress_mutex);
        progress(++done, total, task.steps[link->step].name + ": " + link->maneuver->name);
      }
    }
  };
  std::vector<std::thread> threads;
  for (int t = 1; t < std::max(workers, 1); ++t) threads.emplace_back(work);
  std::exception_ptr walk_error;
  try {
    walkAssembly(workspace, task, chained, [&](std::size_t s, double ms) { place_ms[s] = ms; });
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
      const PlanResult& failed = result.maneuvers.back().plan;
      result.failure = "step '" + task.steps[link.step].name + "', maneuver '" +
                       link.maneuver->name + "': " + planStatusName(failed.status) + ": " +
                       failed.message;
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

ReplayedManeuver replayAssembly(Workspace& workspace, const AssemblyTask& task,
                                std::span<const Eigen::VectorXd> starts, std::size_t index) {
  checkStart(workspace.robot(), task);
  if (starts.size() <= index) {
    throw std::invalid_argument("assembly replay: maneuver " + std::to_string(index) +
                                " needs the starts of maneuvers 0-" + std::to_string(index) +
                                ", got " + std::to_string(starts.size()));
  }
  std::optional<ReplayedManeuver> found;
  std::size_t k = 0;
  const auto visit = [&](std::size_t, std::size_t, const Maneuver&, const MotionScene& scene,
                         const std::vector<CarriedObject>& carried,
                         const Eigen::VectorXd&) -> std::optional<Eigen::VectorXd> {
    if (k == index) {
      found = ReplayedManeuver{scene, carried};
      return std::nullopt;
    }
    return starts[++k];
  };
  walkAssembly(workspace, task, visit, [](std::size_t, double) {});
  if (!found) {
    throw std::invalid_argument("assembly replay: the task has no maneuver " +
                                std::to_string(index));
  }
  return std::move(*found);
}

}  // namespace cast::planning
