#pragma once
// The collision and limit costs of GPMP2 (Mukadam et al. 2018, section 5.1), each a hinge that is
// zero in the free region and grows linearly inside the safety margin:
//  - ObstacleCost: one residual per obstacle-facing sphere k with radius r_k and centre c_k(q),
//    e_k = max(0, r_k + epsilon - d(c_k)) with d the field's signed distance less its
//    interpolation bound (so interpolation never hides an obstacle); J_k = -grad d^T J_ck.
//  - SelfCollisionCost: one residual per allowed link pair, the sum over its sphere pairs (s, t)
//    of max(0, r_s + r_t + epsilon - |c_s - c_t|); a pair of links whose bounding spheres are
//    farther apart than that costs nothing (broad phase).
//  - JointLimitCost: e_i = q_i - clamp(q_i, lower_i + margin, upper_i - margin).

#include "cast/costs/collision_model.hpp"
#include "cast/costs/configuration_cost.hpp"
#include "cast/geometry/distance_field.hpp"

#include <memory>

namespace cast::costs {

class ObstacleCost final : public ConfigurationCost {
 public:
  ObstacleCost(std::shared_ptr<const RobotCollisionModel> model,
               std::shared_ptr<const geometry::DistanceField> field,
               std::shared_ptr<KinematicsPool> pool, double epsilon);
  int dim() const override { return static_cast<int>(model_->obstacleSpheres().size()); }
  int dof() const override { return model_->robot().dof(); }
  void evaluate(const Eigen::VectorXd& q, Eigen::Ref<Eigen::VectorXd> e, Eigen::MatrixXd* J,
                int thread) const override;

 private:
  std::shared_ptr<const RobotCollisionModel> model_;
  std::shared_ptr<const geometry::DistanceField> field_;
  std::shared_ptr<KinematicsPool> pool_;
  double epsilon_;
};

class SelfCollisionCost final : public ConfigurationCost {
 public:
  SelfCollisionCost(std::shared_ptr<const RobotCollisionModel> model,
                    std::shared_ptr<KinematicsPool> pool, double epsilon);
  int dim() const override { return static_cast<int>(model_->pairs().size()); }
  int dof() const override { return model_->robot().dof(); }
  void evaluate(const Eigen::VectorXd& q, Eigen::Ref<Eigen::VectorXd> e, Eigen::MatrixXd* J,
                int thread) const override;

 private:
  std::shared_ptr<const RobotCollisionModel> model_;
  std::shared_ptr<KinematicsPool> pool_;
  double epsilon_;
};

class JointLimitCost final : public ConfigurationCost {
 public:
  /// @throws std::invalid_argument if a margin leaves an empty range.
  JointLimitCost(const robot::RobotModel& model, double margin);
  int dim() const override { return static_cast<int>(lower_.size()); }
  int dof() const override { return static_cast<int>(lower_.size()); }
  void evaluate(const Eigen::VectorXd& q, Eigen::Ref<Eigen::VectorXd> e, Eigen::MatrixXd* J,
                int thread) const override;

 private:
  Eigen::VectorXd lower_;
  Eigen::VectorXd upper_;
};

}  // namespace cast::costs
