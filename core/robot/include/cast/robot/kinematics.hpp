#pragma once
// Forward kinematics and analytic Jacobians of a RobotModel (free functions over an immutable
// model and a per-thread workspace, Pinocchio style).
//
// Call order: forwardKinematics(model, ws, q) first; every other function reads the poses it
// left in `ws` and must see the same model.
//
// Conventions. Frame notation: X_WL pose of link L in the world W, p_WQ point Q in W, J_WQ its
// Jacobian d p_WQ / d q. A frame Jacobian J_WL is 6 x dof with rows [angular; linear]: the
// angular velocity of L in W and the velocity of L's origin in W, V_WL = J_WL qdot (Drake's
// spatial-velocity order). Columns follow the stacked configuration; columns of joints that do
// not support the link are zero.

#include "cast/robot/robot_model.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <span>
#include <vector>

namespace cast::robot {

/// Working memory of the kinematics for one model; one per thread. Sized at construction, no
/// allocation afterwards.
class KinematicsWorkspace {
 public:
  explicit KinematicsWorkspace(const RobotModel& model);

  /// Pose of link `link` in the world after the last forwardKinematics().
  const Eigen::Isometry3d& X_WL(int link) const { return X_WL_[link]; }
  /// Axis of the joint in motion slot `slot` (Joint::motion_slot: the stacked index of an
  /// actuated joint), in the world (unit).
  const Eigen::Vector3d& axis_W(int slot) const { return axis_W_[slot]; }
  /// A point on the axis of that joint (its frame origin), in the world.
  const Eigen::Vector3d& origin_W(int slot) const { return origin_W_[slot]; }
  /// Whether that joint translates (else it rotates); a copy of the model's joint type.
  bool prismatic(int slot) const { return prismatic_[slot] != 0; }

 private:
  friend void forwardKinematics(const RobotModel&, KinematicsWorkspace&,
                                const Eigen::Ref<const Eigen::VectorXd>&);
  std::vector<Eigen::Isometry3d> X_WL_;
  std::vector<Eigen::Vector3d> axis_W_;
  std::vector<Eigen::Vector3d> origin_W_;
  std::vector<unsigned char> prismatic_;
};

/// Poses of every link for the stacked configuration q (size dof).
/// @throws std::invalid_argument when q has the wrong size ("expected 18 joint values, got 17").
void forwardKinematics(const RobotModel& model, KinematicsWorkspace& ws,
                       const Eigen::Ref<const Eigen::VectorXd>& q);

/// Frame Jacobian J_WL (6 x dof, [angular; linear] of L's origin), written into J_WL.
/// @pre J_WL is 6 x dof.
void frameJacobian(const RobotModel& model, const KinematicsWorkspace& ws, int link,
                   Eigen::Ref<Eigen::Matrix<double, 6, Eigen::Dynamic>> J_WL);

/// Jacobian J_WQ (3 x dof) of the point Q fixed on `link` at p_LQ (link frame).
/// @pre J_WQ is 3 x dof.
void pointJacobian(const RobotModel& model, const KinematicsWorkspace& ws, int link,
                   const Eigen::Vector3d& p_LQ, Eigen::Ref<Eigen::Matrix3Xd> J_WQ);

/// A point fixed on a link, in that link's frame.
struct LinkPoint {
  int link = -1;
  Eigen::Vector3d p_LQ = Eigen::Vector3d::Zero();
};

/// A fixed set of points on links (e.g. all sphere centres of a robot), prepared once so that
/// computePointKinematics() can evaluate all of them in one pass. Each point's Jacobian is kept
/// compact: only the columns of its link's supporting joints (RobotModel::supportingJoints).
class PointSet {
 public:
  /// @throws std::invalid_argument naming the point when a link index is out of range.
  PointSet(const RobotModel& model, std::vector<LinkPoint> points);

  std::size_t size() const { return points_.size(); }
  std::span<const LinkPoint> points() const { return points_; }
  /// First compact Jacobian column of point k.
  int columnOffset(std::size_t k) const { return offsets_[k]; }
  /// Total number of compact columns.
  int totalColumns() const { return offsets_.back(); }

 private:
  std::vector<LinkPoint> points_;
  std::vector<int> offsets_;  // size() + 1 prefix sums of support sizes
};

/// Results of computePointKinematics for one PointSet; one per thread.
struct PointKinematics {
  explicit PointKinematics(const PointSet& set);

  /// 3 x N: positions p_WQ of the points.
  Eigen::Matrix3Xd p_WQ;
  /// 3 x PointSet::totalColumns(): point k's Jacobian occupies columns
  /// [columnOffset(k), columnOffset(k+1)), one per entry of supportingJoints(link), same order.
  Eigen::Matrix3Xd J_WQ_compact;
};

/// Positions and, when `jacobians` is true, compact Jacobians of every point of `set` (the
/// Jacobians are left as they were otherwise: an error-only evaluation needs none).
/// @pre forwardKinematics ran on `ws`; `out` was built for `set`.
void computePointKinematics(const RobotModel& model, const KinematicsWorkspace& ws,
                            const PointSet& set, PointKinematics& out, bool jacobians = true);

/// Point k's Jacobian expanded to dense 3 x dof (zeros in non-supporting columns).
Eigen::Matrix3Xd denseJacobian(const RobotModel& model, const PointSet& set,
                               const PointKinematics& kin, std::size_t k);

}  // namespace cast::robot
