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
#include <memory>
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

/// Other servers planning the maneuvers of the same task (the server's replicas, API.md "Jobs
/// across servers"). runAssembly offers each link of its chain as it is known (on the walking
/// thread, in order), asks before planning a maneuver whether it is to be planned here, and waits
/// for the results of those taken elsewhere (which ManeuverPlanner gives, bit for bit as here).
/// Its member functions may be called from runAssembly's threads at once.
class ManeuverShare {
 public:
  virtual ~ManeuverShare() = default;
  /// Maneuver `index` starts at `start`; a planned one whose goals the chain resolved ends at
  /// `goal` (its IK solved: planned elsewhere from that configuration, as here from the goals);
  /// `open`: it may be planned elsewhere (false: it is planned here, its result known already or
  /// its end unknown; only its start is shared).
  virtual void offer(std::size_t index, const Eigen::VectorXd& start,
                     const std::optional<Eigen::VectorXd>& goal, bool open) = 0;
  /// True when maneuver `index` is to be planned here, false when another server took it.
  virtual bool take(std::size_t index) = 0;
  /// The result of a maneuver another server took, once it is there; nullopt when it is to be
  /// planned here after all (that server stopped, or this run was cancelled).
  virtual std::optional<PlanResult> await(std::size_t index) = 0;
};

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
/// With `share`, the maneuvers may also be planned by other servers (ManeuverShare), with the
/// same result.
AssemblyResult runAssembly(Workspace& workspace, const AssemblyTask& task,
                           const AssemblyProgress& progress = {},
                           const AssemblyObserver& observer = {}, int workers = 1,
                           ManeuverShare* share = nullptr);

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

/// Plans the maneuvers of a task one at a time, each as runAssembly plans it, from the starts
/// runAssembly's chain gave them (ManeuverShare::offer): what another server runs for a maneuver
/// it took. Planning maneuvers in increasing order replays only the picks and places between
/// them. Not thread-safe: one maneuver at a time.
class ManeuverPlanner {
 public:
  /// `workspace`: the task's initial workspace, which the replayed picks and places change.
  /// @throws std::invalid_argument for a start that does not fit the robot.
  ManeuverPlanner(std::shared_ptr<Workspace> workspace, std::shared_ptr<const AssemblyTask> task);
  ~ManeuverPlanner();
  ManeuverPlanner(const ManeuverPlanner&) = delete;
  ManeuverPlanner& operator=(const ManeuverPlanner&) = delete;

  /// The first maneuver it can still plan (those before it are replayed already).
  std::size_t next() const;
  /// Maneuver `index` (counted over all steps), planned with `options` (the task's, with this
  /// server's termination); starts[k] is maneuver k's start for k = 0..index; `goal`: the
  /// configuration the chain resolved its goals to (ManeuverShare::offer), planned to instead of
  /// solving its IK again.
  /// @throws std::invalid_argument as replayAssembly, or for an index before next().
  PlanResult plan(std::span<const Eigen::VectorXd> starts, std::size_t index,
                  const PlanOptions& options, const std::optional<Eigen::VectorXd>& goal = {});

 private:
  struct Walk;
  std::shared_ptr<Workspace> workspace_;
  std::shared_ptr<const AssemblyTask> task_;
  std::unique_ptr<Walk> walk_;
};

}  // namespace cast::planning
