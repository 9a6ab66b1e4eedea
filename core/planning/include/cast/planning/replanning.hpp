#pragma once
// The rest of a motion under way, re-planned from the execution estimate: the GP trajectory from
// GP time s0 to the goal (TrajectoryEstimator's states, projected into the joint limits as the
// optimizer projects), re-timed within the limits from the robot's current path speed, and
// checked conservatively before it may be offered:
//   - at every sample, every obstacle-facing sphere clears the field less its interpolation bound
//     (a lower bound of the distance to the scene's meshes, which the spheres contain) by more
//     than its link can move before the next sample, and every sphere pair of the self-collision
//     link pairs (the two arms, the gantries' bridges) is apart by more than their relative
//     motion can close. The motion between samples is bounded by robot::MotionBounds with each
//     joint's travel h |qd| + h^2 a_max / 2 (h the sample spacing, a_max the timing's acceleration
//     limit), so nothing between samples is left unproven. By conservative advancement: the
//     clearances at a checked sample also prove the samples after it while the travel summed
//     since it stays below them (per link and per pair), so far from obstacles most samples need
//     no check of their own. Near contact, where a sample's clearances do not cover the travel
//     to the next, that interval is proven along the path in halves (down to 64 pieces), each
//     piece's start clearing a bound on the path length of its piece (from the cubic's q' and
//     q'');
//   - every sample is within the position limits, and the timing's velocity and acceleration
//     usage is at most 1.
// An unchecked remainder is never offered: the caller keeps the previous one when this fails.

#include "cast/costs/collision_model.hpp"
#include "cast/geometry/distance_field.hpp"
#include "cast/planning/time_parameterization.hpp"
#include "cast/planning/trajectory_estimator.hpp"

#include <Eigen/Core>

#include <string>

namespace cast::planning {

struct Remainder {
  /// Times from the remainder's start; sample.s is GP time of the estimator's trajectory (from
  /// s0 to its duration).
  TimedTrajectory trajectory;
  double start_gp_s = 0.0;  ///< s0
  bool checked = false;     ///< passed every check below
  std::string violation;    ///< the first check that failed ("sphere robot1_link_4 ... at 1.32 s")
  /// The least sphere clearance to the field (less its interpolation bound) over the checked
  /// samples, and the least gap of a self-collision sphere pair, before the motion margins (m).
  /// Near an obstacle every sample is checked (a clearance covers about one interval there).
  double obstacle_m = 0.0;
  double self_m = 0.0;
};

/// The robot's state where a remainder starts (execution time units): empty vectors for the
/// estimator's trajectory there.
struct RemainderStart {
  Eigen::VectorXd q;   ///< empty, or one value per joint
  Eigen::VectorXd qd;  ///< empty, or one velocity per joint (rad/s, m/s)
};

/// Re-plans and checks the rest of `estimator`'s trajectory from GP time `start_gp_s`, starting
/// at `start_path_speed` (GP seconds per second, as the robot moves now; 0 from rest). With
/// `start.q` (the current state's estimate, MotionExecution) the remainder starts there instead
/// of at the estimator's trajectory at s0, and rejoins that trajectory at the next knot of its
/// grid. With `start.qd` and a positive path speed, the remainder's first knot has that velocity
/// (its tangent is qd / path speed); otherwise the tangent is the central difference of the
/// estimate across s0.
/// A rest that cannot be timed (TimingFailed) is not checked: `violation` says why.
/// @throws std::invalid_argument for a start outside [0, duration) or options timeParameterize
/// refuses.
Remainder planRemainder(const costs::RobotCollisionModel& robot,
                        const geometry::DistanceField& field, const TrajectoryEstimator& estimator,
                        double start_gp_s, double start_path_speed, const TimingOptions& timing,
                        const RemainderStart& start = {});

}  // namespace cast::planning
