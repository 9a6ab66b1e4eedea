#pragma once
// Levenberg-Marquardt (and Gauss-Newton) on a FactorGraph. Each iteration linearizes every factor
// (in parallel, results combined in factor order so that they do not depend on the thread count),
// assembles the sparse normal equations J^T J dx = -J^T r with Marquardt damping
// (+ lambda * diag(J^T J)), and solves them with SuiteSparse CHOLMOD, whose symbolic analysis is
// done once per graph structure and reused by every iteration. Graphs whose factors each touch
// one variable or two consecutive ones (a trajectory chain) may instead use a dense
// block-tridiagonal Cholesky factorization (see OptimizerOptions::Solver).
//
// One iteration (GTSAM's LevenbergMarquardtOptimizer, Nocedal & Wright ch. 10.3):
//   1. linearize at x: whitened J and r = W e, rows that are zero in both skipped;
//   2. solve (J^T J + lambda D) dx = -J^T r with D = diag(J^T J) clamped below at 1e-6 (so that a
//      variable no factor constrains still gets damped); Gauss-Newton uses lambda = 0;
//   3. candidate x' = project(x + dx). LM accepts it iff x' and error(x') are finite and
//      error(x') < error(x), and then divides lambda by lambda_factor (not below min_lambda);
//      otherwise it multiplies lambda by lambda_factor and repeats step 2 on the same
//      linearization. Gauss-Newton takes every finite step, even one that raises the error (as
//      it does on the way on Rosenbrock's function).
//
// Outcomes.
//   kConverged: an accepted step lowered the error by less than the relative or absolute
//     tolerance (Gauss-Newton: and did not raise it beyond round-off), the error is <=
//     absolute_error, the gradient J^T r is exactly zero, or LM reached max_lambda with every
//     candidate finite but none lower (no decrease is possible from x: a minimum to working
//     precision, GTSAM's behaviour too).
//   kFailed: a non-finite initial error or Jacobian, a non-finite Gauss-Newton candidate (values
//     or error), a system that is not positive definite in Gauss-Newton or even at max_lambda,
//     LM reaching max_lambda while the last candidate was non-finite, or Gauss-Newton coming to
//     rest (converging) at an error above the initial one (it diverged onto a plateau).
// A result is never kConverged with a non-finite error. `values` is always the last accepted
// iterate (the initial values when none was accepted) and final_error its error.

#include "cast/common/termination.hpp"
#include "cast/graph/factor_graph.hpp"

#include <functional>
#include <vector>

namespace cast::graph {

struct OptimizerOptions {
  enum class Method { kLevenbergMarquardt, kGaussNewton };
  /// The linear solver. kAuto: kBlockTridiagonal when every factor touches one variable or two
  /// consecutive ones (a chain; it was measured faster there, see docs/graph.md), kCholmod
  /// otherwise. kBlockTridiagonal on a graph that is not a chain throws.
  enum class Solver { kAuto, kCholmod, kBlockTridiagonal };
  Method method = Method::kLevenbergMarquardt;
  Solver solver = Solver::kAuto;
  /// Stop when an accepted step lowers the error by less than this fraction of it...
  double relative_decrease = 1e-5;
  /// ... or by less than this, or when the error itself is below absolute_error.
  double absolute_decrease = 1e-9;
  double absolute_error = 0.0;
  double initial_lambda = 1e-3;
  double lambda_factor = 10.0;  ///< > 1
  double max_lambda = 1e10;
  double min_lambda = 0.0;  ///< lambda is not divided below this
  int threads = 0;          ///< 0: all hardware threads; the result does not depend on it
  /// The only stop condition besides convergence. Its iteration cap counts linearizations (LM
  /// retries with more damping do not count): kMaxIterations once reached (100 unless set; assign
  /// a Termination to set the cap, combine with `|=` to add a caller's deadline or cancel flags,
  /// which keeps the smaller cap). kDeadline after the iteration that passes the deadline (a
  /// deadline already past at the start stops before the first linearization; also checked
  /// between LM retries), and kCancelled at the next check once a cancel flag is set (before each
  /// linearization and before each linear solve).
  Termination termination = Termination::afterIterations(100);
  /// Applied to every candidate before it is evaluated (e.g. projection into joint limits). Not
  /// applied to the initial values. Must keep every variable's size.
  std::function<void(Values&)> project;
};

enum class OptimizerStatus {
  kConverged,
  kMaxIterations,
  kDeadline,
  kCancelled,
  kFailed,  ///< non-finite error or a singular system at maximum damping
};

const char* optimizerStatusName(OptimizerStatus status);

struct IterationReport {
  int iteration = 0;    ///< 1 for the first iteration
  double error = 0.0;   ///< after the iteration
  double lambda = 0.0;  ///< damping used by the accepted (or last tried) step
  bool accepted = false;
  double linearize_ms = 0.0;  ///< factor errors, Jacobians, whitening and J^T J per factor
  double solve_ms = 0.0;      ///< assembly + factorization + back-substitution
  double total_ms = 0.0;      ///< the whole iteration, including candidate error evaluations
  int active_rows = 0;        ///< whitened rows kept after skipping all-zero rows, over all factors
  int solves = 0;             ///< factorizations tried (1 + LM retries)
};

struct OptimizerResult {
  Values values;
  OptimizerStatus status = OptimizerStatus::kFailed;
  double initial_error = 0.0;
  double final_error = 0.0;  ///< error of `values`
  std::vector<IterationReport> iterations;
  /// The linear solver used (kCholmod or kBlockTridiagonal; kAuto when no solve was needed).
  OptimizerOptions::Solver solver = OptimizerOptions::Solver::kAuto;
  /// Sparsity pattern, per-factor buffers, threads, the initial error and the symbolic analysis
  /// (ms).
  double setup_ms = 0.0;
};

/// @throws std::invalid_argument if `initial` does not match the graph's variables, for
/// inconsistent options (threads < 0, lambda_factor <= 1, initial_lambda <= 0) or for
/// Solver::kBlockTridiagonal on a graph that is not a chain.
/// @throws std::logic_error if a factor breaks its contract (wrong error size, resized
/// Jacobians) or `project` resizes a variable; anything a factor throws propagates.
/// @throws std::runtime_error if CHOLMOD reports an error other than "not positive definite"
/// (e.g. out of memory).
OptimizerResult optimize(const FactorGraph& graph, Values initial,
                         const OptimizerOptions& options = {});

}  // namespace cast::graph
