#pragma once
// Factors of the nonlinear least-squares problem over vector-valued variables (one [q; qdot]
// block per trajectory support state). A factor connects a few variables (its keys), computes
// its error and, only when asked, the error's Jacobian blocks (GTSAM's evaluateError(x, H));
// its noise model whitens both.

#include "cast/graph/noise_model.hpp"

#include <Eigen/Core>

#include <memory>
#include <vector>

namespace cast::graph {

/// Variables: index = key; every block has a fixed size for the life of a graph.
using Values = std::vector<Eigen::VectorXd>;

/// What a factor may know about the evaluation calling it: the worker thread index (0 ..
/// threads-1), so that factors can use per-thread workspaces they were given at construction.
struct EvalContext {
  int thread = 0;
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

  /// The unwhitened error e(values) (size dim()). When H is not null it holds one matrix per key,
  /// already sized dim() x (size of that variable); fill (*H)[k] = d e / d values[keys()[k]].
  /// When called by the optimizer the matrices arrive zero-filled, so a factor with many inactive
  /// rows (hinges) may write only its active rows; rows that are zero in the whitened error and
  /// every block cost nothing. Do not resize the matrices.
  /// Must be deterministic and must not depend on ctx.thread beyond choosing scratch memory.
  /// May be called concurrently for different factors (never for one factor from two threads
  /// with the same ctx.thread).
  virtual Eigen::VectorXd error(const Values& values, std::vector<Eigen::MatrixXd>* H,
                                const EvalContext& ctx) const = 0;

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

  /// 0.5 |W e|^2. @throws std::logic_error if error() returns a vector of a size other than dim().
  double weightedError(const Values& values, const EvalContext& ctx) const;

 private:
  std::vector<int> keys_;
  std::shared_ptr<const NoiseModel> noise_;
};

}  // namespace cast::graph
