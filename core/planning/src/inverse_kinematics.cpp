#include "cast/planning/inverse_kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <span>
#include <stdexcept>
#include <utility>
#include <vector>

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

namespace {

// The joint limits narrowed by the options' bounds. @throws std::invalid_argument for bounds of
// the wrong size or an empty range.
std::pair<Eigen::VectorXd, Eigen::VectorXd> ikBounds(const robot::RobotModel& model,
                                                     const IkOptions& options) {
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
  return {lower, upper};
}

// Damped least squares on the targets' joints from q (in place), within [lower, upper], until
// every tool's pose is within tolerance or max_iterations steps: dq = J^T (J J^T + lambda^2 I)^-1
// e over the stacked 6-D errors of the tools, the orientation rows weighted by
// orientation_weight_m. Returns the last stacked pose error.
class DampedLeastSquares {
 public:
  DampedLeastSquares(const robot::RobotModel& model, std::span<const ToolTarget> targets,
                     const std::vector<int>& joints, const IkOptions& options)
      : model_(model),
        targets_(targets),
        joints_(joints),
        options_(options),
        ws_(model),
        J_WL_(6, model.dof()),
        J_WT_(3, model.dof()),
        J_(6 * static_cast<Eigen::Index>(targets.size()), static_cast<Eigen::Index>(joints.size())),
        e_(6 * static_cast<Eigen::Index>(targets.size())) {}

  const Eigen::VectorXd& descend(Eigen::VectorXd& q, const Eigen::VectorXd& lower,
                                 const Eigen::VectorXd& upper) {
    for (int iteration = 0; iteration <= options_.max_iterations; ++iteration) {
      robot::forwardKinematics(model_, ws_, q);
      for (std::size_t t = 0; t < targets_.size(); ++t) {
        const robot::Tool& tool = *targets_[t].tool;
        e_.segment<6>(6 * static_cast<Eigen::Index>(t)) =
            poseError(targets_[t].X_WT, ws_.X_WL(tool.link) * tool.X_LT);
      }
      if (within(e_) || iteration == options_.max_iterations) break;
      step(q, lower, upper);
    }
    return e_;
  }

  bool within(const Eigen::VectorXd& e) const {
    for (Eigen::Index t = 0; t < e.size(); t += 6) {
      if (e.segment<3>(t).norm() > options_.position_tolerance_m ||
          e.segment<3>(t + 3).norm() > options_.angle_tolerance_rad) {
        return false;
      }
    }
    return true;
  }

 private:
  void step(Eigen::VectorXd& q, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper) {
    const double w = options_.orientation_weight_m;
    const auto n = static_cast<Eigen::Index>(joints_.size());
    Eigen::VectorXd weighted = e_;
    for (std::size_t t = 0; t < targets_.size(); ++t) {
      const robot::Tool& tool = *targets_[t].tool;
      const auto row = 6 * static_cast<Eigen::Index>(t);
      robot::frameJacobian(model_, ws_, tool.link, J_WL_);
      robot::pointJacobian(model_, ws_, tool.link, tool.X_LT.translation(), J_WT_);
      for (Eigen::Index c = 0; c < n; ++c) {
        J_.col(c).segment<3>(row) = J_WT_.col(joints_[static_cast<std::size_t>(c)]);
        J_.col(c).segment<3>(row + 3) =
            w * J_WL_.col(joints_[static_cast<std::size_t>(c)]).head<3>();
      }
      weighted.segment<3>(row + 3) *= w;
    }
    const Eigen::MatrixXd A =
        J_ * J_.transpose() +
        options_.damping * options_.damping * Eigen::MatrixXd::Identity(J_.rows(), J_.rows());
    const Eigen::VectorXd dq = J_.transpose() * A.ldlt().solve(weighted);
    for (Eigen::Index c = 0; c < n; ++c) {
      const int j = joints_[static_cast<std::size_t>(c)];
      q[j] = std::clamp(q[j] + dq[c], lower[j], upper[j]);
    }
  }

  const robot::RobotModel& model_;
  std::span<const ToolTarget> targets_;
  const std::vector<int>& joints_;
  const IkOptions& options_;
  robot::KinematicsWorkspace ws_;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J_WL_;
  Eigen::Matrix3Xd J_WT_;
  Eigen::MatrixXd J_;
  Eigen::VectorXd e_;
};

// The worst position and angle errors over the tools of a stacked error.
std::pair<double, double> worstErrors(const Eigen::VectorXd& e) {
  double position = 0.0;
  double angle = 0.0;
  for (Eigen::Index t = 0; t < e.size(); t += 6) {
    position = std::max(position, e.segment<3>(t).norm());
    angle = std::max(angle, e.segment<3>(t + 3).norm());
  }
  return {position, angle};
}

// Seed s: the current configuration (s = 0), a random one near it (odd s: nearby solutions
// first) or one anywhere within the bounds (even s).
Eigen::VectorXd seedConfiguration(int s, const Eigen::VectorXd& q_current,
                                  const std::vector<int>& joints, const IkOptions& options,
                                  const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                                  std::mt19937& rng) {
  Eigen::VectorXd q = q_current;
  if (s % 2 == 1) {
    for (int j : joints) {
      const double d = std::uniform_real_distribution<double>(-options.local_seed_spread,
                                                              options.local_seed_spread)(rng);
      q[j] = std::clamp(q_current[j] + d, lower[j], upper[j]);
    }
  } else if (s > 0) {
    for (int j : joints) q[j] = std::uniform_real_distribution<double>(lower[j], upper[j])(rng);
  }
  return q;
}

}  // namespace

IkResult solveIk(const robot::RobotModel& model, const robot::Tool& tool,
                 const Eigen::Isometry3d& X_WT, const Eigen::VectorXd& q_current,
                 const IkOptions& options,
                 const std::function<bool(const Eigen::VectorXd&)>& accept) {
  const ToolTarget target{&tool, X_WT};
  return solveIk(model, std::span<const ToolTarget>(&target, 1), q_current, options, accept);
}

IkResult solveIk(const robot::RobotModel& model, std::span<const ToolTarget> targets,
                 const Eigen::VectorXd& q_current, const IkOptions& options,
                 const std::function<bool(const Eigen::VectorXd&)>& accept) {
  if (targets.empty()) throw std::invalid_argument("IK: no tool to solve for");
  std::vector<int> joints;  // the union of the tools' groups, in stacked order
  for (const ToolTarget& target : targets) {
    const robot::Group* group = model.findGroup(target.tool->group);
    if (group == nullptr) {
      throw std::invalid_argument("IK: unknown group '" + target.tool->group + "'");
    }
    joints.insert(joints.end(), group->q_indices.begin(), group->q_indices.end());
  }
  if (targets.size() > 1) {
    std::sort(joints.begin(), joints.end());
    joints.erase(std::unique(joints.begin(), joints.end()), joints.end());
  }
  if (!model.withinLimits(q_current)) {
    throw std::invalid_argument("IK: the current configuration is not within the joint limits");
  }
  const auto [lower, upper] = ikBounds(model, options);
  DampedLeastSquares solver(model, targets, joints, options);
  const double w = options.orientation_weight_m;
  std::mt19937 rng(options.random_seed);
  IkResult best;
  best.q = q_current;
  double best_residual = std::numeric_limits<double>::infinity();
  double best_distance = std::numeric_limits<double>::infinity();
  for (int s = 0; s < options.seeds; ++s) {
    Eigen::VectorXd q = seedConfiguration(s, q_current, joints, options, lower, upper, rng);
    ++best.seeds_tried;
    const Eigen::VectorXd& e = solver.descend(q, lower, upper);
    const bool within = solver.within(e) && (q.array() >= lower.array()).all() &&
                        (q.array() <= upper.array()).all();
    const auto [position, angle] = worstErrors(e);
    const double residual = position + w * angle;
    const double distance = (q - q_current).norm();
    // The accepted solution nearest the current configuration (`accept` asked only of one that
    // would be nearer).
    if (within && (!best.success || distance < best_distance) && (!accept || accept(q))) {
      {
        best.success = true;
        best.q = q;
        best.position_error_m = position;
        best.angle_error_rad = angle;
        best_distance = distance;
      }
    } else if (!best.success && residual < best_residual) {
      best.q = q;  // no solution yet: the smallest residual so far
      best.position_error_m = position;
      best.angle_error_rad = angle;
      best_residual = residual;
    }
  }
  return best;
}

}  // namespace cast::planning
