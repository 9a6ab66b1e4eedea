#pragma once
// The trajectory optimizer front (GPMP2, Mukadam et al. 2018): one factor graph over the N
// support states x_i = [q_i; qdot_i] of the whole stacked robot, with
//  - start and goal priors (configuration and zero velocity, sigma_fixed),
//  - the constant-velocity GP prior between consecutive states (Qc = qc I),
//  - obstacle and self-collision hinge costs at every support state and at `interpolation`
//    GP-interpolated points inside every interval (the obstacle margin ramps up from a start or
//    goal that is closer to an obstacle than the margin),
//  - joint-limit hinges at support states (and projection of every iterate into the limits),
//    velocity-limit hinges at support states,
// optimized by Levenberg-Marquardt (core/graph). Times: dt = duration / (N - 1).

#include "cast/costs/collision_model.hpp"
#include "cast/geometry/distance_field.hpp"
#include "cast/graph/optimizer.hpp"

#include <Eigen/Core>

#include <memory>
#include <vector>

namespace cast::planning {

struct GpmpOptions {
  int support_states = 41;           ///< N
  int interpolation = 5;             ///< K interpolated cost points per interval
  double duration_s = 10.0;          ///< T
  double epsilon_obstacle_m = 0.10;  ///< obstacle hinge: d_safe = r + epsilon
  /// Near a start or goal closer than epsilon to an obstacle the margin ramps linearly from that
  /// end's sphere clearance to epsilon over this many support states (a margin the end itself
  /// cannot keep would only bend the path next to it).
  int margin_ramp_states = 8;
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

struct GpmpResult {
  std::vector<Eigen::VectorXd> states;  ///< N support states [q; qdot]
  double dt = 0.0;
  graph::OptimizerStatus status = graph::OptimizerStatus::kFailed;
  double initial_error = 0.0;
  double final_error = 0.0;
  std::vector<graph::IterationReport> iterations;
  double setup_ms = 0.0;  ///< building the graph
  double optimize_ms = 0.0;
};

/// N support states on the straight line from start to goal at constant velocity.
std::vector<Eigen::VectorXd> straightLine(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                                          int support_states, double duration_s);

/// @throws std::invalid_argument for sizes that do not match the robot, N < 2, K < 0, or
///   non-positive durations and sigmas.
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
