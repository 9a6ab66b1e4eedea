#pragma once
// Timing a planned path within the robot's limits. The path is the GP trajectory's mean between
// support states, which for the constant-velocity prior is the cubic Hermite spline through the
// support states' positions and velocities. Retiming scales time uniformly by the smallest
// factor that keeps every joint within speed_scale x its velocity and acceleration limits (exact:
// on a cubic the acceleration is linear and the velocity quadratic, so their extremes are found
// in closed form), then samples at rate_hz.

#include "cast/robot/robot_model.hpp"

#include <Eigen/Core>

#include <vector>

namespace cast::planning {

struct TimingOptions {
  double speed_scale = 0.25;  ///< fraction of the velocity and acceleration limits
  double rate_hz = 50.0;
};

struct TimedSample {
  double t = 0.0;  ///< seconds from the start
  Eigen::VectorXd q;
  Eigen::VectorXd qd;
  Eigen::VectorXd qdd;
};

struct TimedTrajectory {
  std::vector<TimedSample> samples;  ///< first = start, last = goal, strictly increasing t
  double duration_s = 0.0;
  /// Peak |qd| / (scale * v_max) and |qdd| / (scale * a_max) over the trajectory (<= 1).
  double velocity_usage = 0.0;
  double acceleration_usage = 0.0;
};

/// Cubic Hermite position, velocity and acceleration at tau in [0, dt] between states
/// x_i = [q_i; qd_i] and x_j.
void hermite(const Eigen::VectorXd& x_i, const Eigen::VectorXd& x_j, double dt, double tau,
             Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd);

/// The states with velocities limited where a joint's cubic would leave its position limits
/// between two states: for that joint the two knot velocities are made monotone along the secant
/// (Fritsch-Carlson: same sign, at most 3x its slope), which keeps the cubic between its end
/// values. Applied by timeParameterize.
std::vector<Eigen::VectorXd> keepWithinLimits(const robot::RobotModel& model,
                                              std::vector<Eigen::VectorXd> states, double dt);

/// The states with every interior knot velocity replaced by the central difference of the
/// neighbouring positions, (q_{i+1} - q_{i-1}) / (2 dt); the two end states are unchanged. Timed
/// this way a path accelerates only where it bends (the optimizer's and the baseline's support
/// states are timed alike). States are [q; qdot] of even size.
/// @throws std::invalid_argument for states of odd or differing sizes or dt <= 0.
std::vector<Eigen::VectorXd> velocitiesFromPositions(std::vector<Eigen::VectorXd> states,
                                                     double dt);

/// The path stays within the position limits (keepWithinLimits).
/// @throws std::invalid_argument for fewer than 2 states, states of the wrong size, dt <= 0,
///   a speed scale outside (0, 1] or a non-positive rate.
TimedTrajectory timeParameterize(const robot::RobotModel& model,
                                 const std::vector<Eigen::VectorXd>& states, double dt,
                                 const TimingOptions& options = {});

}  // namespace cast::planning
