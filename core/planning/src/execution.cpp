#include "cast/planning/execution.hpp"

#include "cast/planning/sphere_checker.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

namespace cast::planning {
namespace {

using Clock = std::chrono::steady_clock;

// The measurements' standard deviation (rad or m): the server's default (docs/execution.md).
constexpr double kSimulatedSigma = 5e-4;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Where the remainder is at time t from its start: configuration, GP time and path speed ds/dt.
struct Point {
  Eigen::VectorXd q;
  double s = 0.0;
  double path_speed = 0.0;
};

Point pointAt(const TimedTrajectory& trajectory, double t) {
  const auto& samples = trajectory.samples;
  if (t <= samples.front().t) return {samples.front().q, samples.front().s, 0.0};
  if (t >= samples.back().t) return {samples.back().q, samples.back().s, 0.0};
  const auto next = std::upper_bound(samples.begin(), samples.end(), t,
                                     [](double time, const TimedSample& s) { return time < s.t; });
  const TimedSample& b = *next;
  const TimedSample& a = *(next - 1);
  const double w = (t - a.t) / (b.t - a.t);
  return {(1.0 - w) * a.q + w * b.q, (1.0 - w) * a.s + w * b.s, (b.s - a.s) / (b.t - a.t)};
}

// The estimator of an execution relinearizes a state once it moved 1 cm or 10 mrad from its
// linearization point (iSAM2's default is 0.1). Measured on scripts/bench execution at 10 Hz:
// with the optimizer's 1e-3 every update relinearized the active hinges of the whole rest of the
// motion (2-6 passes, up to 27 ms); the remainder's check, not the last digit of the estimate,
// keeps the robot safe.
constexpr double kRelinearizeThreshold = 0.01;

// The estimate's tie to the plan it executes (PlanPrior): 1 cm or 10 mrad, 0.05 per s. A
// measurement (sigma 5e-4) moves the estimate near it; further on the plan takes over within a
// few support states.
constexpr PlanPrior kPlanPrior{0.01, 0.05};

graph::IncrementalOptions incrementalOptions() {
  graph::IncrementalOptions options;
  options.relinearize_threshold = kRelinearizeThreshold;
  return options;
}

}  // namespace

MotionExecution::MotionExecution(GpmpProblem problem, const GpmpOptions& options,
                                 std::vector<Eigen::VectorXd> states, TimingOptions timing,
                                 TimedTrajectory first, double max_deviation)
    : problem_(std::move(problem)),
      timing_(timing),
      estimator_(problem_, options, std::move(states), incrementalOptions(), kPlanPrior),
      offered_(std::move(first)),
      last_t_(-std::numeric_limits<double>::infinity()),
      max_deviation_(max_deviation) {
  if (offered_.samples.empty()) {
    throw std::invalid_argument("execution: the first remainder has no samples");
  }
}

Eigen::VectorXd MotionExecution::plannedAt(double t) const {
  return pointAt(offered_, t - offered_start_).q;
}

std::vector<JointMeasurement> MotionExecution::admit(const std::vector<ExecutionMeasurement>& batch,
                                                     bool check, ExecutionUpdate& out) const {
  const robot::RobotModel& model = problem_.robot->robot();
  std::vector<JointMeasurement> folded;
  SphereChecker checker(*problem_.robot, *problem_.field);
  double previous = last_t_;
  double measured_obstacle = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < batch.size(); ++i) {
    const ExecutionMeasurement& m = batch[i];
    if (!(m.t > previous)) {
      throw MeasurementRefused(MeasurementRefused::Reason::kOutOfOrder, i,
                               "times must increase: " + std::to_string(m.t) +
                                   " s is not after the measurement at " +
                                   std::to_string(previous) + " s");
    }
    previous = m.t;
    const Point planned = pointAt(offered_, m.t - offered_start_);
    Eigen::VectorXd q = planned.q;
    for (std::size_t k = 0; k < m.joints.size(); ++k) {
      const int j = m.joints[k];
      const double off = std::abs(m.q[static_cast<Eigen::Index>(k)] - planned.q[j]);
      if (off > out.deviation) {
        out.deviation = off;
        out.deviation_joint = j;
      }
      q[j] = m.q[static_cast<Eigen::Index>(k)];
    }
    if (check && out.deviation > max_deviation_) {
      std::ostringstream text;
      text << model.actuatedJoint(out.deviation_joint).name << " is " << out.deviation
           << " from the trajectory being executed (more than " << max_deviation_
           << "): a collision, the wrong robot or the wrong plan? Not folded in";
      throw MeasurementRefused(MeasurementRefused::Reason::kFarFromPlan, i, text.str());
    }
    if (check && !checker.valid(q)) {
      throw MeasurementRefused(
          MeasurementRefused::Reason::kFarFromPlan, i,
          "the measured configuration is in collision: " + checker.conflict(q));
    }
    Eigen::VectorXd state = Eigen::VectorXd::Zero(2 * q.size());
    state.head(q.size()) = q;
    measured_obstacle =
        std::min(measured_obstacle,
                 sphereClearance(*problem_.robot, *problem_.field, {state}, 1.0, 0).obstacle_m);
    folded.push_back(
        {std::min(planned.s, estimator_.duration()), m.joints, m.q, m.sigma_q, m.qd, m.sigma_qd});
  }
  out.measured_obstacle_m = measured_obstacle;
  return folded;
}

void MotionExecution::replan(double s_now, double path_speed, ExecutionUpdate& out) {
  if (s_now >= estimator_.duration() - 1e-9) {
    out.refused = "the motion has ended: nothing remains to re-plan";
    return;
  }
  const auto replan_start = Clock::now();
  Remainder rest =
      planRemainder(*problem_.robot, *problem_.field, estimator_, s_now, path_speed, timing_);
  out.replan_ms = msSince(replan_start);
  out.obstacle_m = rest.obstacle_m;
  out.self_m = rest.self_m;
  if (!rest.checked) {
    out.refused = rest.violation;
    return;
  }
  offered_ = std::move(rest.trajectory);
  offered_start_ = out.t_now;
  ++revision_;
  out.replanned = true;
}

ExecutionUpdate MotionExecution::apply(const std::vector<ExecutionMeasurement>& batch, bool check) {
  const auto start = Clock::now();
  if (batch.empty()) throw std::invalid_argument("execution: an empty batch");
  ExecutionUpdate out;
  const std::vector<JointMeasurement> folded = admit(batch, check, out);
  out.t_now = batch.back().t;
  const Point now = pointAt(offered_, out.t_now - offered_start_);
  out.s_now = now.s;
  const auto estimator_start = Clock::now();
  // The executed past: the states before the interval of the first measurement. Its interval's
  // first state stays free: held at the plan, a state just before a measurement would leave the
  // estimate there (the GP interpolation weighs the next state little) at the plan, not at the
  // robot, now that the plan prior keeps the rest from moving to explain it.
  estimator_.fixBefore(folded.front().time_s - estimator_.dt());
  out.estimator = estimator_.add(folded);
  out.estimator_ms = msSince(estimator_start);
  replan(now.s, now.path_speed, out);
  ++batches_;
  out.batch = batches_;
  last_t_ = out.t_now;
  out.update_ms = msSince(start);
  return out;
}

namespace {

class InProcessLink final : public ExecutionLink {
 public:
  explicit InProcessLink(MotionExecution& execution) : execution_(execution) {}
  Eigen::VectorXd plannedAt(double t) const override { return execution_.plannedAt(t); }
  double endTime() const override {
    return execution_.offeredStart() + execution_.offered().duration_s;
  }
  ExecutionUpdate apply(const ExecutionMeasurement& measurement) override {
    return execution_.apply({measurement});
  }

 private:
  MotionExecution& execution_;
};

}  // namespace

ExecutionSummary runSimulatedCell(ExecutionLink& link, const robot::RobotModel& model,
                                  const Eigen::VectorXd& start, double rate_hz,
                                  const CellOptions& cell_options) {
  if (!(rate_hz >= 1.0 && rate_hz <= 1000.0)) {
    throw std::invalid_argument("simulated execution: the rate must be within 1-1000 Hz, got " +
                                std::to_string(rate_hz));
  }
  const int dof = model.dof();
  SimulatedCell cell(model, start, cell_options);
  ExecutionSummary out;
  out.executed_obstacle_m = std::numeric_limits<double>::infinity();
  out.planned_s = link.endTime();
  std::vector<double> times;
  for (int n = 1;; ++n) {
    const double t = n / rate_hz;
    if (t >= link.endTime()) break;
    ExecutionMeasurement m;
    m.t = t;
    for (int j = 0; j < dof; ++j) m.joints.push_back(j);
    m.q = cell.advance(t, [&](double time) { return link.plannedAt(time); });
    m.sigma_q = Eigen::VectorXd::Constant(dof, kSimulatedSigma);
    out.executed_s = t;
    ExecutionUpdate update;
    try {
      update = link.apply(m);
    } catch (const MeasurementRefused& e) {
      if (out.flagged++ == 0) out.first_flag = e.what();
      continue;
    }
    times.push_back(update.update_ms);
    out.deviation_before += update.deviation;
    out.deviation_after += (m.q - link.plannedAt(t)).cwiseAbs().maxCoeff();
    out.executed_obstacle_m = std::min(out.executed_obstacle_m, update.measured_obstacle_m);
    ++out.updates;
    if (update.replanned) ++out.replanned;
    if (!update.replanned && update.refused.find("has ended") == std::string::npos) {
      if (out.refused++ == 0) out.first_refusal = update.refused;
    }
  }
  if (out.updates == 0) {
    out.executed_obstacle_m = 0.0;
    return out;
  }
  out.deviation_before /= out.updates;
  out.deviation_after /= out.updates;
  std::sort(times.begin(), times.end());
  const auto n = static_cast<double>(times.size());
  out.update_median_ms = times[times.size() / 2];
  out.update_p99_ms = times[static_cast<std::size_t>(std::min(n - 1.0, std::floor(0.99 * n)))];
  return out;
}

ExecutionSummary simulateExecution(const MotionScene& scene, const PlanResult& plan,
                                   const PlanOptions& options, double rate_hz,
                                   const CellOptions& cell) {
  if (plan.optimized.states.size() < 2) {
    throw std::invalid_argument("simulated execution: the plan has no optimized states");
  }
  const int dof = scene.robot->robot().dof();
  GpmpProblem problem;
  problem.robot = scene.robot;
  problem.field = scene.field;
  problem.start = plan.optimized.states.front().head(dof);
  problem.goal = plan.optimized.states.back().head(dof);
  problem.fixed_joints = plan.optimized.fixed_joints;
  problem.cables = scene.cables;
  GpmpOptions gpmp = options.gpmp;
  gpmp.sigmas = plan.optimized.sigmas;
  MotionExecution execution(problem, gpmp, plan.optimized.states, options.timing, plan.trajectory);
  InProcessLink link(execution);
  return runSimulatedCell(link, scene.robot->robot(), problem.start, rate_hz, cell);
}

}  // namespace cast::planning
