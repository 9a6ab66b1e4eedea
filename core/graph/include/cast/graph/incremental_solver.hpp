#pragma once
// Incremental Gauss-Newton on a chain-structured factor graph: iSAM2 (Kaess et al. 2012) where
// the Bayes tree is a path. Variables in time order are eliminated forward (the block-tridiagonal
// Cholesky), so the last variable is the root and a factor touching variable k changes only the
// conditionals of k..N-1: adding it re-eliminates that suffix, nothing before it.
//
// The solver keeps a linearization point theta (per variable), every factor's linearization at
// theta, the assembled normal equations, their factorization, every factor's error at the
// estimate, and the estimate itself (theta plus the last accepted step). An update:
//   1. adds the new factors (linearized at theta);
//   2. fluid relinearization: every variable whose estimate is further than the threshold from
//      its linearization point (in some entry) moves theta there, and its factors are
//      relinearized; unless every factor on it is linear (Factor::linear) or a hinge inactive at
//      both points, whose linearization would be the same (exact, and on a free transit it
//      leaves every obstacle factor alone);
//   3. re-assembles the blocks those factors touch, re-eliminates from the lowest one and solves
//      (Gauss-Newton). The step is accepted if it does not raise the graph's error, evaluated on
//      the factors whose variables it moves (a hinge the step leaves within the zero region
//      known from its last evaluation is exactly zero, not evaluated). Otherwise it is damped as
//      in Levenberg-Marquardt, towards the estimate (lambda diag(J^T J), from 1e-5 up by 10x,
//      each re-eliminating every free variable) until it does; at the largest damping the
//      estimate stays (a minimum to working precision), as the batch optimizer does. Hinge costs
//      need this: an undamped step from a converged plan can jump deep into an obstacle margin
//      the linearization did not see;
//   4. repeats 2-3 (a pass each) until no variable needs relinearization (converged) or the pass
//      cap, the deadline or a cancel stops it.
// With a threshold of 0 every pass relinearizes every variable that moved, i.e. batch
// Gauss-Newton (damped where needed); larger thresholds trade accuracy on nonlinear factors for
// time, as in iSAM2.
//
// Fixed variables (e.g. the executed past) keep their estimate: their step is zero, so the
// others are solved with them held constant.

#include "cast/common/termination.hpp"
#include "cast/graph/factor_graph.hpp"
#include "cast/graph/optimizer.hpp"

#include <memory>
#include <vector>

namespace cast::graph {

struct IncrementalOptions {
  /// A variable is relinearized when an entry of its estimate is further than this from its
  /// linearization point (iSAM2's relinearizeThreshold, in the variables' units: rad, m, rad/s,
  /// m/s).
  double relinearize_threshold = 1e-3;
  int max_passes = 10;  ///< Gauss-Newton passes per update, at least 1
  int threads = 0;      ///< 0: all hardware threads; the result does not depend on it
};

struct IncrementalReport {
  /// kConverged: no variable needs relinearization; kMaxIterations: the pass cap came first;
  /// kDeadline, kCancelled: stopped before a pass (what is not yet folded in is kept for the next
  /// update); kFailed: a non-finite linearization or a system that is not positive definite (the
  /// estimate stays that of the last pass that succeeded).
  OptimizerStatus status = OptimizerStatus::kConverged;
  int passes = 0;
  int relinearized = 0;  ///< factor linearizations over all passes (new factors included)
  int skipped = 0;       ///< factor evaluations a zero region made unnecessary (Factor::zeroRegion)
  int first_key = 0;     ///< the lowest variable re-eliminated (variableCount() if none)
  double linearize_ms = 0.0;
  double solve_ms = 0.0;     ///< assembly, factorization, substitution and the step's check
  double evaluate_ms = 0.0;  ///< of solve_ms: the errors of the factors a step moves
  double total_ms = 0.0;
};

class IncrementalSolver {
 public:
  /// The estimate starts at `initial` (a converged plan stays as it is until an update): every
  /// factor is linearized there and the system factorized, so that the first update re-eliminates
  /// only what its factors touch. A graph whose system is not positive definite there fails at
  /// the first update.
  /// @throws std::invalid_argument if the graph is not a chain (a factor touching two variables
  /// that are not consecutive), if `initial` does not match it, or for bad options.
  IncrementalSolver(FactorGraph graph, Values initial, const IncrementalOptions& options = {});
  ~IncrementalSolver();
  IncrementalSolver(IncrementalSolver&&) noexcept;
  IncrementalSolver& operator=(IncrementalSolver&&) noexcept;

  /// Adds the factors and folds them in.
  /// @throws std::invalid_argument for a null factor or one whose keys are unknown or not one
  /// variable or two consecutive ones; nothing is added then.
  IncrementalReport update(const std::vector<std::shared_ptr<const Factor>>& factors = {},
                           const Termination& termination = {});

  /// Holds variables first..last-1 at their current estimate from the next update on (the step
  /// of a fixed variable is zero; fixing is permanent). @throws std::out_of_range for keys
  /// outside the graph.
  void fix(int first, int last);
  bool fixed(int key) const;

  const FactorGraph& graph() const;
  /// The estimate after the last update (theta plus the accepted step).
  const Values& estimate() const;
  /// The graph's error at the estimate (evaluates every factor).
  double error() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace cast::graph
