#include "execution_service.hpp"

#include "blobs.hpp"
#include "cast/api/execution_json.hpp"
#include "cast/api/trajectory_formats.hpp"
#include "cast/planning/replanning.hpp"
#include "cast/planning/sphere_checker.hpp"
#include "cast/planning/trajectory_estimator.hpp"
#include "ids.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

namespace cast::server {
namespace {

using api::ApiError;
using api::ErrorCode;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// The sample of `trajectory` at time t (from its start), positions and GP time interpolated
// linearly between its samples (at 10-50 Hz far finer than the robot's motion bends).
struct Point {
  Eigen::VectorXd q;
  double s = 0.0;
  double path_speed = 0.0;  // ds/dt
};
Point pointAt(const planning::TimedTrajectory& trajectory, double t) {
  const auto& samples = trajectory.samples;
  if (t <= samples.front().t) return {samples.front().q, samples.front().s, 0.0};
  if (t >= samples.back().t) return {samples.back().q, samples.back().s, 0.0};
  const auto next = std::upper_bound(samples.begin(), samples.end(), t,
                                     [](double time, const auto& s) { return time < s.t; });
  const auto& b = *next;
  const auto& a = *(next - 1);
  const double w = (t - a.t) / (b.t - a.t);
  return {(1.0 - w) * a.q + w * b.q, (1.0 - w) * a.s + w * b.s, (b.s - a.s) / (b.t - a.t)};
}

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

}  // namespace

struct ExecutionService::Execution {
  std::mutex mutex;
  std::string id;
  std::string plan;
  PlanService::ExecutionBasis basis;
  std::unique_ptr<planning::TrajectoryEstimator> estimator;
  planning::TimedTrajectory offered;  // the remainder being executed
  double offered_start_s = 0.0;       // its first sample's execution time
  int revision = 1;
  int batches = 0;
  double last_t = -std::numeric_limits<double>::infinity();
  bool ended = false;
  json last_update;

  // Folds one batch in; `check` refuses measurements far from the plan (not when replaying).
  // Returns the update's report and, when one was offered, the new remainder.
  json apply(const std::vector<api::ExecutionMeasurement>& batch, bool check,
             std::optional<StoredRemainder>* offered_out) {
    const auto start = Clock::now();
    const robot::RobotModel& model = *basis.model;
    if (!(batch.front().t > last_t)) {
      throw ApiError(ErrorCode::kMeasurementOutOfOrder, "/measurements/0/t",
                     "times must increase: " + std::to_string(batch.front().t) +
                         " s is not after the last measurement at " + std::to_string(last_t) +
                         " s");
    }
    std::vector<planning::JointMeasurement> folded;
    double deviation = 0.0;
    std::string deviation_joint;
    planning::SphereChecker checker(*basis.scene.robot, *basis.scene.field);
    for (std::size_t i = 0; i < batch.size(); ++i) {
      const api::ExecutionMeasurement& m = batch[i];
      const Point planned = pointAt(offered, m.t - offered_start_s);
      Eigen::VectorXd q = planned.q;
      for (std::size_t k = 0; k < m.joints.size(); ++k) {
        const int j = m.joints[k];
        const double off = std::abs(m.q[static_cast<Eigen::Index>(k)] - planned.q[j]);
        if (off > deviation) {
          deviation = off;
          deviation_joint = model.actuatedJoint(j).name;
        }
        q[j] = m.q[static_cast<Eigen::Index>(k)];
      }
      const std::string path = "/measurements/" + std::to_string(i);
      if (check && deviation > kMaxDeviation) {
        std::ostringstream text;
        text << deviation_joint << " is " << deviation << " from the trajectory being executed ("
             << "more than " << kMaxDeviation << "): a collision, the wrong robot or the wrong "
             << "plan? Not folded in";
        throw ApiError(ErrorCode::kMeasurementFarFromPlan, path + "/joint_values", text.str());
      }
      if (check && !checker.valid(q)) {
        throw ApiError(ErrorCode::kMeasurementFarFromPlan, path + "/joint_values",
                       "the measured configuration is in collision: " + checker.conflict(q));
      }
      planning::JointMeasurement z;
      z.time_s = std::min(planned.s, estimator->duration());
      z.joints = m.joints;
      z.q = m.q;
      z.sigma_q = m.sigma_q;
      z.qd = m.qd;
      z.sigma_qd = m.sigma_qd;
      folded.push_back(std::move(z));
    }
    const double t_now = batch.back().t;
    const Point now = pointAt(offered, t_now - offered_start_s);
    estimator->fixBefore(folded.front().time_s);
    const graph::IncrementalReport update = estimator->add(folded);
    const double update_ms = msSince(start);

    json report = {{"batch", batches + 1},
                   {"t_now", t_now},
                   {"s_now", now.s},
                   {"measurements", batch.size()},
                   {"deviation", {{"max", deviation}, {"joint", deviation_joint}}},
                   {"estimator",
                    {{"status", graph::optimizerStatusName(update.status)},
                     {"passes", update.passes},
                     {"relinearized", update.relinearized},
                     {"first_state", update.first_key},
                     {"ms", update.total_ms}}}};
    if (now.s >= estimator->duration() - 1e-9) {
      report["replanned"] = false;
      report["refused"] = "the motion has ended: nothing remains to re-plan";
    } else {
      const planning::Remainder rest = planning::planRemainder(
          *basis.scene.robot, *basis.scene.field, *estimator, now.s, now.path_speed, basis.timing);
      report["clearance_m"] = {{"obstacle", rest.obstacle_m}, {"self", rest.self_m}};
      if (rest.checked) {
        offered = rest.trajectory;
        offered_start_s = t_now;
        ++revision;
        report["replanned"] = true;
        report["refused"] = nullptr;
        StoredRemainder stored;
        stored.revision = revision;
        stored.batch = batches + 1;
        stored.start_s = t_now;
        stored.start_gp_s = now.s;
        stored.trajectory = encodeTrajectory(offered);
        *offered_out = stored;
      } else {
        report["replanned"] = false;
        report["refused"] = rest.violation;
      }
    }
    report["update_ms"] = msSince(start);
    report["estimator_ms"] = update_ms;
    ++batches;
    last_t = t_now;
    last_update = report;
    if (*offered_out) (*offered_out)->report = report;
    return report;
  }

  json remainderJson(api::TrajectoryFormat format) const {
    return {{"revision", revision},
            {"start_s", offered_start_s},
            {"duration_s", offered.duration_s},
            {"trajectory", trajectoryJson(*basis.model, offered, format)}};
  }
};

ExecutionService::ExecutionService(Store& store, PlanService& plans)
    : store_(store), plans_(plans) {}

ExecutionService::~ExecutionService() = default;

Reply ExecutionService::start(const std::string& plan, const std::optional<std::string>& format) {
  const api::TrajectoryFormat kind = formatOf(format);
  Reply conflict;
  std::optional<PlanService::ExecutionBasis> basis = plans_.executionBasis(plan, &conflict);
  if (!basis) return conflict;
  auto execution = std::make_shared<Execution>();
  execution->id = newId("e_");
  execution->plan = plan;
  execution->basis = std::move(*basis);
  execution->estimator = std::make_unique<planning::TrajectoryEstimator>(
      execution->basis.problem, execution->basis.gpmp, execution->basis.states);
  // The first remainder is the plan's certified trajectory (timed from the same states).
  execution->offered = decodeTrajectory(store_.plan(plan)->trajectory);
  StoredRemainder first;
  first.revision = 1;
  first.trajectory = encodeTrajectory(execution->offered);
  first.report = json::object();
  store_.createExecution({execution->id, plan, "running"}, first);
  {
    const std::lock_guard lock(mutex_);
    live_[execution->id] = execution;
  }
  json body = {{"execution", execution->id},
               {"plan", plan},
               {"state", "running"},
               {"remainder", execution->remainderJson(kind)}};
  return {201, body};
}

std::shared_ptr<ExecutionService::Execution> ExecutionService::find(const std::string& id) {
  {
    const std::lock_guard lock(mutex_);
    const auto it = live_.find(id);
    if (it != live_.end()) return it->second;
  }
  const std::optional<StoredExecution> stored = store_.execution(id);
  if (!stored) throw ApiError(ErrorCode::kNotFound, "", "unknown execution '" + id + "'");
  // After a restart: rebuild from the plan, then replay every stored batch.
  Reply conflict;
  std::optional<PlanService::ExecutionBasis> basis = plans_.executionBasis(stored->plan, &conflict);
  if (!basis) throw ApiError(ErrorCode::kInternalError, "", "the execution's plan is unusable");
  auto execution = std::make_shared<Execution>();
  execution->id = id;
  execution->plan = stored->plan;
  execution->ended = stored->state == "ended";
  execution->basis = std::move(*basis);
  execution->estimator = std::make_unique<planning::TrajectoryEstimator>(
      execution->basis.problem, execution->basis.gpmp, execution->basis.states);
  execution->offered = decodeTrajectory(store_.plan(stored->plan)->trajectory);
  for (const json& batch : store_.measurementBatches(id)) {
    std::optional<StoredRemainder> unused;
    execution->apply(api::measurementsFromJson(batch, *execution->basis.model), false, &unused);
  }
  const std::lock_guard lock(mutex_);
  const auto [it, inserted] = live_.try_emplace(id, execution);
  return it->second;  // another request may have rebuilt it first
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
  const std::vector<api::ExecutionMeasurement> batch =
      api::measurementsFromJson(body, *execution->basis.model);
  // apply() checks every measurement before it touches the estimator: a refused batch leaves
  // no trace.
  std::optional<StoredRemainder> offered;
  json report = execution->apply(batch, true, &offered);
  json stored_batch = body.contains("measurements") ? body : json{{"measurements", {body}}};
  store_.addMeasurements(id, execution->batches, stored_batch, offered);
  report["execution"] = id;
  report["remainder"] = execution->remainderJson(kind);
  return {200, report};
}

Reply ExecutionService::status(const std::string& id) {
  const std::shared_ptr<Execution> execution = find(id);
  const std::lock_guard lock(execution->mutex);
  json body = {{"execution", id},
               {"plan", execution->plan},
               {"state", execution->ended ? "ended" : "running"},
               {"batches", execution->batches},
               {"remainder",
                {{"revision", execution->revision},
                 {"start_s", execution->offered_start_s},
                 {"duration_s", execution->offered.duration_s}}},
               {"last_update", execution->last_update}};
  if (execution->batches > 0) body["t_last"] = execution->last_t;
  json states = json::array();
  for (const Eigen::VectorXd& x : execution->estimator->states()) {
    states.push_back(std::vector<double>(x.data(), x.data() + x.size()));
  }
  body["estimate"] = {{"dt", execution->estimator->dt()}, {"states", states}};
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
  return {200, {{"execution", id}, {"state", "ended"}, {"batches", execution->batches}}};
}

}  // namespace cast::server
