#pragma once
// A whole build, step by step (API.md "Assembly sequences"): each maneuver starts where the
// previous ended; `pick` takes an object out of the static scene and attaches it to a link at its
// current relative pose (before the maneuver moves); planned maneuvers go through planMotion,
// scripted ones (short single-joint moves) through scriptedMotion; after a step, `place` releases
// its objects where they are into the static scene for every later step. The run stops at the
// first maneuver that fails. Once the chain of configurations is known the maneuvers are
// independent, and are planned in parallel. A frame goal's IK takes the nearest answer from which
// the scripted moves right after it in its step (of its groups, up to a pick or another maneuver)
// certify in their scenes (GroupGoal::leaves_way), or the nearest valid one when none does.
// Summaries give the seed paper's tables per step (per member).

#include "cast/planning/pipeline.hpp"
#include "cast/planning/workspace.hpp"

#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace cast::planning {

struct ScriptedMove {
  std::string group;
  int joint = -1;  ///< stacked index
  double delta = 0.0;
};

struct Pick {
  std::string object;
  std::string link;
};

struct Maneuver {
  std::string name;
  std::optional<Pick> pick;
  std::map<std::string, GroupGoal> goal;  ///< a planned maneuver
  std::optional<ScriptedMove> scripted;   ///< or a scripted one
  std::vector<std::string> allow_contact;
};

struct AssemblyStep {
  std::string name;
  std::vector<Maneuver> maneuvers;
  std::vector<std::string> place;  ///< carried objects released after the step
};

struct AssemblyTask {
  Eigen::VectorXd start;
  PlanOptions options;
  std::vector<AssemblyStep> steps;
};

struct ManeuverResult {
  std::size_t step = 0;
  std::string name;
  bool scripted = false;
  PlanResult plan;
};

struct StepSummary {
  std::string name;
  int planned = 0;                    ///< planned maneuvers that succeeded
  int scripted = 0;                   ///< scripted maneuvers that succeeded
  double rrt_init_ms = 0.0;           ///< sum over the planned maneuvers of the seed time
  double offline_generation_s = 0.0;  ///< sum over the planned maneuvers of the whole plan time
  /// Averages over the planned maneuvers of each one's minimum clearance.
  double sphere_obstacle_m = 0.0, sphere_self_m = 0.0;
  double mesh_obstacle_m = 0.0, mesh_self_m = 0.0;
  /// The average of the certificate's cable clearance (Certificate::cable) over the planned
  /// maneuvers that checked a cable; NaN when none did.
  double mesh_cable_m = std::numeric_limits<double>::quiet_NaN();
  double place_update_ms = 0.0;  ///< field updates of the step's places
};

struct AssemblyResult {
  bool succeeded = false;
  std::string failure;  ///< "step 'left column', maneuver 'carry': GOAL_IN_COLLISION: ..."
  std::vector<ManeuverResult> maneuvers;
  std::vector<StepSummary> steps;
  Eigen::VectorXd final_configuration;
};

/// `progress(done, total, text)` is called as each maneuver has been planned (`done` of
/// `total`, from any of the planning threads, one call at a time) and at the end.
using AssemblyProgress = std::function<void(std::size_t, std::size_t, const std::string&)>;

/// `observer(result, scene, start)` is called for every maneuver, in order, once all are planned,
/// with the scene it was planned in and the configuration it started from (benchmarks replay
/// maneuvers with other planners).
using AssemblyObserver =
    std::function<void(const ManeuverResult&, const MotionScene&, const Eigen::VectorXd&)>;

/// Runs the task in `workspace` (which the picks and places change). The chain of start and goal
/// configurations is resolved in order (IK of every goal, the scripted deltas, the picks and
/// places), on the calling thread; every maneuver is planned on its own, on `workers` threads, as
/// soon as its link of the chain is known (a scripted move that a goal's leaves-way check planned
/// already is not planned again): the result is the same, bit for bit, whatever their number, and
/// a failed maneuver fails the run with the same error as one maneuver after the other.
/// @throws std::invalid_argument for a task that does not fit the robot (sizes, unknown groups,
///   links or objects, placing an object that is not carried).
AssemblyResult runAssembly(Workspace& workspace, const AssemblyTask& task,
                           const AssemblyProgress& progress = {},
                           const AssemblyObserver& observer = {}, int workers = 1);

/// The scene of one maneuver and the objects carried in it.
struct ReplayedManeuver {
  MotionScene motion;
  std::vector<CarriedObject> carried;
};

/// The scene maneuver `index` (counted over all steps, as AssemblyResult::maneuvers) was planned
/// in, rebuilt without planning: the task's picks and places up to it replayed in `workspace`
/// (the task's initial workspace, which they change), with `starts[k]` the configuration
/// maneuver k started from (its trajectory's first sample) for k = 0..index. What an execution,
/// the scene and the clearance of a stored assembly maneuver are built on.
/// @throws std::invalid_argument as runAssembly, for fewer than index + 1 starts, or for an index
///   beyond the task.
ReplayedManeuver replayAssembly(Workspace& workspace, const AssemblyTask& task,
                                std::span<const Eigen::VectorXd> starts, std::size_t index);

}  // namespace cast::planning
