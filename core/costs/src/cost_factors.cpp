#include "cast/costs/cost_factors.hpp"

#include "cast/costs/collision_model.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace cast::costs {

UnaryCostFactor::UnaryCostFactor(std::shared_ptr<const ConfigurationCost> cost, int key,
                                 std::shared_ptr<const graph::NoiseModel> noise)
    : graph::UnaryFactor(key, std::move(noise)), cost_(std::move(cost)) {
  if (cost_->dim() != dim()) throw std::invalid_argument("UnaryCostFactor: noise size != cost");
}

void UnaryCostFactor::evaluateError(const graph::StateRef& x, Eigen::Ref<Eigen::VectorXd> e,
                                    graph::BlockRef* H_x, const graph::EvalContext& ctx) const {
  const int d = cost_->dof();
  if (H_x == nullptr) {
    cost_->evaluate(x.head(d), e, nullptr, ctx.workspace);
    return;
  }
  graph::BlockRef J = H_x->leftCols(d);
  cost_->evaluate(x.head(d), e, &J, ctx.workspace);
  H_x->rightCols(x.size() - d).setZero();
}

bool UnaryCostFactor::zeroRegionAt(const graph::StateRef& x, const graph::EvalContext& ctx,
                                   Eigen::Ref<Eigen::VectorXd> weights) const {
  const int d = cost_->dof();
  weights.tail(weights.size() - d).setZero();  // the velocities do not enter
  return cost_->zeroRegion(x.head(d), ctx.workspace, weights.head(d));
}

InterpolatedCostFactor::InterpolatedCostFactor(std::shared_ptr<const ConfigurationCost> cost,
                                               int key_i, int key_j,
                                               const gp::GpInterpolation& interpolation,
                                               std::shared_ptr<const graph::NoiseModel> noise)
    : graph::BinaryFactor(key_i, key_j, std::move(noise)),
      cost_(std::move(cost)),
      interpolation_(interpolation) {
  if (cost_->dim() != dim()) {
    throw std::invalid_argument("InterpolatedCostFactor: noise size != cost");
  }
}

Eigen::Ref<Eigen::VectorXd> InterpolatedCostFactor::interpolate(const graph::StateRef& x_i,
                                                                const graph::StateRef& x_j,
                                                                const graph::EvalContext& ctx,
                                                                Eigen::VectorXd& local) const {
  auto* workspace = dynamic_cast<CostWorkspace*>(ctx.workspace);
  Eigen::VectorXd& q = workspace != nullptr ? workspace->configuration() : local;
  q.resize(cost_->dof());  // no allocation when it has that size already
  interpolation_.configurationInto(x_i, x_j, q);
  return q;
}

void InterpolatedCostFactor::evaluateError(const graph::StateRef& x_i, const graph::StateRef& x_j,
                                           Eigen::Ref<Eigen::VectorXd> e, graph::BlockRef* H_i,
                                           graph::BlockRef* H_j,
                                           const graph::EvalContext& ctx) const {
  const int d = cost_->dof();
  Eigen::VectorXd local;
  const Eigen::Ref<Eigen::VectorXd> q = interpolate(x_i, x_j, ctx, local);
  if (H_i == nullptr) {
    cost_->evaluate(q, e, nullptr, ctx.workspace);
    return;
  }
  // J = d c / d q(tau), computed in place in H_j's first columns and then spread by the chain
  // rule: H_i = [lambda00 J, lambda01 J], H_j = [psi00 J, psi01 J].
  graph::BlockRef J = H_j->leftCols(d);
  cost_->evaluate(q, e, &J, ctx.workspace);
  const Eigen::Matrix2d& L = interpolation_.lambda;
  const Eigen::Matrix2d& P = interpolation_.psi;
  H_i->leftCols(d) = L(0, 0) * J;
  H_i->rightCols(d) = L(0, 1) * J;
  H_j->rightCols(d) = P(0, 1) * J;
  J *= P(0, 0);
}

bool InterpolatedCostFactor::zeroRegionAt(const graph::StateRef& x_i, const graph::StateRef& x_j,
                                          const graph::EvalContext& ctx,
                                          Eigen::Ref<Eigen::VectorXd> weights) const {
  // Joint j of q(tau) moves by at most |lambda00| |dq_i,j| + |lambda01| |dqdot_i,j| +
  // |psi00| |dq_j,j| + |psi01| |dqdot_j,j|, so the cost's weights scaled by those gains bound
  // the same sum over the states' entries.
  const int d = cost_->dof();
  Eigen::VectorXd local;
  const Eigen::Ref<Eigen::VectorXd> q = interpolate(x_i, x_j, ctx, local);
  auto w = weights.head(d);  // the cost's weights, then spread over the four parts
  if (!cost_->zeroRegion(q, ctx.workspace, w)) return false;
  const Eigen::Matrix2d& L = interpolation_.lambda;
  const Eigen::Matrix2d& P = interpolation_.psi;
  const double gains[] = {std::abs(L(0, 0)), std::abs(L(0, 1)), std::abs(P(0, 0)),
                          std::abs(P(0, 1))};
  for (int part = 3; part >= 0; --part) weights.segment(part * d, d) = gains[part] * w;
  return true;
}

VelocityLimitFactor::VelocityLimitFactor(int key, Eigen::VectorXd v_max,
                                         std::shared_ptr<const graph::NoiseModel> noise)
    : graph::UnaryFactor(key, std::move(noise)), v_max_(std::move(v_max)) {
  if (v_max_.size() != dim() || (v_max_.array() <= 0.0).any()) {
    throw std::invalid_argument("VelocityLimitFactor: need one positive limit per joint");
  }
}

void VelocityLimitFactor::evaluateError(const graph::StateRef& x, Eigen::Ref<Eigen::VectorXd> e,
                                        graph::BlockRef* H_x, const graph::EvalContext&) const {
  const auto d = v_max_.size();
  const auto qdot = x.tail(d);
  e = qdot - qdot.cwiseMax(-v_max_).cwiseMin(v_max_);
  if (H_x != nullptr) {
    H_x->setZero();
    for (Eigen::Index i = 0; i < d; ++i) {
      if (qdot[i] > v_max_[i] || qdot[i] < -v_max_[i]) (*H_x)(i, d + i) = 1.0;
    }
  }
}

bool VelocityLimitFactor::zeroRegionAt(const graph::StateRef& x, const graph::EvalContext&,
                                       Eigen::Ref<Eigen::VectorXd> weights) const {
  // Each joint's velocity may move by its slack: the sum of the moves over the slacks <= 1
  // keeps every one within its own (shrunk by a relative 1e-9 against round-off, as for the
  // joint limits).
  const auto d = v_max_.size();
  auto slack = weights.tail(d);
  slack = v_max_ - x.tail(d).cwiseAbs();
  if (!(slack.minCoeff() > 0.0)) return false;
  weights.head(weights.size() - d).setZero();
  slack = (1.0 + 1e-9) * slack.cwiseInverse();
  return true;
}

}  // namespace cast::costs
