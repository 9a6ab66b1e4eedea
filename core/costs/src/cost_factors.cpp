#include "cast/costs/cost_factors.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace cast::costs {

UnaryCostFactor::UnaryCostFactor(std::shared_ptr<const ConfigurationCost> cost, int key,
                                 std::shared_ptr<const graph::NoiseModel> noise)
    : graph::Factor({key}, std::move(noise)), cost_(std::move(cost)) {
  if (cost_->dim() != dim()) throw std::invalid_argument("UnaryCostFactor: noise size != cost");
}

Eigen::VectorXd UnaryCostFactor::error(const graph::Values& values, std::vector<Eigen::MatrixXd>* H,
                                       const graph::EvalContext& ctx) const {
  const Eigen::VectorXd& x = values[keys()[0]];
  const int d = cost_->dof();
  Eigen::VectorXd e(cost_->dim());
  if (H == nullptr) {
    cost_->evaluate(x.head(d), e, nullptr, ctx.thread);
    return e;
  }
  Eigen::MatrixXd J;
  cost_->evaluate(x.head(d), e, &J, ctx.thread);
  (*H)[0].leftCols(d) = J;
  (*H)[0].rightCols(x.size() - d).setZero();
  return e;
}

bool UnaryCostFactor::zeroRegion(const graph::Values& values, const graph::EvalContext& ctx,
                                 Eigen::Ref<Eigen::VectorXd> weights) const {
  const int d = cost_->dof();
  weights.tail(weights.size() - d).setZero();  // the velocities do not enter
  return cost_->zeroRegion(values[keys()[0]].head(d), ctx.thread, weights.head(d));
}

InterpolatedCostFactor::InterpolatedCostFactor(std::shared_ptr<const ConfigurationCost> cost,
                                               int key_i, int key_j,
                                               const gp::GpInterpolation& interpolation,
                                               std::shared_ptr<const graph::NoiseModel> noise)
    : graph::Factor({key_i, key_j}, std::move(noise)),
      cost_(std::move(cost)),
      interpolation_(interpolation) {
  if (cost_->dim() != dim()) {
    throw std::invalid_argument("InterpolatedCostFactor: noise size != cost");
  }
}

Eigen::VectorXd InterpolatedCostFactor::error(const graph::Values& values,
                                              std::vector<Eigen::MatrixXd>* H,
                                              const graph::EvalContext& ctx) const {
  const Eigen::VectorXd& x_i = values[keys()[0]];
  const Eigen::VectorXd& x_j = values[keys()[1]];
  const int d = cost_->dof();
  const Eigen::VectorXd q = interpolation_.configuration(x_i, x_j);
  Eigen::VectorXd e(cost_->dim());
  if (H == nullptr) {
    cost_->evaluate(q, e, nullptr, ctx.thread);
    return e;
  }
  Eigen::MatrixXd J;
  cost_->evaluate(q, e, &J, ctx.thread);
  const Eigen::Matrix2d& L = interpolation_.lambda;
  const Eigen::Matrix2d& P = interpolation_.psi;
  (*H)[0].leftCols(d) = L(0, 0) * J;
  (*H)[0].rightCols(d) = L(0, 1) * J;
  (*H)[1].leftCols(d) = P(0, 0) * J;
  (*H)[1].rightCols(d) = P(0, 1) * J;
  return e;
}

bool InterpolatedCostFactor::zeroRegion(const graph::Values& values, const graph::EvalContext& ctx,
                                        Eigen::Ref<Eigen::VectorXd> weights) const {
  // Joint j of q(tau) moves by at most |lambda00| |dq_i,j| + |lambda01| |dqdot_i,j| +
  // |psi00| |dq_j,j| + |psi01| |dqdot_j,j|, so the cost's weights scaled by those gains bound
  // the same sum over the states' entries.
  const int d = cost_->dof();
  const Eigen::VectorXd q = interpolation_.configuration(values[keys()[0]], values[keys()[1]]);
  Eigen::VectorXd w(d);
  if (!cost_->zeroRegion(q, ctx.thread, w)) return false;
  const Eigen::Matrix2d& L = interpolation_.lambda;
  const Eigen::Matrix2d& P = interpolation_.psi;
  const double gains[] = {std::abs(L(0, 0)), std::abs(L(0, 1)), std::abs(P(0, 0)),
                          std::abs(P(0, 1))};
  for (int part = 0; part < 4; ++part) weights.segment(part * d, d) = gains[part] * w;
  return true;
}

bool VelocityLimitFactor::zeroRegion(const graph::Values& values, const graph::EvalContext&,
                                     Eigen::Ref<Eigen::VectorXd> weights) const {
  // Each joint's velocity may move by its slack: the sum of the moves over the slacks <= 1
  // keeps every one within its own (shrunk by a relative 1e-9 against round-off, as for the
  // joint limits).
  const auto d = v_max_.size();
  const Eigen::VectorXd slack = v_max_ - values[keys()[0]].tail(d).cwiseAbs();
  if (!(slack.minCoeff() > 0.0)) return false;
  weights.head(weights.size() - d).setZero();
  weights.tail(d) = (1.0 + 1e-9) * slack.cwiseInverse();
  return true;
}

VelocityLimitFactor::VelocityLimitFactor(int key, Eigen::VectorXd v_max,
                                         std::shared_ptr<const graph::NoiseModel> noise)
    : graph::Factor({key}, std::move(noise)), v_max_(std::move(v_max)) {
  if (v_max_.size() != dim() || (v_max_.array() <= 0.0).any()) {
    throw std::invalid_argument("VelocityLimitFactor: need one positive limit per joint");
  }
}

Eigen::VectorXd VelocityLimitFactor::error(const graph::Values& values,
                                           std::vector<Eigen::MatrixXd>* H,
                                           const graph::EvalContext&) const {
  const Eigen::VectorXd& x = values[keys()[0]];
  const auto d = v_max_.size();
  const Eigen::VectorXd qdot = x.tail(d);
  const Eigen::VectorXd e = qdot - qdot.cwiseMax(-v_max_).cwiseMin(v_max_);
  if (H != nullptr) {
    (*H)[0].setZero();
    for (Eigen::Index i = 0; i < d; ++i) {
      if (qdot[i] > v_max_[i] || qdot[i] < -v_max_[i]) (*H)[0](i, d + i) = 1.0;
    }
  }
  return e;
}

}  // namespace cast::costs
