#pragma once
// Shared fixtures: the bar_lab model, random configurations within limits.

#include "cast/robot/builtin_robots.hpp"
#include "cast/robot/robot_model.hpp"

#include <Eigen/Core>

#include <memory>
#include <random>

namespace cast::testing {

inline std::shared_ptr<const robot::RobotModel> barLab() {
  static const std::shared_ptr<const robot::RobotModel> model = robot::loadBuiltinRobot("bar_lab");
  return model;
}

/// Uniform within the joint limits of `model`.
inline Eigen::VectorXd randomConfiguration(const robot::RobotModel& model, std::mt19937& rng) {
  Eigen::VectorXd q(model.dof());
  for (int i = 0; i < model.dof(); ++i) {
    const robot::JointLimits& limits = model.actuatedJoint(i).limits;
    q[i] = std::uniform_real_distribution<double>(limits.lower, limits.upper)(rng);
  }
  return q;
}

}  // namespace cast::testing
