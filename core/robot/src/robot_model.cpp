#include "cast/robot/robot_model.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace cast::robot {

std::string_view jointTypeName(JointType type) {
  switch (type) {
    case JointType::kRevolute: return "revolute";
    case JointType::kContinuous: return "continuous";
    case JointType::kPrismatic: return "prismatic";
    case JointType::kFixed: return "fixed";
  }
  return "unknown";
}

RobotModel::RobotModel(std::string name, std::vector<Link> links, std::vector<Joint> joints,
                       std::vector<Group> groups, std::vector<Tool> tools,
                       std::vector<Cable> cables, Semantics semantics)
    : name_(std::move(name)),
      links_(std::move(links)),
      joints_(std::move(joints)),
      groups_(std::move(groups)),
      tools_(std::move(tools)),
      cables_(std::move(cables)),
      semantics_(std::move(semantics)) {
  // The loader establishes these; a violation is a programming error, not bad input.
  if (links_.empty() || links_[0].parent_joint != -1) {
    throw std::logic_error("RobotModel: link 0 must be the root");
  }
  for (std::size_t l = 1; l < links_.size(); ++l) {
    const int j = links_[l].parent_joint;
    if (j < 0 || j >= static_cast<int>(joints_.size()) ||
        joints_[j].child_link != static_cast<int>(l) ||
        joints_[j].parent_link >= static_cast<int>(l)) {
      throw std::logic_error("RobotModel: links must be ordered parents before children");
    }
  }
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    Joint& joint = joints_[j];
    joint.origin_is_translation = joint.X_PJ.linear() == Eigen::Matrix3d::Identity();
    joint.axis_index = -1;
    for (int k = 0; k < 3; ++k) {
      if (joint.axis_J == Eigen::Vector3d::Unit(k)) joint.axis_index = k;
    }
    if (joints_[j].actuated()) {
      if (joints_[j].q_index != static_cast<int>(actuated_.size())) {
        throw std::logic_error("RobotModel: stacked indices must follow the joint order");
      }
      actuated_.push_back(static_cast<int>(j));
    }
  }
  motion_slots_ = static_cast<int>(actuated_.size());
  for (Joint& joint : joints_) {
    if (joint.actuated()) {
      joint.motion_slot = joint.q_index;
    } else if (joint.moves()) {
      if (joint.mimic_of < 0 || joint.mimic_of >= static_cast<int>(joints_.size()) ||
          !joints_[joint.mimic_of].actuated()) {
        throw std::logic_error("RobotModel: a mimic joint must follow an actuated joint");
      }
      joint.motion_slot = motion_slots_++;
    }
  }
  support_.resize(links_.size());
  motions_.resize(links_.size());
  for (std::size_t l = 1; l < links_.size(); ++l) {
    const Joint& joint = joints_[links_[l].parent_joint];
    support_[l] = support_[joint.parent_link];
    motions_[l] = motions_[joint.parent_link];
    if (!joint.moves()) continue;
    const bool mimic = joint.mimic_of >= 0;
    const int q = mimic ? joints_[joint.mimic_of].q_index : joint.q_index;
    if (std::find(support_[l].begin(), support_[l].end(), q) != support_[l].end()) {
      throw std::logic_error("RobotModel: a mimic joint below its own leader");
    }
    support_[l].push_back(q);
    motions_[l].push_back({q, joint.motion_slot, mimic ? joint.mimic_multiplier : 1.0});
  }
}

std::optional<int> RobotModel::findLink(std::string_view name) const {
  for (std::size_t i = 0; i < links_.size(); ++i) {
    if (links_[i].name == name) return static_cast<int>(i);
  }
  return std::nullopt;
}

std::optional<int> RobotModel::findJoint(std::string_view name) const {
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    if (joints_[i].name == name) return static_cast<int>(i);
  }
  return std::nullopt;
}

const Group* RobotModel::findGroup(std::string_view name) const {
  for (const Group& group : groups_) {
    if (group.name == name) return &group;
  }
  return nullptr;
}

const Tool* RobotModel::findToolOfGroup(std::string_view group) const {
  for (const Tool& tool : tools_) {
    if (tool.group == group) return &tool;
  }
  return nullptr;
}

Eigen::VectorXd RobotModel::lowerLimits() const {
  Eigen::VectorXd lower(dof());
  for (int i = 0; i < dof(); ++i) lower[i] = actuatedJoint(i).limits.lower;
  return lower;
}

Eigen::VectorXd RobotModel::upperLimits() const {
  Eigen::VectorXd upper(dof());
  for (int i = 0; i < dof(); ++i) upper[i] = actuatedJoint(i).limits.upper;
  return upper;
}

bool RobotModel::withinLimits(const Eigen::Ref<const Eigen::VectorXd>& q) const {
  if (q.size() != dof()) return false;
  for (int i = 0; i < dof(); ++i) {
    const JointLimits& limits = actuatedJoint(i).limits;
    if (!std::isfinite(q[i]) || q[i] < limits.lower || q[i] > limits.upper) return false;
  }
  return true;
}

const NamedState* RobotModel::findNamedState(std::string_view group, std::string_view name) const {
  for (const NamedState& state : semantics_.named_states) {
    if (state.group == group && state.name == name) return &state;
  }
  return nullptr;
}

}  // namespace cast::robot
