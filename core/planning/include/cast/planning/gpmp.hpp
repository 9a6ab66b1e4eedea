#pragma once
// The trajectory optimizer front (GPMP2, Mukadam et al. 2018): one factor graph over the N
// support states x_i = [q_i; qdot_i] of the whole stacked robot, with
//  - start and goal priors (configuration and zero velocity, sigma_fixed),
//  - the constant-velocity GP prior between consecutive states (Qc = qc I),
//  - obstacle and self-collision hinge costs at every support state and at K GP-interpolated
//    points inside every interval (the margins grow from a start or goal that is closer to an
//    obstacle than the margin with the robot's motion from it, GpmpOptions::margin_growth). K is
//    what the initial trajectory needs for no robot point to move more than
//    `interpolation_spacing_m` between cost points (the largest motion bound of an interval,
//    robot::MotionBounds), at most `interpolation`,
//  - joint-limit hinges at support states (and projection of every iterate into the limits),
//    velocity-limit hinges at support states,
// optimized by Levenberg-Marquardt (core/graph). Times: dt = duration / (N - 1).

#include "cast/costs/collision_model.hpp"
#include "cast/geometry/distance_field.hpp"
#include "cast/graph/optimizer.hpp"

#include <Eigen/Core>

#include <functional>
#include <memory>
#include <vector>

namespace cast::planning {

struct GpmpOptions {
  // LM's damping starts at 1e-5 (GTSAM's default; 3 iterations instead of 5 on a free transit,
  // and the lowest final costs of six schedules on scripts/bench motion) and never drops below it
  // (without the floor, hinge costs sent near Gauss-Newton steps back and forth: a two-arm
  // crossing took 100 iterations). lambda * I instead of Marquardt's diag(J^T J) took as many
  // iterations and more time.
  GpmpOptions() {
    optimizer.initial_lambda = 1e-5;
    optimizer.min_lambda = 1e-5;
  }
  int support_states = 41;                ///< N
  int interpolation = 5;                  ///< the most interpolated cost points per interval
  double interpolation_spacing_m = 0.05;  ///< the robot motion between cost points, at most
  double duration_s = 10.0;               ///< T
  double epsilon_obstacle_m = 0.10;       ///< obstacle hinge: d_safe = r + epsilon
  /// Near a start or goal closer than epsilon to an obstacle (or to itself) the margin grows from
  /// that end's sphere clearance by this fraction of the robot's motion from it (its largest link
  /// motion bound along the initial trajectory), up to epsilon: a margin the ends cannot keep
  /// would only bend the path next to them. 0.2: a detour that buys the margin costs at most
  /// about 1.2x the path's length (the bound can overstate the motion up to 3x; see
  /// docs/optimizer.md).
  double margin_growth = 0.2;
  double epsilon_self_m = 0.05;  ///< self-collision hinge: d_safe = r_a + r_b + epsilon
  double sigma_obstacle = 0.02;
  double sigma_self = 0.02;
  double qc = 1.0;            ///< GP power-spectral density (per joint)
  double sigma_fixed = 1e-4;  ///< start and goal priors
  double sigma_limits = 1e-3;
  double limit_margin = 0.0;
  double sigma_velocity = 1e-2;
  double velocity_scale = 1.0;        ///< velocity hinge at this fraction of the joint limits
  int threads = 0;                    ///< 0: all hardware threads; results do not depend on it
  graph::OptimizerOptions optimizer;  ///< iteration cap, stopping, deadline, cancel
};

struct GpmpProblem {
  std::shared_ptr<const costs::RobotCollisionModel> robot;
  std::shared_ptr<const geometry::DistanceField> field;
  Eigen::VectorXd start;  ///< configuration (dof)
  Eigen::VectorXd goal;   ///< configuration (dof)
  /// Initial support states (N of size 2 dof); empty: the constant-velocity straight line.
  std::vector<Eigen::VectorXd> initial;
  /// Joints (stacked indices) held at their start values with zero velocity: the groups that stay
  /// where they are. Their goal values must equal their start values.
  std::vector<int> fixed_joints;
};

/// The error 0.5 |W e|^2 of the optimizer's factors, by term.
struct CostTerms {
  double prior = 0.0;         ///< the GP prior between support states (smoothness)
  double obstacle = 0.0;      ///< obstacle hinges, at support states and interpolated
  double self = 0.0;          ///< self-collision hinges, likewise
  double limits = 0.0;        ///< joint position and velocity limit hinges
  double ends = 0.0;          ///< the start and goal priors
  double measurements = 0.0;  ///< execution: the measurement factors (TrajectoryEstimator)
  double plan = 0.0;          ///< execution: the prior tying the estimate to the plan (PlanPrior)
  double total() const { return prior + obstacle + self + limits + ends + measurements + plan; }
};

struct GpmpResult {
  std::vector<Eigen::VectorXd> states;  ///< N support states [q; qdot]
  double dt = 0.0;
  int interpolation = 0;                 ///< K, the interpolated cost points per interval used
  std::vector<double> obstacle_margins;  ///< per support state (m)
  graph::OptimizerStatus status = graph::OptimizerStatus::kFailed;
  double initial_error = 0.0;
  double final_error = 0.0;
  CostTerms initial_terms;  ///< at the initial trajectory (projected into the limits)
  CostTerms final_terms;    ///< at the result
  std::vector<graph::IterationReport> iterations;
  double setup_ms = 0.0;  ///< building the graph
  double optimize_ms = 0.0;
};

/// The factor graph optimizeTrajectory solves (shared with the execution estimator, which adds
/// measurements to it): the factors in time order, a chain.
struct GpmpGraph {
  graph::FactorGraph graph;
  graph::Values initial;  ///< problem.initial or the straight line, projected
  double dt = 0.0;
  int interpolation = 0;                 ///< K
  std::vector<double> obstacle_margins;  ///< per support state (m)
  int threads = 1;                       ///< resolved from GpmpOptions::threads
  /// Into the joint limits, with the fixed joints at their start values and at rest.
  std::function<void(graph::Values&)> project;
  /// The term of each of the graph's factors, in graph order.
  std::vector<double CostTerms::*> term_of;
  /// The error of `g` (this graph, possibly with factors added after term_of's) at `values`, by
  /// term; the added factors count as measurements.
  CostTerms terms(const graph::FactorGraph& g, const graph::Values& values) const;
};

/// @throws std::invalid_argument as optimizeTrajectory does.
GpmpGraph buildGpmpGraph(const GpmpProblem& problem, const GpmpOptions& options);

/// N support states on the straight line from start to goal at constant velocity.
std::vector<Eigen::VectorXd> straightLine(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                                          int support_states, double duration_s);

/// @throws std::invalid_argument for sizes that do not match the robot, N < 2, K < 0, or
///   non-positive durations, spacings and sigmas.
GpmpResult optimizeTrajectory(const GpmpProblem& problem, const GpmpOptions& options = {});

/// Smallest clearances along the GP-interpolated trajectory (support states plus `samples`
/// points inside each interval): obstacle = min over obstacle-facing spheres of field distance
/// minus radius; self = min over allowed link pairs' sphere pairs of centre distance minus both
/// radii. The sphere-level check the certifier starts from.
struct SphereClearance {
  double obstacle_m = 0.0;
  double obstacle_time_s = 0.0;
  double self_m = 0.0;
  double self_time_s = 0.0;
};
SphereClearance sphereClearance(const costs::RobotCollisionModel& robot,
                                const geometry::DistanceField& field,
                                const std::vector<Eigen::VectorXd>& states, double dt, int samples);

}  // namespace cast::planning
