#pragma once
// Inverse kinematics of one group's tool: damped least squares (Levenberg-Marquardt on the 6-D
// pose error, Wampler 1986 / Buss 2004) over the group's joints only, within joint limits, from
// several seeds (the current configuration first, then deterministic random ones). Among the
// solutions within tolerance that `accept` admits (e.g. collision-free against the field and the
// other arm), the one closest to the current configuration wins.

#include "cast/robot/kinematics.hpp"
#include "cast/robot/robot_model.hpp"

#include <Eigen/Geometry>

#include <functional>

namespace cast::planning {

struct IkOptions {
  double position_tolerance_m = 1e-3;
  double angle_tolerance_rad = 0.1 * 3.14159265358979323846 / 180.0;  ///< 0.1 degree
  int max_iterations = 150;                                           ///< per seed
  int seeds = 16;  ///< including the current configuration
  /// Every odd seed is the current configuration moved by up to this much per joint (m or rad),
  /// the even ones are uniform within the limits: solutions near the current one come first.
  double local_seed_spread = 0.5;
  unsigned random_seed = 1;
  double damping = 0.02;              ///< lambda of the damped least squares
  double orientation_weight_m = 0.5;  ///< metres per radian when weighing the two errors
  /// Tighter joint bounds for the answer (stacked, both of size dof, within the limits); empty:
  /// the joint limits.
  Eigen::VectorXd lower, upper;
};

struct IkResult {
  bool success = false;
  Eigen::VectorXd q;  ///< full stacked configuration (the best found if no success)
  double position_error_m = 0.0;
  double angle_error_rad = 0.0;
  int seeds_tried = 0;
};

/// Tool-centre-point pose X_WT of `tool` at q.
Eigen::Isometry3d toolPose(const robot::RobotModel& model, robot::KinematicsWorkspace& ws,
                           const robot::Tool& tool, const Eigen::VectorXd& q);

/// Solves for `tool`'s TCP at X_WT, moving only the joints of the tool's group; every other
/// joint keeps its value from q_current. @throws std::invalid_argument for an unknown group or
/// a q_current of the wrong size or outside the limits.
IkResult solveIk(const robot::RobotModel& model, const robot::Tool& tool,
                 const Eigen::Isometry3d& X_WT, const Eigen::VectorXd& q_current,
                 const IkOptions& options = {},
                 const std::function<bool(const Eigen::VectorXd&)>& accept = {});

}  // namespace cast::planning
