#include "cast/cable/cable_simulation.hpp"

#include "link_tree.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace cast::cable {

const char* startBowName(StartBow start) { return start == StartBow::kDown ? "down" : "up"; }

CableSimulator::CableSimulator(std::shared_ptr<const robot::RobotModel> model,
                               const robot::RobotSpheres& spheres,
                               std::vector<std::pair<int, int>> pairs, int cable,
                               XpbdSettings settings)
    : model_(std::move(model)), cable_(cable), settings_(std::move(settings)) {
  if (cable < 0 || cable >= static_cast<int>(model_->cables().size())) {
    throw std::invalid_argument("cable index " + std::to_string(cable) +
                                " out of range: " + model_->name() + " has " +
                                std::to_string(model_->cables().size()) + " cables");
  }
  const int frame = this->cable().frame_link;
  for (const robot::LinkSphere& sphere : spheres.spheres()) {
    if (atOrBelow(*model_, sphere.link, frame)) obstacles_.push_back(sphere);
  }
  for (const auto& [a, b] : pairs) {
    if (!atOrBelow(*model_, a, frame) || !atOrBelow(*model_, b, frame)) continue;
    for (std::size_t i = 0; i < obstacles_.size(); ++i) {
      if (obstacles_[i].link != a) continue;
      for (std::size_t j = 0; j < obstacles_.size(); ++j) {
        if (obstacles_[j].link == b)
          sphere_pairs_.emplace_back(static_cast<int>(i), static_cast<int>(j));
      }
    }
  }
}

RodParameters CableSimulator::rod() const {
  const robot::Cable& c = cable();
  return {c.rest_length_m, c.radius_m, c.mass_per_m_kg, c.bending_stiffness_Nm2};
}

Eigen::VectorXd CableSimulator::configuration(const Eigen::VectorXd& inputs) const {
  const robot::Cable& c = cable();
  if (inputs.size() != static_cast<Eigen::Index>(c.inputs.size())) {
    throw std::invalid_argument("cable '" + c.name + "' expects " +
                                std::to_string(c.inputs.size()) + " input values, got " +
                                std::to_string(inputs.size()));
  }
  Eigen::VectorXd q(model_->dof());
  for (int i = 0; i < model_->dof(); ++i) {
    const robot::JointLimits& limits = model_->actuatedJoint(i).limits;
    q[i] = std::clamp(0.0, limits.lower, limits.upper);
  }
  for (std::size_t k = 0; k < c.inputs.size(); ++k)
    q[c.inputs[k]] = inputs[static_cast<Eigen::Index>(k)];
  return q;
}

bool CableSimulator::selfColliding(const Eigen::VectorXd& inputs,
                                   robot::KinematicsWorkspace& ws) const {
  robot::forwardKinematics(*model_, ws, configuration(inputs));
  for (const auto& [i, j] : sphere_pairs_) {
    const robot::LinkSphere& a = obstacles_[i];
    const robot::LinkSphere& b = obstacles_[j];
    const Eigen::Vector3d p_a = ws.X_WL(a.link) * a.sphere.center;
    const Eigen::Vector3d p_b = ws.X_WL(b.link) * b.sphere.center;
    if ((p_a - p_b).norm() < a.sphere.radius + b.sphere.radius) return true;
  }
  return false;
}

bool CableSimulator::attachmentInsideArm(const Eigen::VectorXd& inputs,
                                         robot::KinematicsWorkspace& ws) const {
  robot::forwardKinematics(*model_, ws, configuration(inputs));
  const robot::Cable& c = cable();
  const Eigen::Vector3d p_a = ws.X_WL(c.link_a) * c.p_a;
  const Eigen::Vector3d p_b = ws.X_WL(c.link_b) * c.p_b;
  for (const robot::LinkSphere& sphere : obstacles_) {
    const Eigen::Vector3d center = ws.X_WL(sphere.link) * sphere.sphere.center;
    if (sphere.link != c.link_a && (p_a - center).norm() < sphere.sphere.radius) return true;
    if (sphere.link != c.link_b && (p_b - center).norm() < sphere.sphere.radius) return true;
  }
  return false;
}

CableRest CableSimulator::rest(const Eigen::VectorXd& inputs, robot::KinematicsWorkspace& ws,
                               StartBow start) const {
  robot::forwardKinematics(*model_, ws, configuration(inputs));
  const robot::Cable& c = cable();
  const Eigen::Vector3d p_a = ws.X_WL(c.link_a) * c.p_a;
  const Eigen::Vector3d p_b = ws.X_WL(c.link_b) * c.p_b;
  std::vector<geometry::Sphere> obstacles;
  obstacles.reserve(obstacles_.size());
  for (const robot::LinkSphere& sphere : obstacles_) {
    obstacles.push_back({ws.X_WL(sphere.link) * sphere.sphere.center, sphere.sphere.radius});
  }
  const RodParameters parameters = rod();
  const Eigen::Vector3d g = settings_.gravity;
  const Eigen::Vector3d bracket_side = (ws.X_WL(c.link_a).linear() * c.p_a).normalized();
  const double sign = start == StartBow::kDown ? 1.0 : -1.0;
  const Eigen::Vector3d bow = sign * (g + 0.1 * g.norm() * bracket_side);
  const Eigen::Matrix3Xd initial =
      initialRodShape(parameters, p_a, p_b, bow, settings_.particles);
  CableRest result;
  result.rod = relaxRod(parameters, p_a, p_b, obstacles, settings_, initial);
  const Eigen::Isometry3d X_FW = ws.X_WL(c.frame_link).inverse();
  result.chain_F = X_FW * result.rod.points;
  for (const geometry::Sphere& sphere : obstacles) {
    const double r = sphere.radius;
    if ((p_a - sphere.center).norm() < r || (p_b - sphere.center).norm() < r) continue;
    for (Eigen::Index k = 0; k < result.rod.points.cols() && !result.inside_arm; ++k) {
      result.inside_arm = (result.rod.points.col(k) - sphere.center).norm() < r;
    }
  }
  return result;
}

}  // namespace cast::cable
