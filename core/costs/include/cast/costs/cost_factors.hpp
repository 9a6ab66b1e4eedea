#pragma once
// The two adapters that put a ConfigurationCost into the factor graph over states x = [q; qdot]:
//  - UnaryCostFactor at a support state: e = c(q_i), H = [J, 0];
//  - InterpolatedCostFactor between support states i and i+1 at tau (GPMP2 eq. 25):
//    q(tau) = lambda00 q_i + lambda01 qdot_i + psi00 q_j + psi01 qdot_j, e = c(q(tau)),
//    H_i = [lambda00 J, lambda01 J], H_j = [psi00 J, psi01 J].
// And the velocity-limit hinge on a support state: e = qdot - clamp(qdot, -v_max, v_max).

#include "cast/costs/configuration_cost.hpp"
#include "cast/gp/gp_prior.hpp"
#include "cast/graph/factor.hpp"

#include <memory>

namespace cast::costs {

class UnaryCostFactor final : public graph::UnaryFactor {
 public:
  /// @throws std::invalid_argument if the noise's size is not the cost's.
  UnaryCostFactor(std::shared_ptr<const ConfigurationCost> cost, int key,
                  std::shared_ptr<const graph::NoiseModel> noise);

 private:
  void evaluateError(const graph::StateRef& x, Eigen::Ref<Eigen::VectorXd> e, graph::BlockRef* H_x,
                     const graph::EvalContext& ctx) const override;
  bool zeroRegionAt(const graph::StateRef& x, const graph::EvalContext& ctx,
                    Eigen::Ref<Eigen::VectorXd> weights) const override;

  std::shared_ptr<const ConfigurationCost> cost_;
};

class InterpolatedCostFactor final : public graph::BinaryFactor {
 public:
  /// @throws std::invalid_argument if the noise's size is not the cost's.
  InterpolatedCostFactor(std::shared_ptr<const ConfigurationCost> cost, int key_i, int key_j,
                         const gp::GpInterpolation& interpolation,
                         std::shared_ptr<const graph::NoiseModel> noise);

 private:
  void evaluateError(const graph::StateRef& x_i, const graph::StateRef& x_j,
                     Eigen::Ref<Eigen::VectorXd> e, graph::BlockRef* H_i, graph::BlockRef* H_j,
                     const graph::EvalContext& ctx) const override;
  bool zeroRegionAt(const graph::StateRef& x_i, const graph::StateRef& x_j,
                    const graph::EvalContext& ctx,
                    Eigen::Ref<Eigen::VectorXd> weights) const override;
  // q(tau) into the evaluation's configuration buffer (or `local`, made when it has none).
  Eigen::Ref<Eigen::VectorXd> interpolate(const graph::StateRef& x_i, const graph::StateRef& x_j,
                                          const graph::EvalContext& ctx,
                                          Eigen::VectorXd& local) const;

  std::shared_ptr<const ConfigurationCost> cost_;
  gp::GpInterpolation interpolation_;
};

class VelocityLimitFactor final : public graph::UnaryFactor {
 public:
  /// `v_max` per joint (> 0). @throws std::invalid_argument otherwise.
  VelocityLimitFactor(int key, Eigen::VectorXd v_max,
                      std::shared_ptr<const graph::NoiseModel> noise);

 private:
  void evaluateError(const graph::StateRef& x, Eigen::Ref<Eigen::VectorXd> e, graph::BlockRef* H_x,
                     const graph::EvalContext& ctx) const override;
  bool zeroRegionAt(const graph::StateRef& x, const graph::EvalContext& ctx,
                    Eigen::Ref<Eigen::VectorXd> weights) const override;

  Eigen::VectorXd v_max_;
};

}  // namespace cast::costs
