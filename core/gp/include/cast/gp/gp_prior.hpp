#pragma once
// The constant-velocity Gaussian-process prior of GPMP2 (white noise on acceleration with
// power-spectral density Qc), for states x = [q; qdot] of d joints stacked as (q_1..q_d,
// qdot_1..qdot_d):
//   Phi(dt) = [I, dt I; 0, I],
//   Q(dt)   = [dt^3/3 Qc, dt^2/2 Qc; dt^2/2 Qc, dt Qc],
//   Q(dt)^-1 = [12/dt^3 Qc^-1, -6/dt^2 Qc^-1; -6/dt^2 Qc^-1, 4/dt Qc^-1]   (closed form),
// (Mukadam et al., "Continuous-time Gaussian process motion planning via probabilistic
// inference", IJRR 2018, eqs. 13-15 and 21-23). Qc is diagonal (one density per joint).
// Units: q in rad or m, qdot per s, dt and tau in s.

#include "cast/graph/factor.hpp"

#include <Eigen/Core>

#include <memory>

namespace cast::gp {

/// Phi(dt) of a d-joint state (2d x 2d).
Eigen::MatrixXd transition(int dof, double dt);
/// Q(dt) (2d x 2d) for diagonal Qc.
Eigen::MatrixXd processCovariance(const Eigen::VectorXd& qc, double dt);
/// Q(dt)^-1 in closed form (2d x 2d).
Eigen::MatrixXd processInformation(const Eigen::VectorXd& qc, double dt);

/// The prior between consecutive support states: e = Phi(dt) x_i - x_{i+1} with information
/// Q(dt)^-1. @throws std::invalid_argument for dt <= 0 or a non-positive density.
class GpPriorFactor final : public graph::BinaryFactor {
 public:
  GpPriorFactor(int key_i, int key_j, const Eigen::VectorXd& qc, double dt);
  bool linear() const override { return true; }

 private:
  void evaluateError(const graph::StateRef& x_i, const graph::StateRef& x_j,
                     Eigen::Ref<Eigen::VectorXd> e, graph::BlockRef* H_i, graph::BlockRef* H_j,
                     const graph::EvalContext& ctx) const override;

  int dof_;
  double dt_;
};

/// Fixes a state: e = x - target with the given noise (start and goal priors).
class StatePriorFactor final : public graph::UnaryFactor {
 public:
  StatePriorFactor(int key, Eigen::VectorXd target, std::shared_ptr<const graph::NoiseModel> noise);
  bool linear() const override { return true; }

 private:
  void evaluateError(const graph::StateRef& x, Eigen::Ref<Eigen::VectorXd> e, graph::BlockRef* H_x,
                     const graph::EvalContext& ctx) const override;

  Eigen::VectorXd target_;
};

/// GP interpolation between support states i and i+1 at tau in [0, dt]:
///   x(tau) = Lambda(tau) x_i + Psi(tau) x_{i+1},
///   Lambda = Phi(tau) - Q(tau) Phi(dt - tau)^T Q(dt)^-1 Phi(dt),  Psi = Q(tau) Phi(dt-tau)^T
///   Q(dt)^-1.
/// With diagonal Qc both are 2 x 2 scalar matrices acting on every joint's (q, qdot) pair (Qc
/// cancels), which is how they are stored: x(tau)_q = lambda(0,0) q_i + lambda(0,1) qdot_i +
/// psi(0,0) q_j + psi(0,1) qdot_j, and likewise for qdot with row 1.
struct GpInterpolation {
  Eigen::Matrix2d lambda = Eigen::Matrix2d::Identity();
  Eigen::Matrix2d psi = Eigen::Matrix2d::Zero();

  /// @throws std::invalid_argument unless 0 <= tau <= dt and dt > 0.
  static GpInterpolation at(double tau, double dt);

  /// x(tau) for states x_i, x_j of 2d entries.
  Eigen::VectorXd state(const Eigen::VectorXd& x_i, const Eigen::VectorXd& x_j) const;
  /// q(tau) only (first d entries of state()).
  Eigen::VectorXd configuration(const Eigen::VectorXd& x_i, const Eigen::VectorXd& x_j) const;
  /// q(tau) into `q` (d entries), without allocating.
  void configurationInto(const Eigen::Ref<const Eigen::VectorXd>& x_i,
                         const Eigen::Ref<const Eigen::VectorXd>& x_j,
                         Eigen::Ref<Eigen::VectorXd> q) const;
};

}  // namespace cast::gp
