#pragma once
// Plans, assemblies and their jobs (API.md "Plans", "Assembly sequences"). A request is decoded
// and checked on the HTTP thread, stored with its job (one transaction), then planned by a
// worker of the bounded pool; a full pool is a 429 with Retry-After and nothing stored. The
// result and the job's final state are written in one transaction. Synchronous plans are jobs
// too: the request waits for its job.
//
// Jobs are held by leases (store.hpp, StoredJob): this server (its replica id) holds the jobs it
// creates, and a coordinator thread renews their leases, stops those cancelled from another
// server, writes their progress to the store, and claims jobs nobody holds (their server died:
// its leases expired) when a worker is free, rebuilding each from its stored request. A result
// is written only with the fence of the claim that ran it.
//
// Thread-safety: every public member function may be called from any thread at once (the HTTP
// threads); the live jobs and the counters are guarded by one mutex, the store and the scene
// service guard themselves, and each job is planned on one worker of the pool.

#include "cast/server/robot_catalog.hpp"
#include "jobs.hpp"
#include "reply.hpp"
#include "scene_service.hpp"
#include "shared_maneuvers.hpp"
#include "store.hpp"

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>

namespace cast::planning {
struct AssemblyResult;
}

namespace cast::server {

struct PlanLimits {
  int workers = 2;
  int max_queue = 32;
  double max_time_limit_s = 120.0;  ///< caps every plan's options.time_limit_s
  /// How often the coordinator looks for jobs nobody holds and writes progress (seconds); the
  /// leases it renews are the store's (Store::leaseSeconds), renewed every fifth of them.
  double poll_s = 0.25;
};

/// What fits an uploaded robot on a worker (RobotService::fit for that robot).
using RobotFit = std::function<nlohmann::json(Job&)>;

class PlanService {
 public:
  PlanService(Store& store, SceneService& scenes, RobotCatalog& catalog, PlanLimits limits);
  /// Stops the coordinator, cancelAll(), then waits for the workers.
  ~PlanService();

  /// This server's id as the owner of the jobs it holds.
  const std::string& replica() const { return replica_; }
  /// How a claimed robot fit is run (RobotService gives it once, before start()).
  void setRobotFit(std::function<RobotFit(const std::string& robot)> make);
  /// Starts the coordinator (leases, progress, claims); once the server is set up.
  void start();
  /// Stops it (before what it calls goes: the robot fit); also done by the destructor.
  void stopCoordinator();
  /// A claimed job whose server stopped this often is failed rather than run again.
  static constexpr int kMaxAttempts = 3;

  /// Cancels every job of this process (a clean stop): queued ones at once, running ones at the
  /// planner's next check; each ends "cancelled" in the store. On a shared store they are
  /// released instead (Store::releaseJob): another server claims and runs them.
  void cancelAll();

  /// Fails the jobs (with their plans and assemblies) that a stopped process left queued or
  /// running, with API.md's INTERNAL_ERROR; at the start, before any job of this process (on
  /// SQLite). On a full disk the coordinator does it once there is room, and claims nothing
  /// before.
  void failInterruptedJobs();

  /// POST /v1/plans: 200 / 422 (sync), 202 {"job", "plan"} (async), 429 when full.
  Reply submitPlan(const nlohmann::json& body);
  /// GET /v1/plans/{id}.
  Reply plan(const std::string& id);
  /// ?from_s=&to_s= of a trajectory request (absent: its start, its end).
  struct TrajectoryWindow {
    std::optional<std::string> from_s;
    std::optional<std::string> to_s;
  };
  /// GET /v1/plans/{id}/trajectory?format=&rate_hz=&from_s=&to_s= (absent: as planned, whole):
  /// the window first, then the rate, so that a long trajectory is read in pages.
  /// GET /v1/plans/{id}/poses?t=...&links=...: link and tool poses at those times.
  Reply poses(const std::string& id, const std::optional<std::string>& times,
              const std::optional<std::string>& links);
  Reply trajectory(const std::string& id, const std::optional<std::string>& format,
                   const std::optional<std::string>& rate_hz, const TrajectoryWindow& window);
  /// What an execution of a stored plan is built on: the plan's motion scene rebuilt from its
  /// stored request and scene revision, the optimizer's problem and options of the attempt that
  /// gave its trajectory, and its support states.
  struct ExecutionBasis {
    std::shared_ptr<const robot::RobotModel> model;
    std::shared_ptr<const planning::Workspace> workspace;  ///< keeps the scene alive
    planning::MotionScene scene;
    planning::GpmpProblem problem;
    planning::GpmpOptions gpmp;
    planning::TimingOptions timing;
    std::vector<Eigen::VectorXd> states;
  };
  /// A maneuver of a stored assembly is rebuilt from the assembly: its scene, then the picks and
  /// places up to the maneuver replayed from where each earlier maneuver started.
  /// @throws api::ApiError kNotFound for an unknown plan; nothing (and *conflict set to the 409)
  /// for a plan without a trajectory or without optimized states (scripted moves, plans stored
  /// by an older server).
  std::optional<ExecutionBasis> executionBasis(const std::string& id, Reply* conflict);
  /// GET /v1/plans/{id}/scene: what the plan was certified against, for drawing it: {"robot",
  /// "scene": {"id", "revision"} | null, "objects": [{"id", "vertices", "faces"}] (world frame,
  /// m, the objects it carries left out), "carried": [{"id", "link", "X_LO": 4 x 4, "vertices",
  /// "faces"}] (object frame; X_LO its pose in the link's frame)}. 404 unknown plan, 409 a plan
  /// without a trajectory or an assembly's maneuver (its scene is not kept).
  Reply scene(const std::string& id);
  /// The most times of one clearance request.
  static constexpr std::size_t kMaxClearanceTimes = 200;
  /// GET /v1/plans/{id}/clearance?t=...: the exact mesh clearances at those times
  /// (planning::MeshCertifier::clearances over the pairs the plan's certificate checks), each
  /// category with its closest pair: {"clearance": [{"t", "obstacle"|"self"|"arm": {"distance_m",
  /// "link", "other", "p_link", "p_other"}}], "report_limit_m": 0.5, "cable": null} (the cable
  /// model is not in plans). 400 at /query/t as poses() (at most kMaxClearanceTimes); 404, 409
  /// as scene().
  Reply clearance(const std::string& id, const std::optional<std::string>& times);
  /// POST /v1/assemblies: 202 {"job", "assembly"}.
  Reply submitAssembly(const nlohmann::json& body);
  /// GET /v1/assemblies/{id}.
  Reply assembly(const std::string& id);
  /// POST /v1/assemblies/from-timber: the assembly file that builds a compas_timber model in a
  /// robot's cell (api/timber_assembly.hpp), computed at once: 200 {"assembly", "beams",
  /// "nails", "maneuvers", "warnings"}.
  Reply timberAssembly(const nlohmann::json& body);
  /// Queues the fit of an uploaded robot as a job of kind "robot" (API.md "Robots"): the robot
  /// with its meshes (and the mesh values they came from) and the job are stored in one
  /// transaction (with `refit`, the robot is
  /// stored already and gets a new job), then `fit` runs on a worker and returns the fit's
  /// report (it may set the job's progress and should stop once cancelled; what it throws fails
  /// the job: an ApiError with its code, anything else as INTERNAL_ERROR). 202 {"job"}; 429 when
  /// the queue is full (nothing stored). @throws StoreConflict when the robot's id is taken.
  Reply submitRobotFit(const StoredRobot& robot, const std::vector<NewMesh>& meshes,
                       const std::vector<std::pair<std::string, std::string>>& sources, bool refit,
                       RobotFit fit);
  /// GET /v1/jobs/{id}.
  Reply job(const std::string& id);
  /// DELETE /v1/jobs/{id}: 200 with the job, 409 when it had finished.
  Reply cancel(const std::string& id);
  /// A job that is queued or running in this process, for its event stream; else null.
  std::shared_ptr<Job> liveJob(const std::string& id);
  /// The view of a job from the store (a finished one, one of an earlier process, or one that
  /// another server holds: its progress as that server last wrote it).
  /// @throws api::ApiError kNotFound.
  JobView storedJob(const std::string& id);

  /// Prometheus lines: queue length, busy workers, plans finished by status.
  std::string metricsText();

 private:
  struct RebuiltPlan;
  /// The motion scene of a stored plan (of POST /v1/plans or an assembly's maneuver), rebuilt as
  /// it was planned. @throws std::runtime_error as replayedManeuver.
  RebuiltPlan rebuildPlan(const StoredPlan& stored);
  /// Tracks the stored job as live and queues `run` for it on a worker (on a reservation of the
  /// pool); a job cancelled while queued is skipped.
  std::shared_ptr<Job> queue(const StoredJob& stored,
                             std::function<void(const std::shared_ptr<Job>&)> run);
  void forget(const std::string& id);
  void countFinished(JobState state);
  /// A plan (an assembly) decoded and checked on the HTTP thread, not yet stored.
  struct PlanTask;
  struct AssemblyRun;
  /// `stored`: the plan (assembly) of a claimed job, rebuilt with its ids and scene revision.
  PlanTask decodePlan(const nlohmann::json& body, const StoredPlan* stored = nullptr);
  AssemblyRun decodeAssembly(const nlohmann::json& body, const StoredAssembly* stored = nullptr);
  /// The coordinator's loop and its three duties.
  void coordinate();
  void renewLeases();
  void writeProgress();
  void claimJobs();
  /// Queues a claimed job, rebuilt from the store, on a reservation of the pool.
  void adopt(const StoredJob& job);
  /// Records a job ended without running (cancelled, or failed with `error`), with its claim.
  void endUnrun(const StoredJob& job, JobState state, const nlohmann::json& error);
  /// Stores a job's end without a result: its state and error, its plan's or assembly's
  /// {"status", "error"} (or its robot fit's error). @throws what the store throws.
  void storeEnded(const StoredJob& job, JobState state, const nlohmann::json& error);
  /// The error of a job whose result the store refused (a full disk: retry once there is room).
  static nlohmann::json storeFailure(const std::exception& e);
  /// Stores the ends of jobs that finished while not even their failure could be stored.
  void settleStranded();
  /// On a worker: plans the job's plan (runs its assembly) and settles the job.
  void runPlan(const std::shared_ptr<Job>& job, PlanTask& task);
  void runAssembly(const std::shared_ptr<Job>& job, AssemblyRun& run);
  /// A stored assembly rebuilt for planning its maneuvers here (SharedManeuvers::Load).
  SharedManeuvers::Assembly sharedAssembly(const std::string& id);
  /// A worker free for a maneuver of another server's assembly: none running or queued on it,
  /// counting each running assembly's extra planning threads.
  bool workerIdle() const;
  /// The stored plans of an assembly's planned maneuvers; each maneuver's entry of
  /// `maneuvers` gets its plan id.
  std::vector<StoredPlan> maneuverPlans(const AssemblyRun& run,
                                        const planning::AssemblyResult& result,
                                        nlohmann::json& maneuvers);
  /// Stores a finished job's result with `write` (a failure to store fails the job), then
  /// counts it, finishes the live job and forgets it.
  void settle(Job& job, const std::string& what, JobState state, nlohmann::json error,
              const std::function<void()>& write);
  /// No room: this server's pool is full or, on a shared store, --max-queue jobs wait.
  bool full();
  Reply overloaded();
  StoredJob ownJob(StoredJob job) const;
  void queueRobotFit(const StoredJob& job, RobotFit fit);
  Reply cancelElsewhere(const std::string& id);
  /// Job::cancel(), recording a queued job's cancellation in the store.
  Job::CancelOutcome cancelLive(Job& job);
  /// Fills out.scene and out.options for `plan`, a maneuver of a stored assembly: the
  /// assembly's scene, then the picks and places up to the maneuver replayed from where each
  /// earlier maneuver started. @throws std::runtime_error when the assembly or an earlier
  /// maneuver's trajectory is missing from the store.
  void replayedManeuver(const StoredPlan& plan, RebuiltPlan& out);

  Store& store_;
  SceneService& scenes_;
  RobotCatalog& catalog_;
  PlanLimits limits_;
  const std::string replica_;
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Job>> live_;
  std::map<std::string, long long> finished_;              // by status, since start
  std::map<std::string, std::uint64_t> progress_written_;  // job -> view version in the store
  // Finished jobs whose end the store refused (a full disk): kept live, stored by the coordinator.
  std::set<std::string> stranded_;
  std::atomic<bool> interrupted_pending_{false};  // failInterruptedJobs waits for room
  std::function<RobotFit(const std::string& robot)> robot_fit_;
  SharedManeuvers maneuvers_;  // used by the pool's tasks: outlives it
  std::atomic<int> assembly_threads_{
      0};            // planning threads of running assemblies beyond their worker
  WorkerPool pool_;  // destroyed (joined) after the coordinator
  std::mutex coordinator_mutex_;
  std::condition_variable coordinator_wake_;
  bool stopping_ = false;
  bool claim_now_ = false;   // a worker came free: claim without waiting for the poll
  std::thread coordinator_;  // last: started once everything else is
};

}  // namespace cast::server
