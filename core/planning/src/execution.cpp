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
  Eigen::VectorXd q, qd;
  double s = 0.0;
  double path_speed = 0.0;
};

// Between samples a and b, at w in [0, 1].
Point between(const TimedSample& a, const TimedSample& b, double w) {
  return {(1.0 - w) * a.q + w * b.q, (1.0 - w) * a.qd + w * b.qd, (1.0 - w) * a.s + w * b.s,
          b.t > a.t ? (b.s - a.s) / (b.t - a.t) : 0.0};
}

Point pointAt(const TimedTrajectory& trajectory, double t) {
  const auto& samples = trajectory.samples;
  // Held before its first sample and after its last; at them, their velocities.
  const Eigen::VectorXd rest = Eigen::VectorXd::Zero(samples.front().q.size());
  if (t <= samples.front().t) {
    return {samples.front().q, t == samples.front().t ? samples.front().qd : rest,
            samples.front().s, 0.0};
  }
  if (t >= samples.back().t) {
    return {samples.back().q, t == samples.back().t ? samples.back().qd : rest, samples.back().s,
            0.0};
  }
  const auto next = std::upper_bound(samples.begin(), samples.end(), t,
                                     [](double time, const TimedSample& s) { return time < s.t; });
  const TimedSample& a = *(next - 1);
  return between(a, *next, (t - a.t) / (next->t - a.t));
}

// The regularization of progress (below): the progress the remainder makes in this much
// execution time costs as much as one measurement sigma of distance.
constexpr double kProgressSpread_s = 0.1;
// The least progress a measurement is placed at, as a fraction of the command's since the
// previous measurement.
constexpr double kLeastProgress = 0.5;
// How far from the commanded time the robot's progress is looked for (execution time, s).
constexpr double kProgressWindow_s = 0.5;

// Where on `trajectory` (time from its start) a robot measured at q (`joints`, sigmas) is at
// local time t: the point of the path, at or after GP time `from`, nearest to q in sigmas,
// looked for within kProgressWindow_s of t. A robot that lags its command (a servo's following
// error) is at an earlier point than the command; so the measurement is placed at the GP time
// where the robot is, not where it was told to be. Where the path hardly moves (at rest) every
// point is about as near: a term ((s - s_command) / spread)^2, the spread the path's mean
// progress in kProgressSpread_s, keeps the commanded point there and costs next to nothing where
// it moves.
Point progressAt(const TimedTrajectory& trajectory, double t, double from,
                 const std::vector<int>& joints, const Eigen::VectorXd& q,
                 const Eigen::VectorXd& sigma) {
  const auto& samples = trajectory.samples;
  const Point command = pointAt(trajectory, t);
  if (samples.size() < 2) return command;
  // The path's mean progress around t (also just after the remainder's end, where the command
  // rests but a lagging robot may not yet).
  const double around = (pointAt(trajectory, t + kProgressWindow_s).s -
                         pointAt(trajectory, t - kProgressWindow_s).s) /
                        (2.0 * kProgressWindow_s);
  const double spread = std::max(around * kProgressSpread_s, 1e-9 * (samples.back().s + 1.0));
  const auto lower = std::lower_bound(
      samples.begin(), samples.end(), t - kProgressWindow_s,
      [](const TimedSample& sample, double time) { return sample.t < time; });
  const auto upper = std::upper_bound(
      samples.begin(), samples.end(), t + kProgressWindow_s,
      [](double time, const TimedSample& sample) { return time < sample.t; });
  std::size_t first = static_cast<std::size_t>(lower - samples.begin());
  first = first > 0 ? first - 1 : 0;
  const std::size_t last =
      std::min(samples.size() - 1, static_cast<std::size_t>(upper - samples.begin()));
  Point best = command;
  double best_cost = std::numeric_limits<double>::infinity();
  for (std::size_t k = first; k < last; ++k) {
    const TimedSample& a = samples[k];
    const TimedSample& b = samples[k + 1];
    if (b.s < from) continue;
    // cost(w) = sum_j ((q_j - a_j - w d_j) / sigma_j)^2 + ((a.s + w ds - s_c) / spread)^2,
    // a quadratic in w in [w0, 1] (w0: where the segment passes `from`).
    double curvature = 0.0, slope = 0.0, constant = 0.0;
    for (std::size_t i = 0; i < joints.size(); ++i) {
      const auto m = static_cast<Eigen::Index>(i);
      const double r = (q[m] - a.q[joints[i]]) / sigma[m];
      const double d = (b.q[joints[i]] - a.q[joints[i]]) / sigma[m];
      curvature += d * d;
      slope += r * d;
      constant += r * r;
    }
    const double rs = (command.s - a.s) / spread;
    const double ds = (b.s - a.s) / spread;
    curvature += ds * ds;
    slope += rs * ds;
    constant += rs * rs;
    const double w0 = b.s > a.s ? std::clamp((from - a.s) / (b.s - a.s), 0.0, 1.0) : 0.0;
    const double w = std::clamp(curvature > 0.0 ? slope / curvature : 0.0, w0, 1.0);
    const double cost = constant - 2.0 * w * slope + w * w * curvature;
    if (cost < best_cost) {
      best_cost = cost;
      best = between(a, b, w);
    }
  }
  return best;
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

// How far the cell may move off the estimator's smooth trajectory between two measurements (a
// bump, a following error that changes with speed), as a standard deviation per joint (m or
// rad): the process noise of the current state's filter step (MotionExecution::apply).
constexpr double kCellDeviation = 0.01;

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

Eigen::VectorXd MotionExecution::velocityAt(double t) const {
  return pointAt(offered_, t - offered_start_).qd;
}

std::vector<JointMeasurement> MotionExecution::admit(const std::vector<ExecutionMeasurement>& batch,
                                                     bool check, ExecutionUpdate& out,
                                                     Eigen::VectorXd& velocity) const {
  const robot::RobotModel& model = problem_.robot->robot();
  std::vector<JointMeasurement> folded;
  SphereChecker checker(*problem_.robot, *problem_.field);
  double previous = last_t_;
  double progress = last_s_;  // the previous measurement's GP time
  double measured_obstacle = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < batch.size(); ++i) {
    const ExecutionMeasurement& m = batch[i];
    if (!(m.t > previous)) {
      throw MeasurementRefused(MeasurementRefused::Reason::kOutOfOrder, i,
                               "times must increase: " + std::to_string(m.t) +
                                   " s is not after the measurement at " +
                                   std::to_string(previous) + " s");
    }
    const Point planned = pointAt(offered_, m.t - offered_start_);
    // At least half the command's progress since the previous measurement: a robot bumped back
    // along its path is not taken to have gone back in GP time (two measurements at about the
    // same GP time could not both be met), the estimate bends to it instead.
    double from = progress;
    if (std::isfinite(previous)) {
      const double commanded = planned.s - pointAt(offered_, previous - offered_start_).s;
      from += kLeastProgress * std::max(0.0, commanded);
    }
    previous = m.t;
    const Point robot_at =
        progressAt(offered_, m.t - offered_start_, from, m.joints, m.q, m.sigma_q);
    progress = robot_at.s;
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
    folded.push_back({std::min(robot_at.s, estimator_.duration()), m.joints, m.q, m.sigma_q, m.qd,
                      m.sigma_qd});
    if (i + 1 == batch.size()) {
      out.s_now = folded.back().time_s;
      out.path_speed = robot_at.path_speed;
      velocity = robot_at.qd;
    }
  }
  out.measured_obstacle_m = measured_obstacle;
  return folded;
}

void MotionExecution::replan(double s_now, double path_speed, const Eigen::VectorXd& current,
                             const Eigen::VectorXd& velocity, ExecutionUpdate& out) {
  if (s_now >= estimator_.duration() - 1e-9) {
    out.refused = "the motion has ended: nothing remains to re-plan";
    return;
  }
  const auto replan_start = Clock::now();
  Remainder rest =
      planRemainder(*problem_.robot, *problem_.field, estimator_, s_now, path_speed, timing_,
                    {current, velocity});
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
  Eigen::VectorXd velocity;  // the robot's, where it is: the remainder's there
  const std::vector<JointMeasurement> folded = admit(batch, check, out, velocity);
  out.t_now = batch.back().t;
  const auto estimator_start = Clock::now();
  // The executed past: the states before the interval of the first measurement. Its interval's
  // first state stays free: held at the plan, a state just before a measurement would leave the
  // estimate there (the GP interpolation weighs the next state little) at the plan, not at the
  // robot, now that the plan prior keeps the rest from moving to explain it.
  estimator_.fixBefore(folded.front().time_s - estimator_.dt());
  out.estimator = estimator_.add(folded);
  out.estimator_ms = msSince(estimator_start);
  // The current state: the smoother's trajectory at s_now, updated by the newest measurement
  // with the cell's process noise (a Kalman step, per measured joint). The support states are
  // 0.25 GP-s apart (up to a second of execution): a deviation that changes within an interval
  // (a bump, the lag of a changing speed) bends them only partly, and the smooth estimate at the
  // newest measurement missed it by up to 6 mm with a 2 cm lag. The filter step takes the
  // measurement with gain P / (P + sigma^2), P = kCellDeviation^2: 0.9975 at sigma 5e-4.
  Eigen::VectorXd current = estimator_.stateAt(out.s_now).head(problem_.robot->robot().dof());
  const ExecutionMeasurement& newest = batch.back();
  for (std::size_t k = 0; k < newest.joints.size(); ++k) {
    const auto m = static_cast<Eigen::Index>(k);
    const double p = kCellDeviation * kCellDeviation;
    const double gain = p / (p + newest.sigma_q[m] * newest.sigma_q[m]);
    const int j = newest.joints[k];
    current[j] += gain * (newest.q[m] - current[j]);
  }
  replan(out.s_now, out.path_speed, current, velocity, out);
  ++batches_;
  out.batch = batches_;
  last_t_ = out.t_now;
  last_s_ = out.s_now;
  out.update_ms = msSince(start);
  return out;
}

namespace {

class InProcessLink final : public ExecutionLink {
 public:
  explicit InProcessLink(MotionExecution& execution) : execution_(execution) {}
  Eigen::VectorXd plannedAt(double t) const override { return execution_.plannedAt(t); }
  Eigen::VectorXd velocityAt(double t) const override { return execution_.velocityAt(t); }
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
  std::vector<double> times, gaps;
  for (int n = 1;; ++n) {
    const double t = n / rate_hz;
    if (t >= link.endTime()) break;
    ExecutionMeasurement m;
    m.t = t;
    for (int j = 0; j < dof; ++j) m.joints.push_back(j);
    m.q = cell.advance(t, [&](double time) { return link.plannedAt(time); });
    if (!cell.delivered()) {
      ++out.dropped;
      continue;
    }
    m.sigma_q = Eigen::VectorXd::Constant(dof, kSimulatedSigma);
    out.executed_s = t;
    const Eigen::VectorXd velocity_before = link.velocityAt(t);
    ExecutionUpdate update;
    try {
      update = link.apply(m);
    } catch (const MeasurementRefused& e) {
      if (out.flagged++ == 0) out.first_flag = e.what();
      continue;
    }
    times.push_back(update.update_ms);
    out.deviation_mean += update.deviation;
    out.deviation_max = std::max(out.deviation_max, update.deviation);
    out.executed_obstacle_m = std::min(out.executed_obstacle_m, update.measured_obstacle_m);
    ++out.updates;
    if (update.replanned) {
      ++out.replanned;
      gaps.push_back((link.plannedAt(t) - m.q).cwiseAbs().maxCoeff());
      out.velocity_jump_max = std::max(
          out.velocity_jump_max, (link.velocityAt(t) - velocity_before).cwiseAbs().maxCoeff());
    }
    if (!update.replanned && update.refused.find("has ended") == std::string::npos) {
      if (out.refused++ == 0) out.first_refusal = update.refused;
    }
  }
  out.bumps = cell.bumps();
  if (out.updates == 0) {
    out.executed_obstacle_m = 0.0;
    return out;
  }
  if (!gaps.empty()) {
    std::sort(gaps.begin(), gaps.end());
    out.start_gap_median = gaps[gaps.size() / 2];
    out.start_gap_max = gaps.back();
  }
  out.deviation_mean /= out.updates;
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
