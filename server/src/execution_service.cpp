#include "execution_service.hpp"

#include "blobs.hpp"
#include "cast/api/execution_json.hpp"
#include "cast/api/trajectory_formats.hpp"
#include "cast/planning/execution.hpp"
#include "ids.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>

namespace cast::server {
namespace {

using api::ApiError;
using api::ErrorCode;
using json = nlohmann::json;
json trajectoryJson(const robot::RobotModel& model, const planning::TimedTrajectory& trajectory,
                    api::TrajectoryFormat format) {
  switch (format) {
    case api::TrajectoryFormat::kCompasFab:
      return api::compasFabTrajectoryJson(model, trajectory, 0.0);
    case api::TrajectoryFormat::kCompasFab028:
      return api::compasFab028TrajectoryJson(model, trajectory, 0.0);
    case api::TrajectoryFormat::kRrc: return api::rrcTrajectoryJson(model, trajectory);
    case api::TrajectoryFormat::kCsv: break;
  }
  throw std::logic_error("formatOf refuses csv");
}

api::TrajectoryFormat formatOf(const std::optional<std::string>& format) {
  const api::TrajectoryFormat kind =
      api::trajectoryFormatFromString(format.value_or("compas_fab"), "/query/format");
  if (kind == api::TrajectoryFormat::kCsv) {
    throw ApiError(ErrorCode::kInvalidRequest, "/query/format",
                   "an execution answers in compas_fab, compas_fab_0.28 or rrc");
  }
  return kind;
}

// The certificate of revision 1, the plan's own trajectory.
json planCertificate() {
  return {{"revision", 1}, {"passed", true}, {"source", "the plan"}};
}

}  // namespace

struct ExecutionService::Execution {
  Execution(std::string execution_id, std::string plan_id, PlanService::ExecutionBasis b,
            planning::TimedTrajectory first)
      : id(std::move(execution_id)),
        plan(std::move(plan_id)),
        basis(std::move(b)),
        motion(basis.problem, basis.gpmp, basis.states, basis.timing, std::move(first),
               kMaxDeviation) {}

  std::mutex mutex;
  std::condition_variable changed;
  std::string id;
  std::string plan;
  PlanService::ExecutionBasis basis;
  planning::MotionExecution motion;
  bool ended = false;
  json last_update;
  json certificate;  // of the newest remainder certified so far
  Event last_event;

  // With `mutex` held: a new version for the event streams.
  void publish(const std::string& name, json data) {
    ++last_event.version;
    last_event.name = name;
    last_event.data = std::move(data);
    last_event.ended = ended;
    changed.notify_all();
  }

  // Folds one batch in (`check`: refuse measurements far from the plan; not when replaying).
  // Returns the update's report and, when one was offered, the new remainder to store.
  json apply(const std::vector<planning::ExecutionMeasurement>& batch, bool check,
             std::optional<StoredRemainder>* offered) {
    planning::ExecutionUpdate update;
    try {
      update = motion.apply(batch, check);
    } catch (const planning::MeasurementRefused& e) {
      const bool order = e.reason() == planning::MeasurementRefused::Reason::kOutOfOrder;
      throw ApiError(
          order ? ErrorCode::kMeasurementOutOfOrder : ErrorCode::kMeasurementFarFromPlan,
          "/measurements/" + std::to_string(e.index()) + (order ? "/t" : "/joint_values"),
          e.what());
    }
    const robot::RobotModel& model = *basis.model;
    json report = {{"batch", update.batch},
                   {"t_now", update.t_now},
                   {"s_now", update.s_now},
                   {"measurements", batch.size()},
                   {"deviation",
                    {{"max", update.deviation},
                     {"joint", update.deviation_joint >= 0
                                   ? json(model.actuatedJoint(update.deviation_joint).name)
                                   : json(nullptr)}}},
                   {"estimator",
                    {{"status", graph::optimizerStatusName(update.estimator.status)},
                     {"passes", update.estimator.passes},
                     {"relinearized", update.estimator.relinearized},
                     {"first_state", update.estimator.first_key},
                     {"ms", update.estimator.total_ms}}},
                   {"measured_clearance_m", {{"obstacle", update.measured_obstacle_m}}},
                   {"replanned", update.replanned},
                   {"refused", update.replanned ? json(nullptr) : json(update.refused)},
                   {"update_ms", update.update_ms},
                   {"estimator_ms", update.estimator_ms},
                   {"replan_ms", update.replan_ms}};
    if (update.replanned || !update.refused.empty()) {
      report["clearance_m"] = {{"obstacle", update.obstacle_m}, {"self", update.self_m}};
    }
    if (update.replanned) {
      StoredRemainder stored;
      stored.revision = motion.revision();
      stored.batch = update.batch;
      stored.start_s = motion.offeredStart();
      stored.start_gp_s = update.s_now;
      stored.trajectory = encodeTrajectory(motion.offered());
      stored.report = report;
      *offered = std::move(stored);
    }
    last_update = report;
    return report;
  }

  json remainderJson(api::TrajectoryFormat format) const {
    return {{"revision", motion.revision()},
            {"start_s", motion.offeredStart()},
            {"duration_s", motion.offered().duration_s},
            {"trajectory", trajectoryJson(*basis.model, motion.offered(), format)}};
  }
};

ExecutionService::ExecutionService(Store& store, PlanService& plans)
    : store_(store), plans_(plans), certifier_([this] { certifyLoop(); }) {}

ExecutionService::~ExecutionService() {
  stopping_ = true;
  queue_changed_.notify_all();
  certifier_.join();
}

void ExecutionService::offerForCertificate(const std::shared_ptr<Execution>& execution) {
  const std::lock_guard lock(queue_mutex_);
  if (std::find(queue_.begin(), queue_.end(), execution) == queue_.end()) {
    queue_.push_back(execution);
  }
  queue_changed_.notify_one();
}

void ExecutionService::certifyLoop() {
  for (;;) {
    std::shared_ptr<Execution> execution;
    {
      std::unique_lock lock(queue_mutex_);
      queue_changed_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      execution = queue_.front();
      queue_.pop_front();
    }
    planning::TimedTrajectory trajectory;
    int revision = 0;
    {
      const std::lock_guard lock(execution->mutex);
      trajectory = execution->motion.offered();
      revision = execution->motion.revision();
    }
    json certificate;
    try {
      planning::CertifyOptions options;
      options.termination = Termination::onCancel(stopping_);
      const planning::MotionScene& scene = execution->basis.scene;
      const planning::Certificate c =
          scene.certifier->certify(*scene.robot, scene.certify, trajectory, options);
      if (stopping_) return;
      certificate = {{"revision", revision},
                     {"passed", c.passed()},
                     {"obstacle_m", c.obstacle.distance_m},
                     {"self_m", c.self.distance_m},
                     {"closest", {{"link", c.obstacle.link}, {"other", c.obstacle.other}}},
                     {"violation", c.passed() ? json(nullptr) : json(c.violation)}};
    } catch (const std::exception& e) {
      certificate = {{"revision", revision}, {"passed", false}, {"violation", e.what()}};
    }
    const std::lock_guard lock(execution->mutex);
    execution->certificate = certificate;
    execution->publish("certificate", certificate);
  }
}

ExecutionService::Event ExecutionService::waitForEvent(const std::string& id,
                                                       std::optional<std::uint64_t> seen,
                                                       std::chrono::milliseconds timeout) {
  if (store_.shared()) return waitForSharedEvent(id, seen, timeout);
  const std::shared_ptr<Execution> execution = find(id);
  std::unique_lock lock(execution->mutex);
  if (seen) {
    execution->changed.wait_for(lock, timeout,
                                [&] { return execution->last_event.version != *seen; });
  }
  Event event = execution->last_event;
  event.ended = execution->ended;
  return event;
}

// On a shared store the batches may reach any server: the execution is looked at every 100 ms
// (find() brings it up to date with the store) and its version made from what the store holds,
// so that it is the same on every server: four per batch, two once ended, one once certified.
ExecutionService::Event ExecutionService::waitForSharedEvent(const std::string& id,
                                                             std::optional<std::uint64_t> seen,
                                                             std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (true) {
    const std::shared_ptr<Execution> execution = find(id);
    Event event;
    {
      const std::lock_guard lock(execution->mutex);
      const bool certified = !execution->certificate.is_null();
      event.version = 4 * static_cast<std::uint64_t>(execution->motion.batches()) +
                      (execution->ended ? 2 : 0) + (certified ? 1 : 0);
      event.ended = execution->ended;
      if (execution->ended) {
        event.name = "ended";
        event.data = {{"execution", id}, {"batches", execution->motion.batches()}};
      } else if (seen && (*seen & ~std::uint64_t{3}) == (event.version & ~std::uint64_t{3}) &&
                 certified) {
        event.name = "certificate";
        event.data = execution->certificate;
      } else {
        event.name = execution->motion.batches() > 0 ? "update" : "started";
        event.data = execution->last_update;
        if (event.data.is_object()) event.data["execution"] = id;
      }
    }
    if (!seen || event.version != *seen || std::chrono::steady_clock::now() >= until) {
      return event;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

bool ExecutionService::makeRoom() {
  for (auto it = live_.begin(); it != live_.end() && live_.size() >= kMaxLive;) {
    bool ended = false;
    {
      const std::lock_guard lock(it->second->mutex);
      ended = it->second->ended;
    }
    it = ended ? live_.erase(it) : std::next(it);
  }
  return live_.size() < kMaxLive;
}

Reply ExecutionService::start(const std::string& plan, const std::optional<std::string>& format) {
  const api::TrajectoryFormat kind = formatOf(format);
  {
    const std::lock_guard lock(mutex_);
    if (!makeRoom()) {
      Reply busy{429,
                 errorBody(ErrorCode::kOverloaded,
                           std::to_string(kMaxLive) + " executions are running; end one (DELETE "
                                                      "/v1/executions/{id}) or retry later",
                           kSourceServer)};
      busy.headers.emplace_back("Retry-After", "5");
      return busy;
    }
  }
  Reply conflict;
  std::optional<PlanService::ExecutionBasis> basis = plans_.executionBasis(plan, &conflict);
  if (!basis) return conflict;
  // The first remainder is the plan's certified trajectory (timed from the same states).
  auto execution = std::make_shared<Execution>(newId("e_"), plan, std::move(*basis),
                                               decodeTrajectory(store_.plan(plan)->trajectory));
  StoredRemainder first;
  first.revision = 1;
  first.trajectory = encodeTrajectory(execution->motion.offered());
  first.report = json::object();
  store_.createExecution({execution->id, plan, ExecutionState::kRunning}, first);
  execution->certificate = planCertificate();
  execution->last_event = {0, "started", {{"execution", execution->id}, {"plan", plan}}, false};
  {
    const std::lock_guard lock(mutex_);
    live_[execution->id] = execution;
  }
  json body = {{"execution", execution->id},
               {"plan", plan},
               {"state", toString(ExecutionState::kRunning)},
               {"remainder", execution->remainderJson(kind)}};
  return {201, body};
}

std::shared_ptr<ExecutionService::Execution> ExecutionService::find(const std::string& id) {
  std::shared_ptr<Execution> held;
  {
    const std::lock_guard lock(mutex_);
    const auto it = live_.find(id);
    if (it != live_.end()) held = it->second;
  }
  if (held && !store_.shared()) return held;
  if (held) {
    // On a shared store another server may have folded batches in or ended it since: a copy
    // that is behind is rebuilt from the store.
    const auto now = store_.executionProgress(id);
    {
      const std::lock_guard lock(held->mutex);
      if (now && now->second == held->motion.batches()) {
        if (now->first == ExecutionState::kEnded && !held->ended) {
          held->ended = true;
          held->publish("ended", {{"execution", id}, {"batches", held->motion.batches()}});
        }
        return held;
      }
    }
    const std::lock_guard lock(mutex_);
    const auto it = live_.find(id);
    if (it != live_.end() && it->second == held) live_.erase(it);
  }
  const std::optional<StoredExecution> stored = store_.execution(id);
  if (!stored) throw ApiError(ErrorCode::kNotFound, "", "unknown execution '" + id + "'");
  // After a restart: rebuild from the plan, then replay every stored batch.
  Reply conflict;
  std::optional<PlanService::ExecutionBasis> basis = plans_.executionBasis(stored->plan, &conflict);
  if (!basis) throw ApiError(ErrorCode::kInternalError, "", "the execution's plan is unusable");
  auto execution = std::make_shared<Execution>(
      id, stored->plan, std::move(*basis), decodeTrajectory(store_.plan(stored->plan)->trajectory));
  execution->ended = stored->state == ExecutionState::kEnded;
  for (const json& batch : store_.measurementBatches(id)) {
    std::optional<StoredRemainder> unused;
    execution->apply(api::measurementsFromJson(batch, *execution->basis.model), false, &unused);
  }
  // The certificate is not stored: the plan's stands for revision 1, a later remainder (the
  // same trajectory as before the restart) is certified again in the background.
  const bool replanned = execution->motion.revision() > 1;
  if (!replanned) execution->certificate = planCertificate();
  {
    const std::lock_guard lock(mutex_);
    makeRoom();  // a rebuilt execution is held even when only running ones are (reads must work)
    const auto [it, inserted] = live_.try_emplace(id, execution);
    if (!inserted) return it->second;  // another request rebuilt it first
  }
  if (replanned) offerForCertificate(execution);
  return execution;
}

Reply ExecutionService::measure(const std::string& id, const json& body,
                                const std::optional<std::string>& format) {
  const api::TrajectoryFormat kind = formatOf(format);
  const std::shared_ptr<Execution> execution = find(id);
  const std::lock_guard lock(execution->mutex);
  if (execution->ended) {
    return {409, errorBody(ErrorCode::kInvalidRequest, "execution '" + id + "' has ended",
                           kSourceRequest)};
  }
  const std::vector<planning::ExecutionMeasurement> batch =
      api::measurementsFromJson(body, *execution->basis.model);
  // apply() checks every measurement before it touches the estimator: a refused batch leaves
  // no trace.
  std::optional<StoredRemainder> offered;
  json report = execution->apply(batch, true, &offered);
  json stored_batch = body.contains("measurements") ? body : json{{"measurements", {body}}};
  try {
    store_.addMeasurements(id, execution->motion.batches(), stored_batch, offered);
  } catch (const StoreError& e) {
    // Not stored (another server stored this batch number first, or the store failed): this
    // copy is ahead of the store now, so it goes; the next request rebuilds it.
    {
      const std::lock_guard live_lock(mutex_);
      const auto it = live_.find(id);
      if (it != live_.end() && it->second == execution) live_.erase(it);
    }
    if (dynamic_cast<const StoreConflict*>(&e) == nullptr) throw;
    return {409, errorBody(ErrorCode::kMeasurementOutOfOrder,
                           "another server folded in a batch of execution '" + id +
                               "' at the same time; send the measurements after it again",
                           kSourceRequest)};
  }
  report["execution"] = id;
  execution->publish("update", report);
  if (offered) offerForCertificate(execution);
  report["remainder"] = execution->remainderJson(kind);
  return {200, report};
}

Reply ExecutionService::status(const std::string& id) {
  const std::shared_ptr<Execution> execution = find(id);
  const std::lock_guard lock(execution->mutex);
  const ExecutionState state = execution->ended ? ExecutionState::kEnded : ExecutionState::kRunning;
  json body = {{"execution", id},
               {"plan", execution->plan},
               {"state", toString(state)},
               {"batches", execution->motion.batches()},
               {"remainder",
                {{"revision", execution->motion.revision()},
                 {"start_s", execution->motion.offeredStart()},
                 {"duration_s", execution->motion.offered().duration_s}}},
               {"last_update", execution->last_update},
               {"certificate", execution->certificate}};
  if (execution->motion.batches() > 0) body["t_last"] = execution->motion.lastTime();
  json states = json::array();
  for (const Eigen::VectorXd& x : execution->motion.estimator().states()) {
    states.push_back(std::vector<double>(x.data(), x.data() + x.size()));
  }
  body["estimate"] = {{"dt", execution->motion.estimator().dt()}, {"states", states}};
  return {200, body};
}

Reply ExecutionService::end(const std::string& id) {
  const std::shared_ptr<Execution> execution = find(id);
  const std::lock_guard lock(execution->mutex);
  if (execution->ended) {
    return {409, errorBody(ErrorCode::kInvalidRequest, "execution '" + id + "' has ended",
                           kSourceRequest)};
  }
  store_.endExecution(id);
  execution->ended = true;
  execution->publish("ended", {{"execution", id}, {"batches", execution->motion.batches()}});
  return {200,
          {{"execution", id},
           {"state", toString(ExecutionState::kEnded)},
           {"batches", execution->motion.batches()}}};
}

}  // namespace cast::server
