#pragma once
// The collision and limit costs of GPMP2 (Mukadam et al. 2018, section 5.1), each a hinge that is
// zero in the free region and grows linearly inside the safety margin:
//  - ObstacleCost: for obstacle-facing sphere k with radius r_k and centre c_k(q) the hinge
//    h_k = max(0, r_k + epsilon - d(c_k)), d the field's signed distance less its interpolation
//    bound (so interpolation never hides an obstacle).
//  - SelfCollisionCost: for sphere pairs (s, t) of allowed link pairs the hinge
//    h_st = max(0, r_s + r_t + epsilon - |c_s - c_t|); a pair of links whose bounding spheres are
//    farther apart than the margin costs nothing (broad phase).
//  Residuals are grouped per link (obstacle: the sphere's link; self: the pair's first link):
//  e_l = sqrt(sum of h^2 over the group), so |e|^2 equals GPMP2's per-sphere sum of squared
//  hinges while the residual (and every Jacobian block the optimizer handles) has one row per
//  link instead of one per sphere; J_l = sum(h grad h) / e_l (0 when the group is inactive).
//  - JointLimitCost: e_i = q_i - clamp(q_i, lower_i + margin, upper_i - margin).

#include "cast/costs/collision_model.hpp"
#include "cast/costs/configuration_cost.hpp"
#include "cast/geometry/distance_field.hpp"

#include <memory>

namespace cast::costs {

class ObstacleCost final : public ConfigurationCost {
 public:
  ObstacleCost(std::shared_ptr<const RobotCollisionModel> model,
               std::shared_ptr<const geometry::DistanceField> field, double epsilon);
  double epsilon() const { return epsilon_; }
  const std::shared_ptr<const geometry::DistanceField>& field() const { return field_; }
  int dim() const override { return static_cast<int>(rows_.size()); }
  int dof() const override { return model_->robot().dof(); }
  void evaluate(const graph::StateRef& q, Eigen::Ref<Eigen::VectorXd> e, graph::BlockRef* J,
                graph::Workspace* workspace) const override;
  bool zeroRegion(const graph::StateRef& q, graph::Workspace* workspace,
                  Eigen::Ref<Eigen::VectorXd> weights) const override;

 private:
  std::shared_ptr<const RobotCollisionModel> model_;
  std::shared_ptr<const geometry::DistanceField> field_;
  double epsilon_;
  std::vector<std::vector<int>> rows_;  // per residual row: its obstacle spheres
  std::vector<int> row_link_;           // per row: its link
  std::vector<double> row_reach_;       // per row: its farthest centre from the link's bound centre
  std::vector<double> row_radius_;      // per row: its largest sphere
};

class SelfCollisionCost final : public ConfigurationCost {
 public:
  SelfCollisionCost(std::shared_ptr<const RobotCollisionModel> model, double epsilon);
  double epsilon() const { return epsilon_; }
  int dim() const override { return static_cast<int>(rows_.size()); }
  int dof() const override { return model_->robot().dof(); }
  void evaluate(const graph::StateRef& q, Eigen::Ref<Eigen::VectorXd> e, graph::BlockRef* J,
                graph::Workspace* workspace) const override;
  bool zeroRegion(const graph::StateRef& q, graph::Workspace* workspace,
                  Eigen::Ref<Eigen::VectorXd> weights) const override;

 private:
  std::shared_ptr<const RobotCollisionModel> model_;
  double epsilon_;
  std::vector<std::vector<int>> rows_;  // per residual row: its link pairs
  // Per link pair: how fast each joint can close its gap (m per m or rad; robot::MotionBounds).
  std::vector<std::vector<robot::MotionBounds::Term>> pair_terms_;
};

class JointLimitCost final : public ConfigurationCost {
 public:
  /// @throws std::invalid_argument if a margin leaves an empty range.
  JointLimitCost(const robot::RobotModel& model, double margin);
  int dim() const override { return static_cast<int>(lower_.size()); }
  int dof() const override { return static_cast<int>(lower_.size()); }
  void evaluate(const graph::StateRef& q, Eigen::Ref<Eigen::VectorXd> e, graph::BlockRef* J,
                graph::Workspace* workspace) const override;
  bool zeroRegion(const graph::StateRef& q, graph::Workspace* workspace,
                  Eigen::Ref<Eigen::VectorXd> weights) const override;

 private:
  Eigen::VectorXd lower_;
  Eigen::VectorXd upper_;
};

}  // namespace cast::costs
