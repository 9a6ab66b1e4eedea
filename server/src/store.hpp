#pragma once
// The server's durable state, in one of two SQL engines (sql.hpp) with the same tables and the
// same promises:
//  - `sqlite:PATH` (the default, `--data-dir`'s cast.db): one file (WAL, synchronous=FULL, a busy
//    timeout) on one connection, so one writer;
//  - `postgresql://...` (a libpq URI): a pool of connections to a PostgreSQL database that
//    several servers may share.
// Every write that acknowledges a resource is one transaction, committed before the answer is
// sent: a scene revision with its objects and new meshes, a plan with its job, a result with its
// job's final state. Meshes are stored once, by the SHA-256 of their encoded form.
//
// Tables: robots (uploaded cells with their files), meshes, mesh_sources, scenes,
// scene_revisions, revision_objects, plans (id, revision), assemblies, jobs, executions,
// execution_measurements, execution_remainders. Schema 3; a SQLite file of schema 1 or 2 is
// migrated when opened (store.cpp's schema histories). Jobs queued or running when a process died
// are failed by failInterruptedJobs() at the next start, with their plans and assemblies. States
// and kinds are stored as job_states.hpp spells them.
//
// It knows nothing of HTTP: it returns what it stored or read (typed, or nothing for an unknown
// id) and throws the errors of store_errors.hpp; the error bodies a job or plan carries are given
// to it by the services.
//
// Thread-safety: every member function may be called from any thread at once; each call holds
// one connection of the pool for its whole length (its transaction included). On SQLite the pool
// is one connection, so calls are serialized; on PostgreSQL up to `connections` run at once, each
// seeing every call that returned before it began.

#include "job_states.hpp"
#include "store_errors.hpp"

#include <nlohmann/json.hpp>

#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace cast::server {

namespace sql {
class Connection;
enum class Engine;
}  // namespace sql

/// `location` with a PostgreSQL password replaced by "***" (for logs and /v1/health).
std::string storeLocationShown(const std::string& location);

struct StoredObject {
  std::string id;
  std::string mesh;      ///< SHA-256 of the encoded mesh (world frame, metres)
  nlohmann::json frame;  ///< the object's frame in the world, as given (a COMPAS Frame's data)
  std::size_t triangles = 0;
};

struct SceneRevision {
  std::string scene;
  std::string robot;
  int revision = 1;
  int latest = 1;        ///< filled in by reads
  nlohmann::json field;  ///< the field options (server/src/scene_service.cpp's form)
  std::vector<StoredObject> objects;
};

/// A mesh to store with a revision (encodeMesh; hash = common::sha256Hex of it).
struct NewMesh {
  std::string hash;
  std::string data;
  std::size_t triangles = 0;
};

struct SceneListing {
  std::string id;
  std::string robot;
  int revision = 0;
};

/// A job. Whoever runs it holds its lease: `owner` (a server's replica id) until `lease_until`,
/// renewed by the owner's heartbeat. Every claim of a job increments its `fence`, and every write
/// of its state or result names the fence it was claimed with: a write with a fence that is no
/// longer the job's (another server claimed it since, its lease having expired) is refused with
/// StoreFenced and changes nothing.
struct StoredJob {
  StoredJob() = default;
  /// A job as created: nobody holds it until `owner` and `fence` are set.
  StoredJob(std::string id_, JobKind kind_, std::string target_, JobState state_,
            nlohmann::json error_)
      : id(std::move(id_)),
        kind(kind_),
        target(std::move(target_)),
        state(state_),
        error(std::move(error_)) {}

  std::string id;
  JobKind kind = JobKind::kPlan;
  std::string target;  ///< the plan or assembly id
  JobState state = JobState::kQueued;
  nlohmann::json error;  ///< null unless failed or cancelled
  std::string owner;     ///< empty: nobody holds it (queued for any server)
  long long fence = 0;   ///< of the owner's claim (1 for a job created by the server running it)
  // Filled in by reads:
  int attempts = 0;  ///< claims so far (the first one included)
  bool cancel_requested = false;
  nlohmann::json progress;  ///< {"stage", "fraction"} as its owner last wrote it, or null
  int finishes = 0;         ///< results stored for it: 1 once finished, never more
};

/// What a server's heartbeat learns about the jobs it holds.
struct LeaseRenewal {
  std::vector<std::string> cancel_requested;  ///< cancelled from elsewhere: stop them
  std::vector<std::string> lost;  ///< claimed by another server since (or gone): drop them
};

/// A robot the server serves. An uploaded cell's `source` is {"urdf", "srdf", "cast", "meshes":
/// {URI: mesh hash}} (its meshes in the meshes table); a built-in cell's is null.
struct StoredRobot {
  std::string id;
  int dof = 0;
  nlohmann::json source;
  std::string job;           ///< its latest fit's job (empty for a built-in cell)
  nlohmann::json fit;        ///< the fit's report once it succeeded, else null
  nlohmann::json fit_error;  ///< the fit's error (API.md's error object) once it failed
};

struct StoredPlan {
  std::string id;
  int revision = 1;
  std::string robot;
  std::string scene;  ///< empty for an inline scene
  int scene_revision = 0;
  JobState status = JobState::kQueued;
  nlohmann::json request;
  nlohmann::json result;   ///< the answer without its trajectory (null while queued or running)
  std::string trajectory;  ///< encodeTrajectory; empty when there is none
  /// What an execution rebuilds the estimator from (PlanResult::optimized as JSON); null for
  /// scripted moves and plans of schema 1.
  nlohmann::json optimized;
};

struct StoredAssembly {
  std::string id;
  JobState status = JobState::kQueued;
  nlohmann::json request;
  nlohmann::json result;  ///< null until finished
};

/// An assembly maneuver that a server claimed to plan for the assembly's owner (PlanService:
/// replicas share an assembly's maneuvers), with the fence of its claim.
struct ClaimedManeuver {
  std::string assembly;
  std::size_t index = 0;
  long long fence = 0;
  std::string goal;  ///< encodeVector of the goal its chain resolved, or empty
};

/// An offered maneuver as its assembly's owner waits on it.
struct OfferedManeuver {
  enum class State { kOpen, kDone, kFailed };
  State state = State::kOpen;  ///< kOpen: not planned yet (nobody or someone holds it)
  std::string owner;           ///< who holds it, empty if nobody
  bool lapsed = false;         ///< held by another server whose lease has expired
  std::string result;          ///< encodePlanResult once done
};

/// An execution of a plan: running until DELETE ends it.
struct StoredExecution {
  std::string id;
  std::string plan;
  ExecutionState state = ExecutionState::kRunning;
};

/// A remainder offered to an execution: from execution time start_s (GP time start_gp_s) on.
struct StoredRemainder {
  int revision = 1;  ///< 1: the one offered at the start
  int batch = 0;     ///< the measurement batches folded in before it (0 at the start)
  double start_s = 0.0;
  double start_gp_s = 0.0;
  std::string trajectory;  ///< encodeTrajectory (samples from t = 0, their GP times kept)
  nlohmann::json report;   ///< what the answer said about it (clearance, update time, ...)
};

class Store {
 public:
  /// Opens `location` (`sqlite:PATH`, the file created if missing in a directory that exists;
  /// or a `postgresql://` URI) and creates or migrates its schema. `connections` bounds the
  /// PostgreSQL pool (SQLite has one). @throws StoreUnavailable when PostgreSQL cannot be
  /// reached, StoreError for anything else (another schema, a bad location).
  explicit Store(const std::string& location, int connections = 8, double lease_s = 10.0);

  /// True on PostgreSQL: other servers may share the data (their jobs are theirs while their
  /// leases hold). False on SQLite: this server is the only one (its data directory is locked).
  bool shared() const { return shared_; }
  double leaseSeconds() const { return lease_s_; }
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  /// Records a built-in robot the server serves (id and dof), once.
  void putRobot(const std::string& id, int dof);
  /// An uploaded robot (robot.source set), the meshes it brings (those stored are skipped), what
  /// mesh values they were imported from (`sources`: the SHA-256 of a value as sent -> its mesh)
  /// and its fit's job, in one transaction. @throws StoreConflict when the id is taken.
  void createRobot(const StoredRobot& robot, const std::vector<NewMesh>& meshes,
                   const std::vector<std::pair<std::string, std::string>>& sources,
                   const StoredJob& job);
  /// The stored mesh (hash, triangles) a mesh value of that SHA-256 was imported as, if any.
  std::optional<std::pair<std::string, std::size_t>> meshOfSource(const std::string& source);
  /// A new fit job for an uploaded robot (its fit and error cleared), in one transaction.
  void refitRobot(const std::string& id, const StoredJob& job);
  /// The fit's report (or error) and its job's final state, in one transaction; a job that is
  /// no longer the robot's latest only ends.
  void finishRobotFit(const std::string& id, const StoredJob& job, JobState state,
                      const nlohmann::json& fit, const nlohmann::json& error);
  std::optional<StoredRobot> robot(const std::string& id);
  /// The uploaded robots, by id.
  std::vector<StoredRobot> uploadedRobots();
  /// Deletes an uploaded robot (its meshes stay: they are shared by content). @throws
  /// StoreConflict naming a stored scene or plan that uses it.
  void deleteRobot(const std::string& id);

  /// Fails every job left queued or running (with its plan or assembly): the process that ran it
  /// is gone. `error` (API.md's error object) becomes each job's error and each result's
  /// {"status": "failed", "error"}. Returns the jobs it failed.
  std::vector<StoredJob> failInterruptedJobs(const nlohmann::json& error);

  /// Whether mesh `hash` is stored.
  bool hasMesh(const std::string& hash);
  /// The encoded mesh. @throws StoreError when absent.
  std::string mesh(const std::string& hash);

  /// Writes a revision (the first of a new scene when revision == 1) with its objects, and the
  /// meshes it brings (those already stored are skipped). @throws StoreConflict when the scene's
  /// latest revision is not revision - 1 (or the scene exists, for revision 1).
  void putSceneRevision(const SceneRevision& revision, const std::vector<NewMesh>& meshes);
  /// Revision `revision` of scene `id` (0: the latest), or nothing.
  std::optional<SceneRevision> sceneRevision(const std::string& id, int revision);
  std::vector<SceneListing> scenes();

  /// A new plan (status queued) and its job, in one transaction.
  void createPlan(const StoredPlan& plan, const StoredJob& job);
  /// A new assembly (status queued) and its job, in one transaction.
  void createAssembly(const StoredAssembly& assembly, const StoredJob& job);
  /// The job and its plan or assembly become running. @throws StoreFenced.
  void startJob(const StoredJob& job);
  /// The plan's result and its job's final state (`plan.status`), in one transaction.
  /// @throws StoreFenced (nothing written) when the job was claimed since or has finished.
  void finishPlan(const StoredPlan& plan, const StoredJob& job, const nlohmann::json& error);
  /// The assembly's result, the plans of its maneuvers, and its job's final state, in one
  /// transaction.
  void finishAssembly(const StoredAssembly& assembly, const std::vector<StoredPlan>& plans,
                      const StoredJob& job, const nlohmann::json& error);

  /// A new execution with the remainder offered at its start, in one transaction.
  void createExecution(const StoredExecution& execution, const StoredRemainder& first);
  /// Measurement batch `batch` (1, 2, ...; the measurements as accepted) and, when the update
  /// offered one, its remainder, in one transaction.
  void addMeasurements(const std::string& execution, int batch, const nlohmann::json& measurements,
                       const std::optional<StoredRemainder>& remainder);
  void endExecution(const std::string& id);
  std::optional<StoredExecution> execution(const std::string& id);
  /// The execution's state and how many batches it has (a cheap check of a copy held in memory).
  std::optional<std::pair<ExecutionState, int>> executionProgress(const std::string& id);
  /// The execution's measurement batches in order (batch 1 first).
  std::vector<nlohmann::json> measurementBatches(const std::string& execution);
  /// The latest remainder offered to the execution.
  std::optional<StoredRemainder> latestRemainder(const std::string& execution);

  std::optional<StoredPlan> plan(const std::string& id);  ///< its latest revision
  std::optional<StoredAssembly> assembly(const std::string& id);
  std::optional<StoredJob> job(const std::string& id);

  /// Claims the oldest job nobody holds (queued without an owner, or queued or running with a
  /// lease that has expired: its server died), or job `id` if it is such a job, for `owner`:
  /// its fence and attempts go up by one and its lease runs from now. Concurrent claims take
  /// different jobs (PostgreSQL: FOR UPDATE SKIP LOCKED). Returns the claimed job, or nothing.
  std::optional<StoredJob> claimJob(const std::string& owner, const std::string& id = "");
  /// Extends the leases of the jobs `owner` runs (`held`: id and fence of each; its other jobs'
  /// leases lapse) and says which of them were cancelled from elsewhere or are no longer its
  /// (claimed by another server, or finished).
  LeaseRenewal renewLeases(const std::string& owner,
                           const std::vector<std::pair<std::string, long long>>& held);
  /// The progress the job's owner reports ({"stage", "fraction"}); a stale fence is ignored.
  void setJobProgress(const StoredJob& job, const nlohmann::json& progress);
  /// Marks an unfinished job as asked to stop (its owner stops it at its next heartbeat).
  /// Returns the job as it is now, or nothing for an unknown id.
  std::optional<StoredJob> requestCancel(const std::string& id);
  /// Gives a held job back (a clean stop): nobody holds it, its fence goes up (so the releasing
  /// server's own late writes are refused) and the claim is not counted as an attempt.
  void releaseJob(const StoredJob& job);
  /// An assembly's maneuvers shared between servers (table assembly_maneuvers, one row per
  /// maneuver the assembly's owner offers; its rows go when the assembly is finished).
  /// Maneuver `index` of `assembly` starts at `start` and, if planned, ends at `goal` (each
  /// encodeVector; empty: none); `owner` set: it is that server's (planned there), else anyone
  /// may claim it. An offer again (the assembly run again by another server) replaces the row,
  /// its fence up.
  void offerManeuver(const std::string& assembly, std::size_t index, const std::string& start,
                     const std::string& goal, const std::string& owner);
  /// The owner takes an offered maneuver nobody claimed yet: true if it did.
  bool takeManeuver(const std::string& assembly, std::size_t index, const std::string& owner);
  /// The owner takes back a maneuver that failed elsewhere or whose holder's lease expired.
  bool reclaimManeuver(const std::string& assembly, std::size_t index, const std::string& owner);
  /// Claims the first offered maneuver nobody holds for `owner` (leased as claimJob's).
  std::optional<ClaimedManeuver> claimManeuver(const std::string& owner);
  /// The starts of maneuvers 0..count-1 (encodeVector each). @throws StoreError when one is
  /// missing.
  std::vector<std::string> maneuverStarts(const std::string& assembly, std::size_t count);
  /// A claimed maneuver's result (encodePlanResult), or its failure (empty result: the owner
  /// plans it). @throws StoreFenced when the claim is no longer `owner`'s.
  void finishManeuver(const ClaimedManeuver& claim, const std::string& owner,
                      const std::string& result);
  std::optional<OfferedManeuver> offeredManeuver(const std::string& assembly, std::size_t index);
  /// Extends the leases of the maneuvers `owner` plans; returns those no longer its own.
  std::vector<ClaimedManeuver> renewManeuvers(const std::string& owner,
                                              const std::vector<ClaimedManeuver>& held);

  /// Unfinished jobs: {queued, running}.
  std::pair<int, int> openJobs();

 private:
  class Lease;
  std::unique_ptr<sql::Connection> take();
  void give(std::unique_ptr<sql::Connection> connection);

  std::string location_;
  int capacity_;
  bool shared_;
  double lease_s_;
  int open_ = 0;
  std::mutex pool_mutex_;
  std::condition_variable pool_free_;
  std::vector<std::unique_ptr<sql::Connection>> idle_;
};

}  // namespace cast::server
