#pragma once
// Timing a planned path within the robot's limits. The path is the GP trajectory's mean between
// support states, which for the constant-velocity prior is the cubic Hermite spline through the
// support states' positions and velocities; timing keeps that shape and chooses only how fast it
// is followed.
//
// Time-optimal path parameterization by reachability analysis (TOPP-RA, Pham & Pham 2018): with
// path parameter s (GP time), x = sdot^2 and u = sddot, a joint's velocity is q' sdot and its
// acceleration q' u + q'' x, so the limits are linear in (x, u) at each point of a grid over s.
// A backward pass computes the speeds from which the goal can still be reached at rest (each a
// two-variable linear program, solved by eliminating u: the envelopes of u's upper and lower
// bounds), a forward pass takes from the start the largest acceleration that stays within them:
// O(grid points x joints log joints). The grid has about
// 8 points per support interval (at least 64), spaced evenly in time at full speed, with every
// support state a point; the limits are kept at the ends and the middle of every grid interval
// at 99 % of speed_scale x the joint limits. Where the robot rests at an end and the path's own
// speed q' is zero there (the planner's paths), the path speed there is free (the robot is at rest
// whatever it is), which lets a move start and stop at full acceleration. The result is sampled
// at rate_hz; should a sample between grid points still exceed a limit, time is stretched
// uniformly until none does.
#include "cast/robot/robot_model.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <stdexcept>
#include <vector>

namespace cast::planning {

struct TimingOptions {
  double speed_scale = 0.25;  ///< fraction of the velocity and acceleration limits
  double rate_hz = 50.0;
  /// The most samples a trajectory may have (memory: 3 x dof doubles each); a longer one is
  /// refused before it is sampled.
  std::size_t max_samples = 200'000;
  /// The path speed at the start (GP seconds per second; 0: from rest). Execution re-times the
  /// rest of a motion that is under way: it starts at the speed the robot has, or the largest one
  /// from which the goal can still be reached at rest within the limits, if that is lower.
  double start_path_speed = 0.0;
};

/// A path that cannot be timed: no path speed keeps the limits, or it vanishes along the way.
class TimingFailed : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A trajectory that would need more than TimingOptions::max_samples samples.
class TooManySamples : public TimingFailed {
 public:
  using TimingFailed::TimingFailed;
};

struct TimedSample {
  double t = 0.0;  ///< seconds from the start
  Eigen::VectorXd q;
  Eigen::VectorXd qd;
  Eigen::VectorXd qdd;
  double s = 0.0;  ///< the path parameter there: GP time (s) along the support states
};

struct TimedTrajectory {
  std::vector<TimedSample> samples;  ///< first = start, last = goal, strictly increasing t
  double duration_s = 0.0;
  /// Peak |qd| / (scale * v_max) and |qdd| / (scale * a_max) over the samples (<= 1; about 0.99
  /// for the limit that binds).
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

/// The path stays within the position limits (keepWithinLimits). Starts at rest (or at
/// options.start_path_speed) and ends at rest.
/// @throws std::invalid_argument for fewer than 2 states, states of the wrong size, dt <= 0,
///   a speed scale outside (0, 1] or a non-positive rate.
/// @throws TooManySamples when the duration at rate_hz needs more than max_samples samples
///   ("the 5000 s trajectory needs 250001 samples at 50 Hz, more than 200000: ..."), and
///   TimingFailed when no path speed keeps the limits or the speed vanishes before the end.
TimedTrajectory timeParameterize(const robot::RobotModel& model,
                                 const std::vector<Eigen::VectorXd>& states, double dt,
                                 const TimingOptions& options = {});

}  // namespace cast::planning
