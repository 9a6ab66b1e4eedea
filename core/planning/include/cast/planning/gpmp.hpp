#pragma once
// The trajectory optimizer front (GPMP2, Mukadam et al. 2018): one factor graph over the N
// support states x_i = [q_i; qdot_i] of the whole stacked robot, with
//  - start and goal priors (configuration and zero velocity, sigma_fixed),
//  - the constant-velocity GP prior between consecutive states (Qc = qc I),
//  - the cost terms of costTerms() (cost_terms.hpp: obstacle and self-collision hinges at every
//    support state and at K GP-interpolated points inside every interval, their margins grown
//    from a start or goal closer than the margin with the robot's motion from it,
//    GpmpOptions::margin_growth; joint position and velocity limit hinges at support states),
//    each with its sigma (GpmpOptions::sigmas). K is what the initial trajectory needs for no
//    robot point to move more than `interpolation_spacing_m` between cost points (the largest
//    motion bound of an interval, robot::MotionBounds), at most `interpolation`,
//  - and every iterate projected into the joint limits,
// optimized by Levenberg-Marquardt (core/graph). Times: dt = duration / (N - 1).

#include "cast/cable/cable_models.hpp"
#include "cast/costs/collision_model.hpp"
#include "cast/geometry/distance_field.hpp"
#include "cast/graph/optimizer.hpp"
#include "cast/planning/cost_terms.hpp"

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
  /// The cable term (cost_terms.hpp, "cable"): every branch of every learned cable curve kept
  /// epsilon_obstacle_m from the field and epsilon_self_m from the other arm's spheres. Built
  /// only when the problem has cable models (GpmpProblem::cables); false turns it off.
  bool cable = true;
  TermSigmas sigmas;             ///< each cost term's sigma (costTerms()' defaults)
  double qc = 1.0;               ///< GP power-spectral density (per joint)
  double sigma_fixed = 1e-4;     ///< start and goal priors
  double limit_margin = 0.0;     ///< joint limit hinge: this far inside the limits
  double velocity_scale = 1.0;   ///< velocity hinge at this fraction of the joint limits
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
  /// The learned models of the robot's cables (RobotModel::cables() order, cable_models.hpp), or
  /// null: no cable term.
  std::shared_ptr<const cable::CableModels> cables;
};

struct GpmpResult {
  std::vector<Eigen::VectorXd> states;  ///< N support states [q; qdot]
  double dt = 0.0;
  int interpolation = 0;                 ///< K, the interpolated cost points per interval used
  std::vector<double> obstacle_margins;  ///< per support state (m): the obstacle term's margins
  graph::OptimizerStatus status = graph::OptimizerStatus::kFailed;
  double initial_error = 0.0;
  double final_error = 0.0;
  CostReport initial_terms;  ///< at the initial trajectory (projected into the limits)
  CostReport final_terms;    ///< at the result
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
  /// The term of each of the graph's factors, in graph order (CostReport's names).
  std::vector<std::string_view> term_of;
  /// The error of `g` (this graph, possibly with factors added after term_of's) at `values`, by
  /// term; the added factors count as "measurements".
  CostReport terms(const graph::FactorGraph& g, const graph::Values& values) const;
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
