#pragma once
// Inverse kinematics of one group's tool, or of several tools at once: damped least squares
// (Levenberg-Marquardt on the 6-D pose errors, Wampler 1986 / Buss 2004) over the groups' joints
// only, within joint limits, from several seeds (the current configuration first, then
// deterministic random ones). It needs no closed form, so it serves any arm: 6R with or without
// a spherical wrist (ABB, UR), a redundant 7R (the panda), an arm on gantry axes. Among the
// solutions within tolerance that `accept` admits (e.g. collision-free against the field and the
// other arm), the one closest to the current configuration wins.

#include "cast/robot/kinematics.hpp"
#include "cast/robot/robot_model.hpp"

#include <Eigen/Geometry>

#include <functional>
#include <span>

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

/// A tool and where its TCP must be (world frame).
struct ToolTarget {
  const robot::Tool* tool = nullptr;
  Eigen::Isometry3d X_WT = Eigen::Isometry3d::Identity();
};

/// Solves for every target at once, moving the union of their groups' joints: the way to place
/// tools whose groups share joints (two arms on one bridge's x axis; an arm alone and the arm
/// with its gantry), where solving one after the other would move the first away. Success needs
/// every tool within tolerance; the errors in IkResult are the worst over the tools. @throws as
/// solveIk above, and for no targets.
IkResult solveIk(const robot::RobotModel& model, std::span<const ToolTarget> targets,
                 const Eigen::VectorXd& q_current, const IkOptions& options = {},
                 const std::function<bool(const Eigen::VectorXd&)>& accept = {});

}  // namespace cast::planning
