#pragma once
// Costs written once as "residual and Jacobian at a configuration q" (ARCHITECTURE.md): the
// factors in cost_factors.hpp evaluate them at a support state or at a GP-interpolated point
// between two support states and chain the Jacobian.

#include "cast/graph/factor.hpp"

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
  /// content overwritten). `workspace` is the evaluating thread's (EvalContext::workspace; a
  /// CostWorkspace for the kinematic costs, which make their own when it is null); results never
  /// depend on it. Allocates nothing given a workspace.
  virtual void evaluate(const graph::StateRef& q, Eigen::Ref<Eigen::VectorXd> e, graph::BlockRef* J,
                        graph::Workspace* workspace) const = 0;
  /// Hinge costs: weights w >= 0 (dof() of them) such that e(q') = 0 for every q' with
  /// sum_j w_j |q'_j - q_j| <= 1, from the clearance at q and how fast each joint can shrink it;
  /// false when e(q) is not zero or the cost cannot tell (the default). `weights` arrives sized
  /// dof(). Lets the incremental solver skip evaluations (graph::Factor::zeroRegion).
  virtual bool zeroRegion(const graph::StateRef& q, graph::Workspace* workspace,
                          Eigen::Ref<Eigen::VectorXd> weights) const {
    (void)q;
    (void)workspace;
    (void)weights;
    return false;
  }
};

}  // namespace cast::costs
