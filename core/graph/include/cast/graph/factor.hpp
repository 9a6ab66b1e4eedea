#pragma once
// Factors of the nonlinear least-squares problem over vector-valued variables (one [q; qdot]
// block per trajectory support state). A factor connects a few variables (its keys), computes
// its error and, only when asked, the error's Jacobian blocks (GTSAM's evaluateError(x, H));
// its noise model whitens both. The chain's factors derive from UnaryFactor or BinaryFactor,
// which hand them their states and Jacobian blocks; tests/support/factor_testing.hpp checks a
// whole factor's Jacobians against central differences.

#include "cast/graph/noise_model.hpp"

#include <Eigen/Core>

#include <memory>
#include <vector>

namespace cast::graph {

/// Variables: index = key; every block has a fixed size for the life of a graph.
using Values = std::vector<Eigen::VectorXd>;
/// A variable as a factor reads it.
using StateRef = Eigen::Ref<const Eigen::VectorXd>;
/// A Jacobian block as a factor writes it (sized dim() x the variable's size).
using BlockRef = Eigen::Ref<Eigen::MatrixXd>;

/// Working memory of one evaluating thread, made by the graph's workspace factory
/// (FactorGraph::setWorkspaceFactory) once per thread of a solver: the factors that need scratch
/// (the cost factors' kinematics) keep it here instead of inside themselves. Derived types are the
/// factors' own (costs::CostWorkspace).
class Workspace {
 public:
  virtual ~Workspace() = default;
};

/// What a factor may use of the evaluation calling it: the calling thread's workspace (null when
/// the graph has no workspace factory, or for a factor evaluated on its own).
struct EvalContext {
  Workspace* workspace = nullptr;
};

class Factor {
 public:
  /// @throws std::invalid_argument for no keys, a negative or repeated key, or a null noise model.
  /// (Whether the keys exist is checked by FactorGraph::add.)
  Factor(std::vector<int> keys, std::shared_ptr<const NoiseModel> noise);
  virtual ~Factor() = default;
  Factor(const Factor&) = delete;
  Factor& operator=(const Factor&) = delete;

  const std::vector<int>& keys() const { return keys_; }
  const NoiseModel& noise() const { return *noise_; }
  /// Size of the error vector.
  int dim() const { return noise_->dim(); }

  /// The unwhitened error e(values) into `e` (sized dim()). When H is not null it holds one matrix
  /// per key, already sized dim() x (size of that variable); fill (*H)[k] = d e / d
  /// values[keys()[k]]. When called by a solver the matrices arrive zero-filled, so a factor with
  /// many inactive rows (hinges) may write only its active rows; rows that are zero in the
  /// whitened error and every block cost nothing. Do not resize the matrices; allocate nothing
  /// (UnaryFactor and BinaryFactor hand their states over as references).
  /// Must be deterministic; may use ctx.workspace for scratch but its results must not depend
  /// on it. May be called concurrently for different factors, each thread with its own workspace.
  virtual void evaluate(const Values& values, Eigen::Ref<Eigen::VectorXd> e,
                        std::vector<Eigen::MatrixXd>* H, const EvalContext& ctx) const = 0;

  /// evaluate() into a new vector (tests and reports; solvers use their own buffers).
  Eigen::VectorXd error(const Values& values, std::vector<Eigen::MatrixXd>* H = nullptr,
                        const EvalContext& ctx = {}) const;

  /// True when the error is affine in the values (a constant Jacobian: priors, the GP prior,
  /// measurements). The incremental solver then knows that relinearizing it cannot change the
  /// answer, so a variable whose other factors are inactive hinges need not be relinearized.
  virtual bool linear() const { return false; }

  /// Hinge factors: a region around `values` in which the error is exactly zero, as weights
  /// w >= 0, one per entry of the factor's variables (concatenated in keys() order): the error
  /// is zero at every values' with sum_i w_i |values'_i - values_i| <= 1 (a weighted L1 ball, so
  /// a step that moves one joint a lot and the others little can stay inside; a weight of 0: the
  /// error does not depend on that entry). Returns false, leaving `weights` unspecified, when the
  /// error is not zero at `values` or the factor cannot tell (the default). `weights` arrives
  /// sized. The incremental solver skips evaluating a factor that a step leaves in its region.
  virtual bool zeroRegion(const Values& values, const EvalContext& ctx,
                          Eigen::Ref<Eigen::VectorXd> weights) const {
    (void)values;
    (void)ctx;
    (void)weights;
    return false;
  }

  /// 0.5 |W e|^2, with `scratch` (at least dim() entries) holding e. Allocates nothing.
  double weightedError(const Values& values, const EvalContext& ctx,
                       Eigen::Ref<Eigen::VectorXd> scratch) const;
  /// The same into a new vector (tests and reports).
  double weightedError(const Values& values, const EvalContext& ctx = {}) const;

 private:
  std::vector<int> keys_;
  std::shared_ptr<const NoiseModel> noise_;
};

/// A factor on one variable (GTSAM's NoiseModelFactorN with N = 1): the base hands
/// evaluateError its state and Jacobian block, so no factor slices the values.
class UnaryFactor : public Factor {
 public:
  UnaryFactor(int key, std::shared_ptr<const NoiseModel> noise);
  void evaluate(const Values& values, Eigen::Ref<Eigen::VectorXd> e,
                std::vector<Eigen::MatrixXd>* H, const EvalContext& ctx) const final;
  bool zeroRegion(const Values& values, const EvalContext& ctx,
                  Eigen::Ref<Eigen::VectorXd> weights) const final;

 protected:
  /// e(x) into `e`; H_x null, or d e / d x (dim() x x.size()) as Factor::evaluate says.
  virtual void evaluateError(const StateRef& x, Eigen::Ref<Eigen::VectorXd> e, BlockRef* H_x,
                             const EvalContext& ctx) const = 0;
  /// Factor::zeroRegion at x (`weights`: x.size() of them).
  virtual bool zeroRegionAt(const StateRef& x, const EvalContext& ctx,
                            Eigen::Ref<Eigen::VectorXd> weights) const;
};

/// A factor on two variables (the chain's consecutive states: GP prior, interpolated costs and
/// measurements), as UnaryFactor.
class BinaryFactor : public Factor {
 public:
  BinaryFactor(int key_1, int key_2, std::shared_ptr<const NoiseModel> noise);
  void evaluate(const Values& values, Eigen::Ref<Eigen::VectorXd> e,
                std::vector<Eigen::MatrixXd>* H, const EvalContext& ctx) const final;
  bool zeroRegion(const Values& values, const EvalContext& ctx,
                  Eigen::Ref<Eigen::VectorXd> weights) const final;

 protected:
  /// e(x_1, x_2) into `e`; H_1, H_2 null, or the blocks d e / d x_1 and d e / d x_2.
  virtual void evaluateError(const StateRef& x_1, const StateRef& x_2,
                             Eigen::Ref<Eigen::VectorXd> e, BlockRef* H_1, BlockRef* H_2,
                             const EvalContext& ctx) const = 0;
  /// Factor::zeroRegion at (x_1, x_2) (`weights`: x_1.size() + x_2.size() of them).
  virtual bool zeroRegionAt(const StateRef& x_1, const StateRef& x_2, const EvalContext& ctx,
                            Eigen::Ref<Eigen::VectorXd> weights) const;
};

}  // namespace cast::graph
