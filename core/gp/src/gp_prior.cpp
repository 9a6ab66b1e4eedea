#include "cast/gp/gp_prior.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace cast::gp {
namespace {

void checkDensity(const Eigen::VectorXd& qc, double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt)) {
    throw std::invalid_argument("GP prior: dt must be positive and finite, got " +
                                std::to_string(dt));
  }
  if (qc.size() == 0) throw std::invalid_argument("GP prior: expected a density Qc per joint");
  for (Eigen::Index j = 0; j < qc.size(); ++j) {
    if (!(qc[j] > 0.0) || !std::isfinite(qc[j])) {
      throw std::invalid_argument("GP prior: Qc[" + std::to_string(j) +
                                  "] must be positive and finite, got " + std::to_string(qc[j]));
    }
  }
}

// The 2 x 2 per-joint blocks for unit density.
Eigen::Matrix2d phi2(double t) {
  return (Eigen::Matrix2d() << 1.0, t, 0.0, 1.0).finished();
}
Eigen::Matrix2d q2(double t) {
  return (Eigen::Matrix2d() << t * t * t / 3.0, t * t / 2.0, t * t / 2.0, t).finished();
}
Eigen::Matrix2d qinv2(double t) {
  return (Eigen::Matrix2d() << 12.0 / (t * t * t), -6.0 / (t * t), -6.0 / (t * t), 4.0 / t)
      .finished();
}

// Expands per-joint 2 x 2 blocks B_j (scaled by s_j) into the stacked (q, qdot) layout.
Eigen::MatrixXd expand(const Eigen::Matrix2d& block, const Eigen::VectorXd& scale) {
  const auto d = scale.size();
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(2 * d, 2 * d);
  for (Eigen::Index j = 0; j < d; ++j) {
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < 2; ++c) out(r * d + j, c * d + j) = scale[j] * block(r, c);
    }
  }
  return out;
}

}  // namespace

Eigen::MatrixXd transition(int dof, double dt) {
  return expand(phi2(dt), Eigen::VectorXd::Ones(dof));
}

Eigen::MatrixXd processCovariance(const Eigen::VectorXd& qc, double dt) {
  checkDensity(qc, dt);
  return expand(q2(dt), qc);
}

Eigen::MatrixXd processInformation(const Eigen::VectorXd& qc, double dt) {
  checkDensity(qc, dt);
  return expand(qinv2(dt), qc.cwiseInverse());
}

GpPriorFactor::GpPriorFactor(int key_i, int key_j, const Eigen::VectorXd& qc, double dt)
    : graph::BinaryFactor(key_i, key_j, graph::NoiseModel::information(processInformation(qc, dt))),
      dof_(static_cast<int>(qc.size())),
      dt_(dt) {}

void GpPriorFactor::evaluateError(const graph::StateRef& x_i, const graph::StateRef& x_j,
                                  Eigen::Ref<Eigen::VectorXd> e, graph::BlockRef* H_i,
                                  graph::BlockRef* H_j, const graph::EvalContext&) const {
  const auto d = dof_;
  e.head(d) = x_i.head(d) + dt_ * x_i.tail(d) - x_j.head(d);
  e.tail(d) = x_i.tail(d) - x_j.tail(d);
  if (H_i != nullptr) {
    H_i->setIdentity();  // Phi(dt)
    H_i->topRightCorner(d, d).diagonal().setConstant(dt_);
    H_j->setZero();
    H_j->diagonal().setConstant(-1.0);
  }
}

StatePriorFactor::StatePriorFactor(int key, Eigen::VectorXd target,
                                   std::shared_ptr<const graph::NoiseModel> noise)
    : graph::UnaryFactor(key, std::move(noise)), target_(std::move(target)) {
  if (target_.size() != dim()) {
    throw std::invalid_argument("StatePriorFactor: target and noise sizes differ");
  }
}

void StatePriorFactor::evaluateError(const graph::StateRef& x, Eigen::Ref<Eigen::VectorXd> e,
                                     graph::BlockRef* H_x, const graph::EvalContext&) const {
  if (H_x != nullptr) H_x->setIdentity();
  e = x - target_;
}

GpInterpolation GpInterpolation::at(double tau, double dt) {
  if (!(dt > 0.0) || !(tau >= 0.0) || tau > dt) {
    throw std::invalid_argument("GP interpolation: need 0 <= tau <= dt and dt > 0");
  }
  GpInterpolation out;
  if (tau == 0.0) return out;  // exactly x_i
  if (tau == dt) {
    out.lambda.setZero();
    out.psi.setIdentity();  // exactly x_j
    return out;
  }
  out.psi = q2(tau) * phi2(dt - tau).transpose() * qinv2(dt);
  out.lambda = phi2(tau) - out.psi * phi2(dt);
  return out;
}

Eigen::VectorXd GpInterpolation::state(const Eigen::VectorXd& x_i,
                                       const Eigen::VectorXd& x_j) const {
  const auto d = x_i.size() / 2;
  Eigen::VectorXd x(2 * d);
  x.head(d) = lambda(0, 0) * x_i.head(d) + lambda(0, 1) * x_i.tail(d) + psi(0, 0) * x_j.head(d) +
              psi(0, 1) * x_j.tail(d);
  x.tail(d) = lambda(1, 0) * x_i.head(d) + lambda(1, 1) * x_i.tail(d) + psi(1, 0) * x_j.head(d) +
              psi(1, 1) * x_j.tail(d);
  return x;
}

Eigen::VectorXd GpInterpolation::configuration(const Eigen::VectorXd& x_i,
                                               const Eigen::VectorXd& x_j) const {
  Eigen::VectorXd q(x_i.size() / 2);
  configurationInto(x_i, x_j, q);
  return q;
}

void GpInterpolation::configurationInto(const Eigen::Ref<const Eigen::VectorXd>& x_i,
                                        const Eigen::Ref<const Eigen::VectorXd>& x_j,
                                        Eigen::Ref<Eigen::VectorXd> q) const {
  const auto d = x_i.size() / 2;
  q = lambda(0, 0) * x_i.head(d) + lambda(0, 1) * x_i.tail(d) + psi(0, 0) * x_j.head(d) +
      psi(0, 1) * x_j.tail(d);
}

}  // namespace cast::gp
