#include "plan_service.hpp"

#include "cast/api/json_parse.hpp"
#include "cast/api/timber_assembly.hpp"
#include "cast/robot/builtin_robots.hpp"

#include "blobs.hpp"
#include "cast/api/assembly_json.hpp"
#include "cast/api/execution_json.hpp"
#include "cast/api/frame_json.hpp"
#include "cast/api/plan_json.hpp"
#include "cast/api/robot_json.hpp"
#include "cast/api/trajectory_formats.hpp"
#include "ids.hpp"
#include "memory.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include <charconv>
#include <functional>
#include <iostream>
#include <sstream>

namespace cast::server {

namespace {

using api::ApiError;
using api::ErrorCode;
using json = nlohmann::json;

json errorJson(ErrorCode code, const std::string& message, const char* source) {
  return errorBody(code, message, source).at("error");
}

// The plan's state from the planner's status.
JobState planState(const planning::PlanResult& result) {
  if (result.status == planning::PlanStatus::kSucceeded) return JobState::kSucceeded;
  if (result.status == planning::PlanStatus::kPreempted) return JobState::kCancelled;
  return JobState::kFailed;
}

// The stored result of a plan or assembly that ended without one: {"status", "error"}.
json endedResult(JobState state, const json& error) {
  return {{"status", toString(state)}, {"error", error}};
}

// The stored result: the answer without its trajectory (kept as a blob), with "status" the
// plan's state.
json storedResult(const robot::RobotModel& model, const planning::PlanResult& result) {
  json body = api::planResultJson(model, result);
  body.erase("trajectory");
  body["status"] = toString(planState(result));
  return body;
}

double planningTime(const json& result) {
  if (result.is_object() && result.contains("timing_ms") && result.at("timing_ms").is_object() &&
      result.at("timing_ms").contains("total")) {
    return result.at("timing_ms").at("total").get<double>() / 1000.0;
  }
  return 0.0;
}

// A place in the worker pool, given back unless a task was submitted on it.
class Reservation {
 public:
  explicit Reservation(WorkerPool& pool) : pool_(pool), held_(pool.tryReserve()) {}
  ~Reservation() {
    if (held_) pool_.release();
  }
  Reservation(const Reservation&) = delete;
  Reservation& operator=(const Reservation&) = delete;
  bool held() const { return held_; }
  /// The caller submits a task on it next.
  void use() { held_ = false; }

 private:
  WorkerPool& pool_;
  bool held_;
};

std::vector<std::string> objectIds(const planning::Workspace& workspace) {
  std::vector<std::string> ids;
  for (const auto& [id, object] : workspace.objects()) ids.push_back(id);
  return ids;
}

// The size of the pieces a large answer is written in.
constexpr std::size_t kAnswerPieceBytes = std::size_t{1} << 16;

// An answer whose body is written as it is made (Reply::write), in bounded memory.
Reply streamedReply(int status, api::StreamedJson value) {
  Reply reply;
  reply.status = status;
  auto shared = std::make_shared<const api::StreamedJson>(std::move(value));
  reply.write = [shared](const Reply::Sink& sink) {
    return shared->write(sink, kAnswerPieceBytes);
  };
  return reply;
}

// A plan's motion scene: the workspace with the objects the request carries picked up (a copy
// when there are any), and the groups its goal moves.
struct PlanScene {
  std::shared_ptr<const planning::Workspace> workspace;
  planning::MotionScene motion;
  std::vector<planning::CarriedObject> carried;
};
PlanScene planScene(std::shared_ptr<const planning::Workspace> workspace,
                    const api::PlanRequest& request) {
  std::vector<planning::CarriedObject> carried;
  if (!request.attached.empty()) {
    auto copy = std::make_shared<planning::Workspace>(*workspace);
    for (const api::AttachRequest& a : request.attached) {
      carried.push_back(copy->pick(a.object, a.link, request.start, a.X_LO));
    }
    workspace = std::move(copy);
  }
  std::vector<std::string> groups;
  for (const auto& [name, goal] : request.goal) groups.push_back(name);
  PlanScene out;
  out.motion = workspace->motionScene(carried, groups, {});
  out.workspace = std::move(workspace);
  out.carried = std::move(carried);
  return out;
}

// The stored plan `id` with its trajectory: 404 for an unknown plan; `*conflict` is set to the
// 409 answer (and nullopt returned) when the plan has no trajectory.
std::optional<StoredPlan> planWithTrajectory(Store& store, const std::string& id, Reply* conflict) {
  std::optional<StoredPlan> stored = store.plan(id);
  if (!stored) throw ApiError(ErrorCode::kNotFound, "", "unknown plan '" + id + "'");
  if (stored->trajectory.empty()) {
    *conflict = {409, errorBody(ErrorCode::kInvalidRequest,
                                "plan '" + id + "' is " + toString(stored->status) +
                                    " and has no trajectory",
                                kSourceRequest)};
    return std::nullopt;
  }
  return stored;
}

}  // namespace

PlanService::PlanService(Store& store, SceneService& scenes, RobotCatalog& catalog,
                         PlanLimits limits)
    : store_(store),
      scenes_(scenes),
      catalog_(catalog),
      limits_(limits),
      replica_(newId("r_")),
      maneuvers_(store, replica_, [this](const std::string& id) { return sharedAssembly(id); }),
      pool_(limits.workers, limits.max_queue) {}

PlanService::~PlanService() {
  stopCoordinator();
  cancelAll();
}

void PlanService::stopCoordinator() {
  {
    const std::lock_guard lock(coordinator_mutex_);
    stopping_ = true;
  }
  coordinator_wake_.notify_all();
  if (coordinator_.joinable()) coordinator_.join();
}

void PlanService::setRobotFit(std::function<RobotFit(const std::string& robot)> make) {
  robot_fit_ = std::move(make);
}

void PlanService::start() {
  coordinator_ = std::thread([this] { coordinate(); });
}

// A job created by this server is held by it from the start: its first claim.
StoredJob PlanService::ownJob(StoredJob job) const {
  job.owner = replica_;
  job.fence = 1;
  return job;
}

std::shared_ptr<Job> PlanService::queue(const StoredJob& stored,
                                        std::function<void(const std::shared_ptr<Job>&)> run) {
  auto job = std::make_shared<Job>(stored);
  {
    const std::lock_guard lock(mutex_);
    live_[stored.id] = job;
  }
  pool_.submit([this, job, run = std::move(run)] {
    if (!job->start()) {
      forget(job->id());  // cancelled while queued; cancel() recorded it
      return;
    }
    run(job);
  });
  return job;
}

void PlanService::forget(const std::string& id) {
  const std::lock_guard lock(mutex_);
  live_.erase(id);
}

void PlanService::countFinished(JobState state) {
  const std::lock_guard lock(mutex_);
  ++finished_[toString(state)];
}

std::shared_ptr<Job> PlanService::liveJob(const std::string& id) {
  const std::lock_guard lock(mutex_);
  const auto it = live_.find(id);
  return it == live_.end() ? nullptr : it->second;
}

bool PlanService::full() {
  Reservation probe(pool_);
  if (!probe.held()) return true;
  // On a shared store --max-queue bounds the jobs waiting for a worker on every server.
  return store_.shared() && store_.openJobs().first >= limits_.max_queue;
}

Reply PlanService::overloaded() {
  Reply reply{429, errorBody(ErrorCode::kOverloaded,
                             "the planning queue is full (" +
                                 std::to_string(limits_.workers + limits_.max_queue) +
                                 " plans accepted and not finished); retry later",
                             kSourceServer)};
  reply.headers.emplace_back("Retry-After", std::to_string(pool_.retryAfterSeconds()));
  return reply;
}

// A plan request decoded on the HTTP thread, and what its worker needs to plan it.
struct PlanService::PlanTask {
  StoredPlan plan;
  StoredJob job;
  std::shared_ptr<const planning::Workspace> workspace;
  std::shared_ptr<const robot::RobotModel> model;
  api::PlanRequest request;
  std::string capped;  // a warning when the server's limit replaced the request's
};

PlanService::PlanTask PlanService::decodePlan(const json& body, const StoredPlan* stored) {
  PlanTask task;
  const api::SceneReference reference = api::sceneReferenceFromJson(body, scenes_.decoding());
  std::string robot;
  if (reference.inline_scene) {
    robot = reference.inline_scene->robotId();
    task.workspace =
        scenes_.build(*reference.inline_scene,
                      stored ? SceneService::WhenBusy::kWait : SceneService::WhenBusy::kRefuse);
  } else {
    SceneService::Resolved resolved =
        scenes_.workspace(reference.id, stored ? stored->scene_revision : reference.revision);
    task.workspace = std::move(resolved.workspace);
    robot = resolved.robot;
    task.plan.scene = reference.id;
    task.plan.scene_revision = resolved.revision;
  }
  task.model = catalog_.model(robot);
  task.request = api::planRequestFromJson(body, *task.model, objectIds(*task.workspace));
  if (task.request.options.require_cable && !task.workspace->cables()) {
    throw ApiError(ErrorCode::kInvalidRequest, "/options/cable",
                   "robot '" + robot +
                       "' has no cable models, so its cables cannot be kept "
                       "clear; omit cable or set it to false");
  }
  if (task.request.options.time_limit_s > limits_.max_time_limit_s) {
    std::ostringstream text;
    text << "options.time_limit_s " << task.request.options.time_limit_s
         << " s is above this server's " << limits_.max_time_limit_s
         << " s (--max-plan-s): planned with " << limits_.max_time_limit_s << " s";
    task.capped = text.str();
    task.request.options.time_limit_s = limits_.max_time_limit_s;
  }
  task.plan.id = stored ? stored->id : newId("p_");
  task.plan.revision = stored ? stored->revision : 1;
  task.plan.robot = robot;
  task.plan.status = JobState::kQueued;
  task.plan.request = body;
  task.job = ownJob({newId("j_"), JobKind::kPlan, task.plan.id, JobState::kQueued, nullptr});
  return task;
}

Reply PlanService::submitPlan(const json& body) {
  if (!body.is_object()) throw ApiError(ErrorCode::kInvalidRequest, "", "expected a JSON object");
  // Room in the queue first: a full server refuses before decoding meshes or building fields.
  if (full()) return overloaded();
  Reservation reservation(pool_);
  if (!reservation.held()) return overloaded();
  auto task = std::make_shared<PlanTask>(decodePlan(body));
  store_.createPlan(task->plan, task->job);
  reservation.use();
  std::shared_ptr<Job> job =
      queue(task->job, [this, task](const std::shared_ptr<Job>& live) { runPlan(live, *task); });

  if (task->request.async) return {202, {{"job", task->job.id}, {"plan", task->plan.id}}};
  JobView view = job->view();
  while (!view.finished()) view = job->waitForChange(view.version, std::chrono::seconds(5));
  Reply reply = this->plan(task->plan.id);
  if (view.state != JobState::kSucceeded) reply.status = 422;
  return reply;
}

void PlanService::runPlan(const std::shared_ptr<Job>& job, PlanTask& task) {
  StoredPlan& plan = task.plan;
  const api::PlanRequest& request = task.request;
  json error = nullptr;
  try {
    store_.startJob(task.job);
    planning::PlanOptions options = request.options;
    options.termination |= Termination::onCancel(*job->cancelFlag());
    options.progress = [&job](const std::string& stage, double fraction) {
      job->setProgress(stage, fraction);
    };
    const PlanScene scene = planScene(task.workspace, request);
    const planning::PlanResult result =
        planning::planMotion(scene.motion, request.start, request.goal, options);
    plan.status = planState(result);
    plan.result = storedResult(*task.model, result);
    if (!task.capped.empty()) plan.result["warnings"].push_back(task.capped);
    if (result.status == planning::PlanStatus::kSucceeded) {
      plan.trajectory = encodeTrajectory(result.trajectory);
      plan.optimized = api::optimizedJson(result.optimized);
    } else {
      error = plan.result.at("error");
    }
  } catch (const StoreError& e) {
    std::cerr << "cast-server: plan " << plan.id << ": " << e.what() << "\n";
    plan.status = JobState::kFailed;
    error = storeFailure(e);
    plan.result = endedResult(JobState::kFailed, error);
    plan.trajectory.clear();
  } catch (const std::exception& e) {
    std::cerr << "cast-server: plan " << plan.id << ": " << e.what() << "\n";
    plan.status = JobState::kFailed;
    error = errorJson(ErrorCode::kInternalError, "internal error while planning", kSourceServer);
    plan.result = endedResult(JobState::kFailed, error);
    plan.trajectory.clear();
  }
  settle(*job, "plan " + plan.id, plan.status, error,
         [&] { store_.finishPlan(plan, task.job, error); });
  if (plan.trajectory.size() >= kLargeWorkBytes) {
    plan.trajectory = std::string();  // what it was planned and stored with goes back
    releaseFreedMemory();
  }
}

void PlanService::settle(Job& job, const std::string& what, JobState state, json error,
                         const std::function<void()>& write) {
  try {
    write();
  } catch (const StoreFenced& e) {
    // Another server claimed it (this one's lease expired): its result is that server's.
    std::cerr << "cast-server: " << what << ": result not stored: " << e.what() << "\n";
    job.finish(JobState::kFailed, errorJson(ErrorCode::kInternalError,
                                            "another server holds this job now", kSourceServer));
    forget(job.id());
    return;
  } catch (const std::exception& e) {
    if (store_.shared() && dynamic_cast<const StoreUnavailable*>(&e) != nullptr) {
      // The database is away for now: the job's lease lapses, and a server claims and runs it
      // again.
      std::cerr << "cast-server: " << what << ": result not stored: " << e.what()
                << " (it runs again once its lease has expired)\n";
      job.finish(JobState::kFailed, storeFailure(e));
      forget(job.id());
      return;
    }
    std::cerr << "cast-server: storing " << what << ": " << e.what() << "\n";
    state = JobState::kFailed;
    error = storeFailure(e);
    try {
      storeEnded(job.stored(), state, error);  // a small record of the failure, if it fits
    } catch (const StoreFenced&) {
      // another server holds it now
    } catch (const std::exception&) {
      // Not even that fits (the disk is full): the job stays here, failed, and the coordinator
      // stores its end once there is room.
      countFinished(state);
      job.finish(state, std::move(error));
      const std::lock_guard lock(mutex_);
      stranded_.insert(job.id());
      return;
    }
  }
  countFinished(state);
  job.finish(state, std::move(error));
  forget(job.id());
}

json PlanService::storeFailure(const std::exception& e) {
  if (dynamic_cast<const StoreFull*>(&e) != nullptr) {
    return errorJson(ErrorCode::kInternalError,
                     "the server's disk is full: this job's result could not be stored; free "
                     "space in the data directory and submit it again",
                     kSourceServer);
  }
  if (dynamic_cast<const StoreUnavailable*>(&e) != nullptr) {
    return errorJson(ErrorCode::kInternalError,
                     "the database could not be reached: this job's result could not be stored; "
                     "submit it again",
                     kSourceServer);
  }
  return errorJson(ErrorCode::kInternalError, "the result could not be stored", kSourceServer);
}

void PlanService::settleStranded() {
  std::vector<std::shared_ptr<Job>> jobs;
  {
    const std::lock_guard lock(mutex_);
    for (const std::string& id : stranded_) {
      const auto it = live_.find(id);
      if (it != live_.end()) jobs.push_back(it->second);
    }
  }
  for (const auto& job : jobs) {
    const JobView view = job->view();
    try {
      storeEnded(job->stored(), view.state, view.error);
    } catch (const StoreFenced&) {
      // another server holds it now
    } catch (const std::exception&) {
      return;  // still no room: the next round tries again
    }
    std::cerr << "cast-server: job " << view.id << " stored as " << toString(view.state) << "\n";
    const std::lock_guard lock(mutex_);
    stranded_.erase(view.id);
    live_.erase(view.id);
  }
}

Reply PlanService::plan(const std::string& id) {
  const std::optional<StoredPlan> stored = store_.plan(id);
  if (!stored) throw ApiError(ErrorCode::kNotFound, "", "unknown plan '" + id + "'");
  json body = stored->result.is_object() ? stored->result : json::object();
  body["id"] = stored->id;
  body["robot"] = stored->robot;
  body["revision"] = stored->revision;
  body["status"] = toString(stored->status);
  body["scene"] = stored->scene.empty()
                      ? json(nullptr)
                      : json{{"id", stored->scene}, {"revision", stored->scene_revision}};
  if (stored->trajectory.empty()) return {200, body};
  const auto model = catalog_.model(stored->robot);
  auto trajectory =
      std::make_shared<const planning::TimedTrajectory>(decodeTrajectory(stored->trajectory));
  return streamedReply(200, api::compasFabTrajectoryStream(*model, std::move(trajectory),
                                                           planningTime(stored->result))
                                .within(std::move(body), "/trajectory"));
}

Reply PlanService::trajectory(const std::string& id, const std::optional<std::string>& format,
                              const std::optional<std::string>& rate_hz,
                              const TrajectoryWindow& window) {
  const api::TrajectoryFormat kind =
      api::trajectoryFormatFromString(format.value_or("compas_fab"), "/query/format");
  Reply conflict;
  const std::optional<StoredPlan> stored = planWithTrajectory(store_, id, &conflict);
  if (!stored) return conflict;
  const auto model = catalog_.model(stored->robot);
  planning::TimedTrajectory trajectory = decodeTrajectory(stored->trajectory);
  const double planning_time = planningTime(stored->result);
  if (window.from_s || window.to_s) {
    trajectory = api::trajectoryWindow(
        trajectory, window.from_s ? queryNumber(*window.from_s, "from_s") : trajectory.samples[0].t,
        window.to_s ? queryNumber(*window.to_s, "to_s") : trajectory.samples.back().t);
  }
  if (rate_hz) trajectory = api::resampleTrajectory(trajectory, queryNumber(*rate_hz, "rate_hz"));
  auto samples = std::make_shared<const planning::TimedTrajectory>(std::move(trajectory));
  switch (kind) {
    case api::TrajectoryFormat::kCompasFab:
      return streamedReply(200, api::compasFabTrajectoryStream(*model, samples, planning_time));
    case api::TrajectoryFormat::kCompasFab028:
      return streamedReply(200, api::compasFab028TrajectoryStream(*model, samples, planning_time));
    case api::TrajectoryFormat::kRrc:
      return streamedReply(200, api::rrcTrajectoryStream(model, samples));
    case api::TrajectoryFormat::kCsv: {
      Reply reply;
      reply.content_type = "text/csv";
      reply.write = [model, samples](const Reply::Sink& sink) {
        return api::writeCsvTrajectory(*model, *samples, sink, kAnswerPieceBytes);
      };
      return reply;
    }
  }
  throw std::logic_error("unhandled trajectory format");
}

Reply PlanService::poses(const std::string& id, const std::optional<std::string>& times,
                         const std::optional<std::string>& links) {
  Reply conflict;
  const std::optional<StoredPlan> stored = planWithTrajectory(store_, id, &conflict);
  if (!stored) return conflict;
  const auto model = catalog_.model(stored->robot);
  std::vector<int> selected;
  if (links) {
    std::stringstream list(*links);
    for (std::string name; std::getline(list, name, ',');) {
      const std::optional<int> link = model->findLink(name);
      if (!link) {
        throw ApiError(ErrorCode::kInvalidRequest, "/query/links",
                       "unknown link '" + name.substr(0, 64) + "' of " + stored->robot);
      }
      selected.push_back(*link);
    }
  }
  return {200, api::trajectoryPosesJson(*model, decodeTrajectory(stored->trajectory),
                                        times.value_or(""), selected)};
}

namespace {

// A plan of an assembly's maneuver (its request names the assembly).
bool isManeuver(const StoredPlan& stored) {
  return stored.request.contains("assembly");
}

}  // namespace

// The motion scene a plan was made in, with the objects it carries, and its plan options: for a
// plan of POST /v1/plans rebuilt from its stored request and scene revision (or inline scene),
// for a maneuver of an assembly replayed from the stored assembly (replayedManeuver).
struct PlanService::RebuiltPlan {
  std::shared_ptr<const robot::RobotModel> model;
  planning::PlanOptions options;
  PlanScene scene;
};

PlanService::RebuiltPlan PlanService::rebuildPlan(const StoredPlan& stored) {
  RebuiltPlan out;
  out.model = catalog_.model(stored.robot);
  if (isManeuver(stored)) {
    replayedManeuver(stored, out);
    return out;
  }
  const api::SceneReference reference =
      api::sceneReferenceFromJson(stored.request, scenes_.decoding());
  std::shared_ptr<const planning::Workspace> workspace =
      reference.inline_scene ? scenes_.build(*reference.inline_scene, SceneService::WhenBusy::kWait)
                             : scenes_.workspace(stored.scene, stored.scene_revision).workspace;
  const api::PlanRequest request =
      api::planRequestFromJson(stored.request, *out.model, objectIds(*workspace));
  out.options = request.options;
  out.scene = planScene(workspace, request);
  return out;
}

Reply PlanService::scene(const std::string& id) {
  Reply conflict;
  const std::optional<StoredPlan> stored = planWithTrajectory(store_, id, &conflict);
  if (!stored) return conflict;
  const RebuiltPlan rebuilt = rebuildPlan(*stored);
  json objects = json::array();
  for (const auto& [object_id, object] : rebuilt.scene.workspace->objects()) {
    json entry = api::drawingMeshJson(object.mesh_W);
    entry["id"] = object_id;
    objects.push_back(std::move(entry));
  }
  json carried = json::array();
  for (const planning::CarriedObject& c : rebuilt.scene.carried) {
    json entry = api::drawingMeshJson(c.mesh_O);
    entry["id"] = c.object;
    entry["link"] = rebuilt.model->links()[c.link].name;
    entry["X_LO"] = api::matrixJson(c.X_LO);
    carried.push_back(std::move(entry));
  }
  return {200,
          {{"robot", stored->robot},
           {"scene", stored->scene.empty()
                         ? json(nullptr)
                         : json{{"id", stored->scene}, {"revision", stored->scene_revision}}},
           {"objects", std::move(objects)},
           {"carried", std::move(carried)}}};
}

namespace {

json pointJson(const Eigen::Vector3d& p) {
  if (!p.allFinite()) return nullptr;
  return {p.x(), p.y(), p.z()};
}

json closestPairJson(const planning::ClosestPair& pair) {
  return {{"distance_m", pair.distance_m},
          {"link", pair.link.empty() ? json(nullptr) : json(pair.link)},
          {"other", pair.other.empty() ? json(nullptr) : json(pair.other)},
          {"p_link", pointJson(pair.p_W_link)},
          {"p_other", pointJson(pair.p_W_other)}};
}

// As closestPairJson, `link` the cable, with its branch (1-based; null for an enveloped cable or
// no pair); the whole entry null when the plan checks no cable.
json cablePairJson(const planning::ClosestPair& pair) {
  if (!std::isfinite(pair.distance_m)) return nullptr;
  json out = closestPairJson(pair);
  out["branch"] = pair.branch > 0 ? json(pair.branch) : json(nullptr);
  return out;
}

}  // namespace

Reply PlanService::clearance(const std::string& id, const std::optional<std::string>& times) {
  Reply conflict;
  const std::optional<StoredPlan> stored = planWithTrajectory(store_, id, &conflict);
  if (!stored) return conflict;
  const planning::TimedTrajectory trajectory = decodeTrajectory(stored->trajectory);
  const std::vector<double> at =
      api::trajectoryTimes(trajectory, times.value_or(""), kMaxClearanceTimes);
  const RebuiltPlan rebuilt = rebuildPlan(*stored);
  std::vector<Eigen::VectorXd> configurations;
  for (const double t : at) configurations.push_back(api::trajectorySampleAt(trajectory, t).q);
  const planning::MotionScene& motion = rebuilt.scene.motion;
  const std::vector<planning::ConfigurationClearance> clearances =
      motion.certifier->clearances(*motion.robot, motion.certify, trajectory, configurations);
  json entries = json::array();
  for (std::size_t k = 0; k < at.size(); ++k) {
    entries.push_back({{"t", at[k]},
                       {"obstacle", closestPairJson(clearances[k].obstacle)},
                       {"self", closestPairJson(clearances[k].self)},
                       {"arm", closestPairJson(clearances[k].arm)},
                       {"cable", cablePairJson(clearances[k].cable)}});
  }
  return {200, {{"clearance", std::move(entries)}, {"report_limit_m", 0.5}}};
}

std::optional<PlanService::ExecutionBasis> PlanService::executionBasis(const std::string& id,
                                                                       Reply* conflict) {
  Reply no_trajectory;
  const std::optional<StoredPlan> stored = planWithTrajectory(store_, id, &no_trajectory);
  if (!stored) {
    *conflict = no_trajectory;
    return std::nullopt;
  }
  if (stored->optimized.is_null()) {
    *conflict = {409, errorBody(ErrorCode::kInvalidRequest,
                                "plan '" + id +
                                    "' cannot be executed with measurements: it keeps no "
                                    "optimized states (a scripted move, or a plan stored by an "
                                    "older server version)",
                                kSourceRequest)};
    return std::nullopt;
  }
  RebuiltPlan rebuilt = rebuildPlan(*stored);
  ExecutionBasis basis;
  basis.model = rebuilt.model;
  basis.scene = std::move(rebuilt.scene.motion);
  basis.workspace = std::move(rebuilt.scene.workspace);
  const planning::PlanOptions& options = rebuilt.options;
  const planning::PlanResult::Optimized optimized =
      api::optimizedFromJson(stored->optimized, basis.model->dof());
  basis.problem.robot = basis.scene.robot;
  basis.problem.field = basis.scene.field;
  basis.problem.start = optimized.states.front().head(basis.model->dof());
  basis.problem.goal = optimized.states.back().head(basis.model->dof());
  basis.problem.fixed_joints = optimized.fixed_joints;
  basis.problem.cables = basis.scene.cables;
  basis.gpmp = options.gpmp;
  basis.gpmp.sigmas = optimized.sigmas;
  basis.timing = options.timing;
  basis.states = optimized.states;
  return basis;
}

void PlanService::replayedManeuver(const StoredPlan& plan, RebuiltPlan& out) {
  const std::string assembly_id = plan.request.at("assembly").get<std::string>();
  const std::size_t index = plan.request.at("maneuver").get<std::size_t>();
  const std::optional<StoredAssembly> assembly = store_.assembly(assembly_id);
  if (!assembly || !assembly->result.contains("maneuvers")) {
    throw std::runtime_error("plan '" + plan.id + "': its assembly '" + assembly_id +
                             "' is missing or has no result");
  }
  // Where each maneuver up to this one started: the first sample of its stored trajectory.
  const json& maneuvers = assembly->result.at("maneuvers");
  std::vector<Eigen::VectorXd> starts;
  for (std::size_t k = 0; k <= index; ++k) {
    const std::string id = k < maneuvers.size() ? maneuvers[k].value("plan", "") : "";
    const std::optional<StoredPlan> earlier = id.empty() ? std::nullopt : store_.plan(id);
    if (!earlier || earlier->trajectory.empty()) {
      throw std::runtime_error("plan '" + plan.id + "': maneuver " + std::to_string(k) +
                               " of its assembly has no stored trajectory");
    }
    starts.push_back(decodeTrajectory(earlier->trajectory).samples.front().q);
  }
  api::Scene scene = api::assemblySceneFromJson(assembly->request, scenes_.decoding());
  std::vector<std::string> ids;
  for (const api::SceneObject& o : scene.objects) ids.push_back(o.id);
  const planning::AssemblyTask task = api::assemblyTaskFromJson(assembly->request, *out.model, ids);
  std::shared_ptr<planning::Workspace> workspace =
      scenes_.build(std::move(scene), SceneService::WhenBusy::kWait);
  planning::ReplayedManeuver replayed = planning::replayAssembly(*workspace, task, starts, index);
  out.scene.motion = std::move(replayed.motion);
  out.scene.carried = std::move(replayed.carried);
  out.scene.workspace = std::move(workspace);
  out.options = task.options;
}

// An assembly request decoded on the HTTP thread, and what its worker needs to run it.
struct PlanService::AssemblyRun {
  StoredAssembly assembly;
  StoredJob job;
  std::shared_ptr<api::Scene> scene;
  std::shared_ptr<planning::AssemblyTask> task;
  std::shared_ptr<const robot::RobotModel> model;
  std::string robot;
};

PlanService::AssemblyRun PlanService::decodeAssembly(const json& body,
                                                     const StoredAssembly* stored) {
  AssemblyRun run;
  run.scene = std::make_shared<api::Scene>(api::assemblySceneFromJson(body, scenes_.decoding()));
  run.robot = run.scene->robotId();
  try {
    run.model = catalog_.model(run.robot);
  } catch (const ApiError& e) {
    throw ApiError(e.code(), "/robot", e.detail());
  }
  std::vector<std::string> ids;
  for (const api::SceneObject& o : run.scene->objects) ids.push_back(o.id);
  auto task =
      std::make_shared<planning::AssemblyTask>(api::assemblyTaskFromJson(body, *run.model, ids));
  task->options.time_limit_s = std::min(task->options.time_limit_s, limits_.max_time_limit_s);
  run.task = std::move(task);
  run.assembly = {stored ? stored->id : newId("a_"), JobState::kQueued, body, nullptr};
  run.job = ownJob({newId("j_"), JobKind::kAssembly, run.assembly.id, JobState::kQueued, nullptr});
  return run;
}

Reply PlanService::submitRobotFit(const StoredRobot& robot, const std::vector<NewMesh>& meshes,
                                  const std::vector<std::pair<std::string, std::string>>& sources,
                                  bool refit, RobotFit fit) {
  if (full()) return overloaded();
  Reservation reservation(pool_);
  if (!reservation.held()) return overloaded();
  const StoredJob job =
      ownJob({newId("j_"), JobKind::kRobot, robot.id, JobState::kQueued, nullptr});
  if (refit) {
    store_.refitRobot(robot.id, job);
  } else {
    store_.createRobot(robot, meshes, sources, job);
  }
  reservation.use();
  queueRobotFit(job, std::move(fit));
  return {202, {{"job", job.id}}};
}

void PlanService::queueRobotFit(const StoredJob& job, RobotFit fit) {
  queue(job, [this, fit = std::move(fit)](const std::shared_ptr<Job>& live) {
    const StoredJob& held = live->stored();
    JobState state = JobState::kSucceeded;
    json report = nullptr;
    json error = nullptr;
    try {
      store_.startJob(held);
      report = fit(*live);
    } catch (const ApiError& e) {
      state = live->cancelRequested() ? JobState::kCancelled : JobState::kFailed;
      error = errorBody(e.code(), e.detail(), kSourceRequest, e.path()).at("error");
    } catch (const std::exception& e) {
      std::cerr << "cast-server: fitting robot " << held.target << ": " << e.what() << "\n";
      state = JobState::kFailed;
      error = errorJson(ErrorCode::kInternalError, "internal error while fitting the robot",
                        kSourceServer);
    }
    settle(*live, "robot " + held.target, state, error,
           [&] { store_.finishRobotFit(held.target, held, state, report, error); });
  });
}

Reply PlanService::submitAssembly(const json& body) {
  if (!body.is_object()) throw ApiError(ErrorCode::kInvalidRequest, "", "expected a JSON object");
  if (full()) return overloaded();
  Reservation reservation(pool_);
  if (!reservation.held()) return overloaded();
  auto run = std::make_shared<AssemblyRun>(decodeAssembly(body));
  store_.createAssembly(run->assembly, run->job);
  reservation.use();
  queue(run->job, [this, run](const std::shared_ptr<Job>& live) { runAssembly(live, *run); });
  return {202, {{"job", run->job.id}, {"assembly", run->assembly.id}}};
}

void PlanService::runAssembly(const std::shared_ptr<Job>& job, AssemblyRun& run) {
  StoredAssembly& assembly = run.assembly;
  json error = nullptr;
  std::vector<StoredPlan> plans;
  try {
    store_.startJob(run.job);
    job->setProgress("building the field", 0.0);
    std::shared_ptr<planning::Workspace> workspace =
        scenes_.build(std::move(*run.scene), SceneService::WhenBusy::kWait);
    const std::shared_ptr<planning::AssemblyTask>& task = run.task;
    task->options.termination |= Termination::onCancel(*job->cancelFlag());
    // Its maneuvers are planned on as many threads as the server has workers and, on a shared
    // store, by the other replicas' free workers too.
    const std::unique_ptr<planning::ManeuverShare> share =
        store_.shared() ? maneuvers_.share(assembly.id, job->cancelFlag()) : nullptr;
    assembly_threads_ += limits_.workers - 1;
    struct Done {
      std::atomic<int>& threads;
      int extra;
      ~Done() { threads -= extra; }
    } done{assembly_threads_, limits_.workers - 1};
    const planning::AssemblyResult result = planning::runAssembly(
        *workspace, *task,
        [&job](std::size_t planned, std::size_t total, const std::string& text) {
          job->setProgress(
              text, total == 0 ? 1.0 : static_cast<double>(planned) / static_cast<double>(total));
        },
        {}, limits_.workers, share.get());
    json out = api::assemblyResultJson(*run.model, *task, result);
    out["field_build_ms"] = workspace->fieldBuildMs();
    plans = maneuverPlans(run, result, out.at("maneuvers"));
    assembly.status = result.succeeded         ? JobState::kSucceeded
                      : job->cancelRequested() ? JobState::kCancelled
                                               : JobState::kFailed;
    assembly.result = std::move(out);
    if (!result.succeeded) {
      error = errorJson(job->cancelRequested() ? ErrorCode::kPreempted : ErrorCode::kPlanningFailed,
                        result.failure, "planner");
    }
  } catch (const ApiError& e) {
    assembly.status = JobState::kFailed;
    error = errorBody(e.code(), e.detail(), kSourceRequest, e.path()).at("error");
    assembly.result = endedResult(JobState::kFailed, error);
    plans.clear();
  } catch (const StoreError& e) {
    std::cerr << "cast-server: assembly " << assembly.id << ": " << e.what() << "\n";
    assembly.status = JobState::kFailed;
    error = storeFailure(e);
    assembly.result = endedResult(JobState::kFailed, error);
    plans.clear();
  } catch (const std::exception& e) {
    std::cerr << "cast-server: assembly " << assembly.id << ": " << e.what() << "\n";
    assembly.status = JobState::kFailed;
    error = errorJson(ErrorCode::kInternalError, "internal error while planning the assembly",
                      kSourceServer);
    assembly.result = endedResult(JobState::kFailed, error);
    plans.clear();
  }
  settle(*job, "assembly " + assembly.id, assembly.status, error,
         [&] { store_.finishAssembly(assembly, plans, run.job, error); });
}

SharedManeuvers::Assembly PlanService::sharedAssembly(const std::string& id) {
  const std::optional<StoredAssembly> stored = store_.assembly(id);
  if (!stored) throw std::runtime_error("assembly '" + id + "' is gone");
  AssemblyRun run = decodeAssembly(stored->request, &*stored);
  SharedManeuvers::Assembly out;
  out.model = run.model;
  out.task = run.task;
  out.workspace = scenes_.build(std::move(*run.scene), SceneService::WhenBusy::kWait);
  return out;
}

std::vector<StoredPlan> PlanService::maneuverPlans(const AssemblyRun& run,
                                                   const planning::AssemblyResult& result,
                                                   json& maneuvers) {
  std::vector<StoredPlan> plans;
  for (std::size_t i = 0; i < result.maneuvers.size() && i < maneuvers.size(); ++i) {
    const planning::PlanResult& p = result.maneuvers[i].plan;
    if (p.status != planning::PlanStatus::kSucceeded) continue;
    StoredPlan plan;
    plan.id = newId("p_");
    plan.robot = run.robot;
    plan.status = JobState::kSucceeded;
    plan.request = {{"assembly", run.assembly.id}, {"maneuver", i}};
    plan.result = storedResult(*run.model, p);
    plan.trajectory = encodeTrajectory(p.trajectory);
    if (!result.maneuvers[i].scripted) plan.optimized = api::optimizedJson(p.optimized);
    maneuvers[i]["plan"] = plan.id;
    plans.push_back(std::move(plan));
  }
  return plans;
}

Reply PlanService::timberAssembly(const json& body) {
  if (!body.is_object()) throw ApiError(ErrorCode::kInvalidRequest, "", "expected a JSON object");
  api::rejectUnknownFields(body, "", {"model", "units", "robot", "cell"});
  if (!body.contains("model"))
    throw ApiError(ErrorCode::kInvalidRequest, "/model",
                   "is required (a compas_timber TimberModel)");
  const std::string units = body.value("units", json("mm")).is_string()
                                ? body.value("units", std::string("mm"))
                                : std::string();
  if (units != "mm" && units != "m") {
    throw ApiError(ErrorCode::kInvalidRequest, "/units",
                   "expected \"mm\" (compas_timber's) or \"m\"");
  }
  std::string robot_id(robot::kDefaultRobot);
  if (body.contains("robot")) {
    if (!body.at("robot").is_string())
      throw ApiError(ErrorCode::kInvalidRequest, "/robot", "expected a robot id");
    robot_id = body.at("robot").get<std::string>();
  }
  const std::shared_ptr<const robot::RobotModel> model = catalog_.model(robot_id);
  const api::TimberModel timber =
      api::timberModelFromJson(body.at("model"), units == "mm" ? 0.001 : 1.0, "/model");
  const api::TimberCell cell =
      api::timberCellFromJson(body.contains("cell") ? body.at("cell") : json(), "/cell");
  const api::TimberAssembly built = api::timberAssembly(timber, *model, robot_id, cell, "/cell");
  std::size_t maneuvers = 0;
  for (const json& step : built.assembly.at("steps")) maneuvers += step.at("maneuvers").size();
  return {200,
          {{"assembly", built.assembly},
           {"beams", built.order},
           {"nails", built.nails},
           {"maneuvers", maneuvers},
           {"warnings", built.warnings}}};
}

Reply PlanService::assembly(const std::string& id) {
  const std::optional<StoredAssembly> stored = store_.assembly(id);
  if (!stored) throw ApiError(ErrorCode::kNotFound, "", "unknown assembly '" + id + "'");
  json body = {{"id", stored->id}, {"state", toString(stored->status)}};
  if (!stored->result.is_null()) body["result"] = stored->result;
  return {200, body};
}

JobView PlanService::storedJob(const std::string& id) {
  const std::optional<StoredJob> stored = store_.job(id);
  if (!stored) throw ApiError(ErrorCode::kNotFound, "", "unknown job '" + id + "'");
  JobView view;
  view.id = stored->id;
  view.kind = stored->kind;
  view.target = stored->target;
  view.state = stored->state;
  view.stage = view.finished() ? "done" : toString(stored->state);
  view.fraction = stored->state == JobState::kSucceeded ? 1.0 : 0.0;
  if (!view.finished() && stored->progress.is_object()) {  // as its server last wrote it
    view.stage = stored->progress.value("stage", view.stage);
    view.fraction = stored->progress.value("fraction", 0.0);
  }
  view.cancel_requested = stored->cancel_requested;
  view.error = stored->error;
  return view;
}

Reply PlanService::job(const std::string& id) {
  if (const auto live = liveJob(id)) return {200, live->view().toJson()};
  return {200, storedJob(id).toJson()};
}

Reply PlanService::cancel(const std::string& id) {
  const auto live = liveJob(id);
  if (!live) return cancelElsewhere(id);
  if (cancelLive(*live) == Job::CancelOutcome::kFinished) {
    return {409, errorBody(
                     ErrorCode::kInvalidRequest,
                     "job '" + id + "' has already finished (" + toString(live->view().state) + ")",
                     kSourceRequest)};
  }
  return {200, live->view().toJson()};
}

// A job this server does not run: asked to stop through the store (its server stops it at its
// next heartbeat); one nobody holds is claimed here and ended at once.
Reply PlanService::cancelElsewhere(const std::string& id) {
  const std::optional<StoredJob> stored = store_.requestCancel(id);
  if (!stored) throw ApiError(ErrorCode::kNotFound, "", "unknown job '" + id + "'");
  if (isFinished(stored->state)) {
    return {409,
            errorBody(ErrorCode::kInvalidRequest,
                      "job '" + id + "' has already finished (" + toString(stored->state) + ")",
                      kSourceRequest)};
  }
  if (const std::optional<StoredJob> claimed = store_.claimJob(replica_, id)) {
    endUnrun(*claimed, JobState::kCancelled,
             errorJson(ErrorCode::kPreempted, "cancelled before it started", kSourceServer));
  }
  return {200, storedJob(id).toJson()};
}

Job::CancelOutcome PlanService::cancelLive(Job& job) {
  const Job::CancelOutcome outcome = job.cancel();
  if (outcome != Job::CancelOutcome::kCancelled) return outcome;
  // It never started: its task will skip it. Record the cancellation now.
  endUnrun(job.stored(), JobState::kCancelled, job.view().error);
  return outcome;
}

void PlanService::endUnrun(const StoredJob& job, JobState state, const json& error) {
  storeEnded(job, state, error);
  countFinished(state);
}

void PlanService::storeEnded(const StoredJob& job, JobState state, const json& error) {
  const json result = endedResult(state, error);
  if (job.kind == JobKind::kRobot) {
    store_.finishRobotFit(job.target, job, state, nullptr, error);
  } else if (job.kind == JobKind::kPlan) {
    StoredPlan plan;
    plan.id = job.target;
    plan.status = state;
    plan.result = result;
    store_.finishPlan(plan, job, error);
  } else {
    store_.finishAssembly({job.target, state, nullptr, result}, {}, job, error);
  }
}

void PlanService::coordinate() {
  using Clock = std::chrono::steady_clock;
  const auto renew_every = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(store_.leaseSeconds() / 5.0));
  const auto poll =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(limits_.poll_s));
  Clock::time_point next_renewal = Clock::now();
  std::string last_error;
  while (true) {
    {
      std::unique_lock lock(coordinator_mutex_);
      coordinator_wake_.wait_for(lock, poll, [this] { return stopping_ || claim_now_; });
      if (stopping_) return;
      claim_now_ = false;
    }
    try {
      if (Clock::now() >= next_renewal) {
        renewLeases();
        next_renewal = Clock::now() + renew_every;
      }
      writeProgress();
      settleStranded();
      if (interrupted_pending_) failInterruptedJobs();
      if (!interrupted_pending_) claimJobs();
      last_error.clear();
    } catch (const std::exception& e) {
      if (e.what() != last_error) std::cerr << "cast-server: job coordinator: " << e.what() << "\n";
      last_error = e.what();
    }
  }
}

void PlanService::renewLeases() {
  std::vector<std::pair<std::string, long long>> held;
  {
    const std::lock_guard lock(mutex_);
    for (const auto& [id, job] : live_) held.emplace_back(id, job->stored().fence);
  }
  if (store_.shared()) maneuvers_.renew();
  const LeaseRenewal renewal = store_.renewLeases(replica_, held);
  for (const std::string& id : renewal.cancel_requested) {
    if (const auto live = liveJob(id)) cancelLive(*live);
  }
  for (const std::string& id : renewal.lost) {
    // Another server holds it now: stop planning it (its writes here would be refused).
    if (const auto live = liveJob(id)) live->cancel();
  }
}

void PlanService::writeProgress() {
  if (!store_.shared()) return;  // only other servers read it from the store
  std::vector<std::shared_ptr<Job>> jobs;
  {
    const std::lock_guard lock(mutex_);
    for (const auto& [id, job] : live_) jobs.push_back(job);
    for (auto it = progress_written_.begin(); it != progress_written_.end();) {
      it = live_.count(it->first) ? std::next(it) : progress_written_.erase(it);
    }
  }
  for (const auto& job : jobs) {
    const JobView view = job->view();
    if (view.state != JobState::kRunning) continue;
    {
      const std::lock_guard lock(mutex_);
      std::uint64_t& written = progress_written_[view.id];
      if (written == view.version) continue;
      written = view.version;
    }
    store_.setJobProgress(job->stored(), {{"stage", view.stage}, {"fraction", view.fraction}});
  }
}

void PlanService::claimJobs() {
  while (true) {
    Reservation reservation(pool_);
    if (!reservation.held() || pool_.queued() > 0) return;  // only for a worker that is free
    const std::optional<StoredJob> claimed = store_.claimJob(replica_);
    if (!claimed) {
      // No job waits: a maneuver of another server's assembly, on a worker with nothing to do.
      if (!store_.shared() || !workerIdle()) return;
      std::function<void()> maneuver = maneuvers_.claim();
      if (!maneuver) return;
      pool_.submit([this, maneuver = std::move(maneuver)] {
        maneuver();
        {
          const std::lock_guard lock(coordinator_mutex_);
          claim_now_ = true;  // the next one at once, not at the next poll
        }
        coordinator_wake_.notify_all();
      });
      reservation.use();
      continue;
    }
    std::cerr << "cast-server: claimed " << toString(claimed->kind) << " job " << claimed->id
              << " (attempt " << claimed->attempts << ")\n";
    try {
      if (claimed->cancel_requested) {
        endUnrun(*claimed, JobState::kCancelled,
                 errorJson(ErrorCode::kPreempted, "cancelled before it started", kSourceServer));
        continue;
      }
      if (claimed->attempts > kMaxAttempts) {
        endUnrun(*claimed, JobState::kFailed,
                 errorJson(ErrorCode::kInternalError,
                           "the job was interrupted " + std::to_string(kMaxAttempts) +
                               " times (its server stopped each time); not tried again",
                           kSourceServer));
        continue;
      }
      adopt(*claimed);
      reservation.use();
    } catch (const ApiError& e) {
      endUnrun(*claimed, JobState::kFailed,
               errorBody(e.code(), e.detail(), kSourceRequest, e.path()).at("error"));
    } catch (const StoreFenced&) {
      // claimed by yet another server meanwhile
    }
  }
}

bool PlanService::workerIdle() const {
  return pool_.running() + pool_.queued() + assembly_threads_.load() < pool_.workers();
}

void PlanService::adopt(const StoredJob& job) {
  switch (job.kind) {
    case JobKind::kPlan: {
      const std::optional<StoredPlan> stored = store_.plan(job.target);
      if (!stored) throw ApiError(ErrorCode::kNotFound, "", "plan '" + job.target + "' is gone");
      auto task = std::make_shared<PlanTask>(decodePlan(stored->request, &*stored));
      task->job = job;
      queue(job, [this, task](const std::shared_ptr<Job>& live) { runPlan(live, *task); });
      return;
    }
    case JobKind::kAssembly: {
      const std::optional<StoredAssembly> stored = store_.assembly(job.target);
      if (!stored) {
        throw ApiError(ErrorCode::kNotFound, "", "assembly '" + job.target + "' is gone");
      }
      auto run = std::make_shared<AssemblyRun>(decodeAssembly(stored->request, &*stored));
      run->job = job;
      queue(job, [this, run](const std::shared_ptr<Job>& live) { runAssembly(live, *run); });
      return;
    }
    case JobKind::kRobot:
      if (!robot_fit_) throw ApiError(ErrorCode::kInternalError, "", "robot fits are not served");
      queueRobotFit(job, robot_fit_(job.target));
      return;
  }
}

void PlanService::failInterruptedJobs() {
  try {
    const std::size_t failed =
        store_
            .failInterruptedJobs(
                errorJson(ErrorCode::kInternalError,
                          "the server stopped while this job was queued or running", kSourceServer))
            .size();
    if (failed > 0) {
      std::cerr << "cast-server: " << failed
                << " job(s) were interrupted by the last stop and are marked failed\n";
    }
    interrupted_pending_ = false;
  } catch (const StoreFull&) {
    // Serve what is stored meanwhile; the coordinator tries again (and claims nothing before).
    if (!interrupted_pending_.exchange(true)) {
      std::cerr << "cast-server: the disk is full: the jobs the last stop interrupted are marked "
                   "failed once there is room\n";
    }
  }
}

void PlanService::cancelAll() {
  std::vector<std::shared_ptr<Job>> jobs;
  {
    const std::lock_guard lock(mutex_);
    for (const auto& [id, job] : live_) jobs.push_back(job);
  }
  for (const auto& job : jobs) {
    try {
      if (store_.shared()) {
        // Handed to the other servers: released first, so that what this one stores of it
        // after is refused, then stopped here.
        store_.releaseJob(job->stored());
        job->cancel();
      } else {
        cancelLive(*job);
      }
    } catch (const std::exception& e) {
      std::cerr << "cast-server: cancelling job " << job->id() << ": " << e.what() << "\n";
    }
  }
}

std::string PlanService::metricsText() {
  std::ostringstream out;
  out << "# HELP cast_queue_length Plans and assemblies waiting for a worker.\n"
         "# TYPE cast_queue_length gauge\n"
      << "cast_queue_length " << pool_.queued() << "\n"
      << "# HELP cast_workers_busy Workers planning now.\n"
         "# TYPE cast_workers_busy gauge\n"
      << "cast_workers_busy " << pool_.running() << "\n"
      << "# HELP cast_maneuvers_planned_for_others_total Maneuvers of other servers' "
         "assemblies planned here since start.\n"
         "# TYPE cast_maneuvers_planned_for_others_total counter\n"
      << "cast_maneuvers_planned_for_others_total " << maneuvers_.planned() << "\n"
      << "# HELP cast_jobs_finished_total Plans and assemblies finished since start, by state.\n"
         "# TYPE cast_jobs_finished_total counter\n";
  const std::lock_guard lock(mutex_);
  for (const auto& [status, count] : finished_) {
    out << "cast_jobs_finished_total{state=\"" << status << "\"} " << count << "\n";
  }
  return out.str();
}

}  // namespace cast::server
