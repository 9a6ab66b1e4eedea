#pragma once
// Levenberg-Marquardt (and Gauss-Newton) on a FactorGraph. Each iteration linearizes every factor
// (in parallel, results combined in factor order so that they do not depend on the thread count),
// assembles the sparse normal equations J^T J dx = -J^T r with Marquardt damping
// (+ lambda * diag(J^T J)), and solves them with SuiteSparse CHOLMOD, whose symbolic analysis is
// done once per graph structure and reused by every iteration.

#include "cast/graph/factor_graph.hpp"

#include <atomic>
#include <chrono>
#include <functional>
#include <optional>
#include <vector>

namespace cast::graph {

struct OptimizerOptions {
  enum class Method { kLevenbergMarquardt, kGaussNewton };
  Method method = Method::kLevenbergMarquardt;
  int max_iterations = 100;
  /// Stop when an accepted step lowers the error by less than this fraction of it...
  double relative_decrease = 1e-5;
  /// ... or by less than this, or when the error itself is below absolute_error.
  double absolute_decrease = 1e-9;
  double absolute_error = 0.0;
  double initial_lambda = 1e-3;
  double lambda_factor = 10.0;
  double max_lambda = 1e10;
  int threads = 0;  ///< 0: all hardware threads; the result does not depend on it
  /// Stop (status kDeadline) after the iteration that passes this time.
  std::optional<std::chrono::steady_clock::time_point> deadline;
  /// Stop (status kCancelled) at the next check when this becomes true.
  const std::atomic<bool>* cancel = nullptr;
  /// Applied to every candidate before it is evaluated (e.g. projection into joint limits).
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
  int iteration = 0;
  double error = 0.0;    ///< after the iteration
  double lambda = 0.0;   ///< damping used by the accepted (or last tried) step
  bool accepted = false;
  double linearize_ms = 0.0;
  double solve_ms = 0.0;  ///< assembly + factorization + back-substitution
  double total_ms = 0.0;
};

struct OptimizerResult {
  Values values;
  OptimizerStatus status = OptimizerStatus::kFailed;
  double initial_error = 0.0;
  double final_error = 0.0;
  std::vector<IterationReport> iterations;
};

/// @throws std::invalid_argument if `initial` does not match the graph's variables.
OptimizerResult optimize(const FactorGraph& graph, Values initial,
                         const OptimizerOptions& options = {});

}  // namespace cast::graph
