#include "cast/planning/inverse_kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

namespace cast::planning {
namespace {

// Pose error of the TCP: [position (m); rotation vector (rad)], both in the world frame.
Eigen::Matrix<double, 6, 1> poseError(const Eigen::Isometry3d& X_WT,
                                      const Eigen::Isometry3d& X_WC) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = X_WT.translation() - X_WC.translation();
  const Eigen::AngleAxisd delta(X_WT.linear() * X_WC.linear().transpose());
  e.tail<3>() = delta.angle() * delta.axis();
  return e;
}

}  // namespace

Eigen::Isometry3d toolPose(const robot::RobotModel& model, robot::KinematicsWorkspace& ws,
                           const robot::Tool& tool, const Eigen::VectorXd& q) {
  robot::forwardKinematics(model, ws, q);
  return ws.X_WL(tool.link) * tool.X_LT;
}

IkResult solveIk(const robot::RobotModel& model, const robot::Tool& tool,
                 const Eigen::Isometry3d& X_WT, const Eigen::VectorXd& q_current,
                 const IkOptions& options,
                 const std::function<bool(const Eigen::VectorXd&)>& accept) {
  const robot::Group* group = model.findGroup(tool.group);
  if (group == nullptr) throw std::invalid_argument("IK: unknown group '" + tool.group + "'");
  if (!model.withinLimits(q_current)) {
    throw std::invalid_argument("IK: the current configuration is not within the joint limits");
  }
  const std::vector<int>& joints = group->q_indices;
  const auto n = static_cast<Eigen::Index>(joints.size());
  Eigen::VectorXd lower = model.lowerLimits();
  Eigen::VectorXd upper = model.upperLimits();
  if (options.lower.size() != 0 || options.upper.size() != 0) {
    if (options.lower.size() != model.dof() || options.upper.size() != model.dof()) {
      throw std::invalid_argument("IK: bounds need one value per joint");
    }
    lower = lower.cwiseMax(options.lower);
    upper = upper.cwiseMin(options.upper);
    if ((lower.array() > upper.array()).any()) {
      throw std::invalid_argument("IK: the bounds leave an empty range");
    }
  }
  robot::KinematicsWorkspace ws(model);
  Eigen::Matrix<double, 6, Eigen::Dynamic> J_WL(6, model.dof());
  Eigen::Matrix3Xd J_WT(3, model.dof());
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, n);
  const double w = options.orientation_weight_m;

  std::mt19937 rng(options.random_seed);
  IkResult best;
  best.q = q_current;
  double best_residual = std::numeric_limits<double>::infinity();
  double best_distance = std::numeric_limits<double>::infinity();
  for (int s = 0; s < options.seeds; ++s) {
    Eigen::VectorXd q = q_current;
    if (s % 2 == 1) {  // near the current configuration: nearby solutions first
      for (int j : joints) {
        const double d = std::uniform_real_distribution<double>(-options.local_seed_spread,
                                                                options.local_seed_spread)(rng);
        q[j] = std::clamp(q_current[j] + d, lower[j], upper[j]);
      }
    } else if (s > 0) {
      for (int j : joints) {
        q[j] = std::uniform_real_distribution<double>(lower[j], upper[j])(rng);
      }
    }
    ++best.seeds_tried;
    Eigen::Matrix<double, 6, 1> e;
    for (int iteration = 0; iteration <= options.max_iterations; ++iteration) {
      e = poseError(X_WT, toolPose(model, ws, tool, q));
      if (e.head<3>().norm() <= options.position_tolerance_m &&
          e.tail<3>().norm() <= options.angle_tolerance_rad) {
        break;
      }
      if (iteration == options.max_iterations) break;
      robot::frameJacobian(model, ws, tool.link, J_WL);
      robot::pointJacobian(model, ws, tool.link, tool.X_LT.translation(), J_WT);
      for (Eigen::Index c = 0; c < n; ++c) {
        J.col(c).head<3>() = J_WT.col(joints[static_cast<std::size_t>(c)]);
        J.col(c).tail<3>() = w * J_WL.col(joints[static_cast<std::size_t>(c)]).head<3>();
      }
      Eigen::Matrix<double, 6, 1> weighted = e;
      weighted.tail<3>() *= w;
      // dq = J^T (J J^T + lambda^2 I)^-1 e
      const Eigen::Matrix<double, 6, 6> A =
          J * J.transpose() +
          options.damping * options.damping * Eigen::Matrix<double, 6, 6>::Identity();
      const Eigen::VectorXd dq = J.transpose() * A.ldlt().solve(weighted);
      for (Eigen::Index c = 0; c < n; ++c) {
        const int j = joints[static_cast<std::size_t>(c)];
        q[j] = std::clamp(q[j] + dq[c], lower[j], upper[j]);
      }
    }
    const bool within = e.head<3>().norm() <= options.position_tolerance_m &&
                        e.tail<3>().norm() <= options.angle_tolerance_rad &&
                        (q.array() >= lower.array()).all() && (q.array() <= upper.array()).all();
    const double residual = e.head<3>().norm() + w * e.tail<3>().norm();
    if (within && (!accept || accept(q))) {
      const double distance = (q - q_current).norm();
      if (!best.success || distance < best_distance) {
        best.success = true;
        best.q = q;
        best.position_error_m = e.head<3>().norm();
        best.angle_error_rad = e.tail<3>().norm();
        best_distance = distance;
      }
    } else if (!best.success && residual < best_residual) {
      best.q = q;
      best.position_error_m = e.head<3>().norm();
      best.angle_error_rad = e.tail<3>().norm();
      best_residual = residual;
    }
  }
  return best;
}

}  // namespace cast::planning
