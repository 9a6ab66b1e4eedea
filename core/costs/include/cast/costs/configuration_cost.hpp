#pragma once
// Costs written once as "residual and Jacobian at a configuration q" (ARCHITECTURE.md): the
// factors in factors.hpp evaluate them at a support state or at a GP-interpolated point between
// two support states and chain the Jacobian.

#include <Eigen/Core>

namespace cast::costs {

class ConfigurationCost {
 public:
  virtual ~ConfigurationCost() = default;
  /// Residual size.
  virtual int dim() const = 0;
  /// Size of q.
  virtual int dof() const = 0;
  /// e(q) into `e` (size dim()); when J is not null, d e / d q into *J (dim() x dof(), any prior
  /// content overwritten). `thread` selects per-thread scratch memory (0 <= thread < the pool's
  /// thread count); results never depend on it.
  virtual void evaluate(const Eigen::VectorXd& q, Eigen::Ref<Eigen::VectorXd> e, Eigen::MatrixXd* J,
                        int thread) const = 0;
  /// Hinge costs: weights w >= 0 (dof() of them) such that e(q') = 0 for every q' with
  /// sum_j w_j |q'_j - q_j| <= 1, from the clearance at q and how fast each joint can shrink it;
  /// false when e(q) is not zero or the cost cannot tell (the default). `weights` arrives sized
  /// dof(). Lets the incremental solver skip evaluations (graph::Factor::zeroRegion).
  virtual bool zeroRegion(const Eigen::VectorXd& q, int thread,
                          Eigen::Ref<Eigen::VectorXd> weights) const {
    (void)q;
    (void)thread;
    (void)weights;
    return false;
  }
};

}  // namespace cast::costs
