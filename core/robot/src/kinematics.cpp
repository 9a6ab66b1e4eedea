#include "cast/robot/kinematics.hpp"

#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace cast::robot {
namespace {

// Column of a Jacobian of point p_WQ for one supporting motion: a revolute joint moves Q with
// a x (p_WQ - o), a prismatic one with a, times the motion's rate (a mimic's multiplier).
Eigen::Vector3d pointColumn(const KinematicsWorkspace& ws, const RobotModel::Motion& motion,
                            const Eigen::Vector3d& p_WQ) {
  const Eigen::Vector3d& a = ws.axis_W(motion.slot);
  if (ws.prismatic(motion.slot)) return motion.scale * a;
  return motion.scale * a.cross(p_WQ - ws.origin_W(motion.slot));
}

}  // namespace

KinematicsWorkspace::KinematicsWorkspace(const RobotModel& model)
    : X_WL_(model.links().size(), Eigen::Isometry3d::Identity()),
      axis_W_(model.motionSlots(), Eigen::Vector3d::Zero()),
      origin_W_(model.motionSlots(), Eigen::Vector3d::Zero()),
      prismatic_(static_cast<std::size_t>(model.motionSlots())) {
  for (const Joint& joint : model.joints()) {
    if (joint.moves()) prismatic_[joint.motion_slot] = joint.type == JointType::kPrismatic;
  }
}

void forwardKinematics(const RobotModel& model, KinematicsWorkspace& ws,
                       const Eigen::Ref<const Eigen::VectorXd>& q) {
  if (q.size() != model.dof()) {
    throw std::invalid_argument("expected " + std::to_string(model.dof()) + " joint values, got " +
                                std::to_string(q.size()));
  }
  const std::span<const Link> links = model.links();
  const std::span<const Joint> joints = model.joints();
  for (std::size_t l = 1; l < links.size(); ++l) {
    const Joint& joint = joints[links[l].parent_joint];
    const Eigen::Isometry3d& X_WP = ws.X_WL_[joint.parent_link];
    Eigen::Isometry3d& X_WL = ws.X_WL_[l];
    // X_WJ = X_WP X_PJ, the joint frame before its motion; most URDF origins are translations.
    X_WL.translation() = X_WP.translation() + X_WP.linear() * joint.X_PJ.translation();
    if (joint.origin_is_translation) {
      X_WL.linear() = X_WP.linear();
    } else {
      X_WL.linear().noalias() = X_WP.linear() * joint.X_PJ.linear();
    }
    if (!joint.moves()) continue;
    const double value =
        joint.mimic_of < 0
            ? q[joint.q_index]
            : joint.mimic_multiplier * q[joints[joint.mimic_of].q_index] + joint.mimic_offset;
    const Eigen::Vector3d axis_W = X_WL.linear() * joint.axis_J;
    ws.axis_W_[joint.motion_slot] = axis_W;
    ws.origin_W_[joint.motion_slot] = X_WL.translation();
    if (joint.type == JointType::kPrismatic) {
      X_WL.translation() += value * axis_W;
    } else if (joint.axis_index >= 0) {
      // Rotation about a coordinate axis k: the other two columns turn in their plane.
      const double c = std::cos(value);
      const double s = std::sin(value);
      const int a = (joint.axis_index + 1) % 3;
      const int b = (joint.axis_index + 2) % 3;
      const Eigen::Vector3d col_a = X_WL.linear().col(a);
      const Eigen::Vector3d col_b = X_WL.linear().col(b);
      X_WL.linear().col(a) = c * col_a + s * col_b;
      X_WL.linear().col(b) = c * col_b - s * col_a;
    } else {
      const Eigen::Matrix3d R = X_WL.linear();
      X_WL.linear().noalias() = R * Eigen::AngleAxisd(value, joint.axis_J).toRotationMatrix();
    }
  }
}

void frameJacobian(const RobotModel& model, const KinematicsWorkspace& ws, int link,
                   Eigen::Ref<Eigen::Matrix<double, 6, Eigen::Dynamic>> J_WL) {
  J_WL.setZero();
  const Eigen::Vector3d& p_WL = ws.X_WL(link).translation();
  for (const RobotModel::Motion& motion : model.supportingMotions(link)) {
    if (!ws.prismatic(motion.slot)) {
      J_WL.col(motion.q).head<3>() = motion.scale * ws.axis_W(motion.slot);
    }
    J_WL.col(motion.q).tail<3>() = pointColumn(ws, motion, p_WL);
  }
}

void pointJacobian(const RobotModel& model, const KinematicsWorkspace& ws, int link,
                   const Eigen::Vector3d& p_LQ, Eigen::Ref<Eigen::Matrix3Xd> J_WQ) {
  J_WQ.setZero();
  const Eigen::Vector3d p_WQ = ws.X_WL(link) * p_LQ;
  for (const RobotModel::Motion& motion : model.supportingMotions(link)) {
    J_WQ.col(motion.q) = pointColumn(ws, motion, p_WQ);
  }
}

PointSet::PointSet(const RobotModel& model, std::vector<LinkPoint> points)
    : points_(std::move(points)) {
  offsets_.reserve(points_.size() + 1);
  offsets_.push_back(0);
  const int link_count = static_cast<int>(model.links().size());
  for (std::size_t k = 0; k < points_.size(); ++k) {
    const int link = points_[k].link;
    if (link < 0 || link >= link_count) {
      throw std::invalid_argument("point " + std::to_string(k) + ": link index " +
                                  std::to_string(link) + " out of range [0, " +
                                  std::to_string(link_count) + ")");
    }
    offsets_.push_back(offsets_.back() + static_cast<int>(model.supportingJoints(link).size()));
  }
}

PointKinematics::PointKinematics(const PointSet& set)
    : p_WQ(3, static_cast<Eigen::Index>(set.size())), J_WQ_compact(3, set.totalColumns()) {
  p_WQ.setZero();
  J_WQ_compact.setZero();
}

void computePointKinematics(const RobotModel& model, const KinematicsWorkspace& ws,
                            const PointSet& set, PointKinematics& out, bool jacobians) {
  const std::span<const LinkPoint> points = set.points();
  for (std::size_t k = 0; k < points.size(); ++k) {
    const Eigen::Vector3d p_WQ = ws.X_WL(points[k].link) * points[k].p_LQ;
    out.p_WQ.col(static_cast<Eigen::Index>(k)) = p_WQ;
    if (!jacobians) continue;
    int column = set.columnOffset(k);
    for (const RobotModel::Motion& motion : model.supportingMotions(points[k].link)) {
      out.J_WQ_compact.col(column++) = pointColumn(ws, motion, p_WQ);
    }
  }
}

Eigen::Matrix3Xd denseJacobian(const RobotModel& model, const PointSet& set,
                               const PointKinematics& kin, std::size_t k) {
  Eigen::Matrix3Xd J = Eigen::Matrix3Xd::Zero(3, model.dof());
  int column = set.columnOffset(k);
  for (int q : model.supportingJoints(set.points()[k].link)) {
    J.col(q) = kin.J_WQ_compact.col(column++);
  }
  return J;
}

}  // namespace cast::robot
