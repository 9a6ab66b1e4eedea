#pragma once
// The estimator of a motion during its execution (STEAP, Mukadam et al. 2017): the optimizer's
// own factor graph of the plan (GP prior, obstacle, self-collision and limit costs; buildGpmpGraph)
// at the plan's support states, kept with its factorization by an IncrementalSolver, taking joint
// measurements at any time. A measurement at GP time t between support states i and i+1 is a
// GP-interpolated factor on both (at a support state, a unary one), so folding it in
// re-eliminates states i..N-1 only. The executed past can be fixed: the states before a time then
// keep their estimate and only the rest of the motion is re-solved.
//
// Times here are GP times (s from the plan's start on the optimizer's clock, 0 .. duration());
// the execution layer maps execution time onto them through the plan's timing.

#include "cast/graph/incremental_solver.hpp"
#include "cast/planning/gpmp.hpp"

#include <Eigen/Core>

#include <vector>

namespace cast::planning {

/// Some or all joints measured at one time.
struct JointMeasurement {
  double time_s = 0.0;       ///< GP time, in [0, duration]
  std::vector<int> joints;   ///< stacked joint indices; empty: every joint, in order
  Eigen::VectorXd q;         ///< one value per measured joint
  Eigen::VectorXd sigma_q;   ///< standard deviation per measured joint (> 0)
  Eigen::VectorXd qd;        ///< empty, or one velocity per measured joint
  Eigen::VectorXd sigma_qd;  ///< with qd: standard deviation per measured joint (> 0)
};

/// A unary prior on every interior support state at its planned value (e = x_i - plan_i), with
/// these standard deviations (rad or m, and per s); 0 for none. The planner stops its optimizer
/// after a bounded number of iterations (PlanOptions), so a plan is seldom a minimum of its own
/// graph: without this prior every update carried on optimizing the rest of the motion, away
/// from the plan the robot executes (on the post-and-lintel build, out-and-back detours of 24 cm
/// that made a 0.7 s approach take 59 s). With it the plan is the estimate's mean, as a GP prior
/// centred on the nominal trajectory: measurements move the estimate near them, and the rest
/// rejoins the plan.
struct PlanPrior {
  double sigma_q = 0.0;
  double sigma_qd = 0.0;
};

class TrajectoryEstimator {
 public:
  /// The graph optimizeTrajectory builds for `problem` and `options`, at `states` (the plan's
  /// optimized support states; options.support_states of them), with `plan`'s prior at them
  /// when it has sigmas.
  /// @throws std::invalid_argument as buildGpmpGraph does, for states that do not match, or for
  ///   a negative or non-finite PlanPrior sigma (or only one of them positive).
  TrajectoryEstimator(const GpmpProblem& problem, const GpmpOptions& options,
                      std::vector<Eigen::VectorXd> states,
                      const graph::IncrementalOptions& incremental = {},
                      const PlanPrior& plan = {});

  /// Folds the measurements in (one incremental update).
  /// @throws std::invalid_argument for a measurement whose time is outside [0, duration], whose
  /// joints are out of range or repeated, whose sizes disagree, or whose values or sigmas are not
  /// finite (sigmas also positive); the message names the measurement and field, and nothing is
  /// added.
  graph::IncrementalReport add(const std::vector<JointMeasurement>& measurements,
                               const Termination& termination = {});

  /// Holds the support states strictly before GP time t at their current estimate from the next
  /// update on (the executed past).
  void fixBefore(double time_s);

  const graph::Values& states() const { return solver_.estimate(); }
  /// The estimate's state (positions and velocities) at GP time s, clamped into [0, duration]:
  /// the GP interpolation of the support states around it.
  Eigen::VectorXd stateAt(double s) const;
  double dt() const { return built_.dt; }
  double duration() const { return built_.dt * (static_cast<double>(states().size()) - 1.0); }
  int interpolation() const { return built_.interpolation; }
  /// Into the joint limits, with the held joints at their start values and at rest (the
  /// optimizer's projection): the estimate's soft limit costs may leave them a little.
  void project(std::vector<Eigen::VectorXd>& states) const { built_.project(states); }
  /// The joints the plan holds (GpmpProblem::fixed_joints).
  const std::vector<int>& heldJoints() const { return held_; }
  /// The graph's error at the estimate, by term (measurements included).
  CostReport terms() const;
  const graph::IncrementalSolver& solver() const { return solver_; }

 private:
  GpmpGraph built_;
  int dof_ = 0;
  std::vector<int> held_;
  graph::IncrementalSolver solver_;
};

}  // namespace cast::planning
