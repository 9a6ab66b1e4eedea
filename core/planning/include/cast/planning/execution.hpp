#pragma once
// One motion being executed: the estimator of the plan and the remainder being executed, folding
// measurement batches in (what an execution of cast-server runs per batch, and what
// scripts/bench execution times). A batch, at execution times t (s from the execution's start):
//   1. is checked: times after the last measurement, every measured joint within max_deviation
//      of the remainder being executed at its time, the measured configuration collision-free
//      (sphere model); a refused batch changes nothing;
//   2. places each measurement at the GP time where the robot is: the point of the remainder
//      being executed nearest to the measured joints (in sigmas) near its time t and not before
//      the previous measurement's (TimedSample::s, linear between samples). A robot that lags
//      its command is at an earlier point than the command's; placed at the commanded time, the
//      lag would have to be explained by the estimate, against the goal's prior at the end;
//   3. fixes the states before the support interval of the first measurement (the executed past)
//      and folds the batch into the estimator (one incremental update), whose plan prior
//      (PlanPrior, 1 cm / 0.05 per s) keeps the rest of the motion on the plan where the
//      measurements do not move it;
//   4. re-plans the rest from the last measurement's GP time at the path speed there, checked
//      conservatively (planRemainder): it starts at the estimate there, which agrees with the
//      measurement; a checked remainder replaces the one being executed from the last
//      measurement's time on, a failed check keeps it.

#include "cast/planning/pipeline.hpp"
#include "cast/planning/replanning.hpp"
#include "cast/planning/simulated_cell.hpp"
#include "cast/planning/trajectory_estimator.hpp"

#include <Eigen/Core>

#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace cast::planning {

/// A batch refused before it touched anything. `index` is the measurement's position in it.
class MeasurementRefused : public std::invalid_argument {
 public:
  enum class Reason {
    kOutOfOrder,  ///< at or before the last measurement
    kFarFromPlan  ///< beyond max_deviation, or in collision
  };
  MeasurementRefused(Reason reason, std::size_t index, const std::string& message)
      : std::invalid_argument(message), reason_(reason), index_(index) {}
  Reason reason() const { return reason_; }
  std::size_t index() const { return index_; }

 private:
  Reason reason_;
  std::size_t index_;
};

/// Some or all joints measured at execution time t.
struct ExecutionMeasurement {
  double t = 0.0;
  std::vector<int> joints;  ///< stacked indices
  Eigen::VectorXd q, sigma_q;
  Eigen::VectorXd qd, sigma_qd;  ///< empty without velocities
};

struct ExecutionUpdate {
  int batch = 0;  ///< 1, 2, ...
  double t_now = 0.0;
  double s_now = 0.0;       ///< the GP time where the robot is at t_now (see MotionExecution)
  double path_speed = 0.0;  ///< ds/dt of the remainder being executed there
  double deviation = 0.0;  ///< the largest |measured - executed| of the batch (rad or m)
  int deviation_joint = -1;
  graph::IncrementalReport estimator;
  double estimator_ms = 0.0;
  double replan_ms = 0.0;  ///< re-timing and checking the remainder
  double update_ms = 0.0;  ///< the whole update: checks, estimator, re-planning
  bool replanned = false;
  std::string refused;                    ///< why no remainder was offered (empty when replanned)
  double obstacle_m = 0.0, self_m = 0.0;  ///< the re-planned remainder's check (replanning.hpp)
  /// The least sphere clearance (field distance less the radius) of the batch's measured
  /// configurations (unmeasured joints where the remainder being executed has them): how close
  /// what was executed came.
  double measured_obstacle_m = 0.0;
};

class MotionExecution {
 public:
  /// `first` is the remainder executed from t = 0 (the plan's certified trajectory, timed from
  /// `states`, its samples carrying their GP times).
  /// @throws std::invalid_argument as TrajectoryEstimator, or for a `first` without samples.
  MotionExecution(GpmpProblem problem, const GpmpOptions& options,
                  std::vector<Eigen::VectorXd> states, TimingOptions timing, TimedTrajectory first,
                  double max_deviation = 0.25);

  /// @throws MeasurementRefused (nothing changes), std::invalid_argument for a malformed
  /// measurement (as TrajectoryEstimator::add).
  ExecutionUpdate apply(const std::vector<ExecutionMeasurement>& batch, bool check = true);

  const TrajectoryEstimator& estimator() const { return estimator_; }
  /// The remainder being executed and the execution time its first sample is at.
  const TimedTrajectory& offered() const { return offered_; }
  double offeredStart() const { return offered_start_; }
  int revision() const { return revision_; }  ///< 1 for `first`, +1 per offered remainder
  int batches() const { return batches_; }
  /// The last measurement's time (-inf before the first).
  double lastTime() const { return last_t_; }
  /// The configuration of the remainder being executed at execution time t (linear between
  /// samples; its first or last configuration outside it).
  Eigen::VectorXd plannedAt(double t) const;
  /// Its velocity there (the samples' velocities, linear between them; 0 outside it).
  Eigen::VectorXd velocityAt(double t) const;

 private:
  // The batch's measurements as the estimator's, each checked against the remainder executed
  // (with `check`); the deviation and measured clearance into `out`. @throws MeasurementRefused.
  // `velocity` is the remainder's where the robot is at the last measurement.
  std::vector<JointMeasurement> admit(const std::vector<ExecutionMeasurement>& batch, bool check,
                                      ExecutionUpdate& out, Eigen::VectorXd& velocity) const;
  // The remainder from GP time `s_now` and the current state's estimate (`current`, `velocity`),
  // re-timed and checked; offered when it passes.
  void replan(double s_now, double path_speed, const Eigen::VectorXd& current,
              const Eigen::VectorXd& velocity, ExecutionUpdate& out);

  GpmpProblem problem_;
  TimingOptions timing_;
  TrajectoryEstimator estimator_;
  TimedTrajectory offered_;
  double offered_start_ = 0.0;
  int revision_ = 1;
  int batches_ = 0;
  double last_t_;
  double last_s_ = 0.0;  // the last measurement's GP time
  double max_deviation_;
};

/// A motion executed on the simulated cell with every joint measured at `rate_hz`.
struct ExecutionSummary {
  int updates = 0;
  int replanned = 0;          ///< remainders offered
  int refused = 0;            ///< updates whose remainder failed its check (the previous one kept)
  std::string first_refusal;  ///< why the first of them failed
  /// Measurements refused as far from the plan or in collision (MeasurementRefused: the cell's
  /// lag or sway took it into the sphere model's margin), not folded in.
  int flagged = 0;
  std::string first_flag;
  double update_median_ms = 0.0, update_p99_ms = 0.0;
  /// The largest |measured - executed| joint difference (rad or m) of each update, against the
  /// remainder being executed (the cell's following error, sway and noise): the mean over the
  /// updates and the largest.
  double deviation_mean = 0.0, deviation_max = 0.0;
  /// How far each offered remainder's first configuration lies from the measurement it answers
  /// (the largest joint difference, rad or m): median and largest over the remainders.
  double start_gap_median = 0.0, start_gap_max = 0.0;
  /// The largest change of a joint's commanded velocity (rad/s or m/s) when a remainder replaces
  /// the one being executed (their velocities at the update's time).
  double velocity_jump_max = 0.0;
  int dropped = 0;  ///< readings the cell lost on their way (CellOptions::drop_fraction)
  int bumps = 0;    ///< bumps of the cell (CellOptions::bumps_per_s)
  /// The least ExecutionUpdate::measured_obstacle_m over the updates.
  double executed_obstacle_m = 0.0;
  double planned_s = 0.0;   ///< the first remainder's duration (the plan's)
  double executed_s = 0.0;  ///< execution time of the last report: how long it took
};

/// The planner's side of one execution as the simulated cell meets it: a MotionExecution in
/// this process, or an execution of cast-server over HTTP (`cast execute`).
class ExecutionLink {
 public:
  virtual ~ExecutionLink() = default;
  /// The configuration of the remainder being executed at execution time t.
  virtual Eigen::VectorXd plannedAt(double t) const = 0;
  /// Its commanded velocity there.
  virtual Eigen::VectorXd velocityAt(double t) const = 0;
  /// The execution time the remainder being executed ends at.
  virtual double endTime() const = 0;
  /// Folds one measurement in. @throws MeasurementRefused for one refused as far from the plan.
  virtual ExecutionUpdate apply(const ExecutionMeasurement& measurement) = 0;
};

/// Runs the simulated cell from rest at `start`, commanded by the link's remainder, and reports
/// every joint at `rate_hz` (sigma as the server's default) until the remainder ends; readings
/// the cell drops are not sent, refused measurements are counted (ExecutionSummary::flagged),
/// not fatal.
/// @throws std::invalid_argument for a rate outside 1-1000 Hz, or as SimulatedCell.
ExecutionSummary runSimulatedCell(ExecutionLink& link, const robot::RobotModel& model,
                                  const Eigen::VectorXd& start, double rate_hz,
                                  const CellOptions& cell = {});

/// Executes `plan` (a succeeded planMotion result with its optimized states) in `scene` with
/// `options`' optimizer and timing, in this process (runSimulatedCell on a MotionExecution).
/// @throws std::invalid_argument for a plan without optimized states, or as runSimulatedCell.
ExecutionSummary simulateExecution(const MotionScene& scene, const PlanResult& plan,
                                   const PlanOptions& options, double rate_hz,
                                   const CellOptions& cell = {});

}  // namespace cast::planning
