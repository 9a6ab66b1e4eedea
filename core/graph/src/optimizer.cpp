#include "cast/graph/optimizer.hpp"

#include "block_system.hpp"
#include "linear_solver.hpp"
#include "linearizer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>

namespace cast::graph {
namespace {

using Clock = std::chrono::steady_clock;
using Solver = OptimizerOptions::Solver;

// Marquardt's scaling diag(J^T J) is clamped below so that a variable without information is
// still damped (GTSAM's min_diagonal).
constexpr double kMinDiagonal = 1e-6;
// An error increase up to this fraction of the error is round-off (a few ulps of the sum).
constexpr double kRoundOff = 64.0 * std::numeric_limits<double>::epsilon();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

void checkOptions(const OptimizerOptions& options) {
  auto bad = [](const std::string& what) {
    throw std::invalid_argument("OptimizerOptions: " + what);
  };
  if (options.threads < 0) bad("expected threads >= 0 (0: all hardware threads)");
  if (options.method == OptimizerOptions::Method::kLevenbergMarquardt) {
    if (!(options.lambda_factor > 1.0)) bad("expected lambda_factor > 1");
    if (!(options.initial_lambda > 0.0)) bad("expected initial_lambda > 0");
    if (!(options.max_lambda >= options.initial_lambda))
      bad("expected max_lambda >= initial_lambda");
    if (!(options.min_lambda >= 0.0)) bad("expected min_lambda >= 0");
  }
}

int threadCount(const OptimizerOptions& options, std::size_t factors) {
  int threads = options.threads;
  if (threads == 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return std::max(1, std::min(threads, static_cast<int>(std::max<std::size_t>(1, factors))));
}

std::vector<std::vector<int>> factorKeys(const FactorGraph& graph) {
  std::vector<std::vector<int>> keys;
  keys.reserve(graph.factors().size());
  for (const auto& factor : graph.factors()) keys.push_back(factor->keys());
  return keys;
}

void checkProjected(const Values& candidate, const FactorGraph& graph) {
  for (int k = 0; k < graph.variableCount(); ++k) {
    if (candidate[k].size() != graph.variableSize(k)) {
      throw std::logic_error("OptimizerOptions::project changed the size of values[" +
                             std::to_string(k) + "]");
    }
  }
}

}  // namespace

const char* optimizerStatusName(OptimizerStatus status) {
  switch (status) {
    case OptimizerStatus::kConverged: return "converged";
    case OptimizerStatus::kMaxIterations: return "max_iterations";
    case OptimizerStatus::kDeadline: return "deadline";
    case OptimizerStatus::kCancelled: return "cancelled";
    case OptimizerStatus::kFailed: return "failed";
  }
  return "unknown";
}

namespace {

// GTSAM's convergence test (checkConvergence in NonlinearOptimizer.cpp) after an accepted step
// from error `previous` to `current`: a small relative or absolute decrease, or an error below
// absolute_error. Gauss-Newton, which also takes steps that raise the error, converges only when
// the error did not rise beyond round-off.
bool checkConvergence(const OptimizerOptions& options, double previous, double current) {
  if (current <= options.absolute_error) return true;
  const double decrease = previous - current;
  const bool small_decrease =
      decrease < options.absolute_decrease || decrease < options.relative_decrease * previous;
  if (options.method == OptimizerOptions::Method::kLevenbergMarquardt) return small_decrease;
  return small_decrease && decrease >= -kRoundOff * previous;
}

// One optimize() call from its first linearization on: the solver with its symbolic analysis,
// the buffers every iteration reuses, and the iterate (result.values, its error and lambda).
// Shaped as GTSAM's NonlinearOptimizer: iterate() does one linearization and the solves on it,
// defaultOptimize() iterates until converged or stopped.
class Iterations {
 public:
  Iterations(const FactorGraph& graph, const OptimizerOptions& options,
             const internal::BlockSystem& system, internal::Linearizer& linearizer,
             OptimizerResult& result)
      : graph_(graph),
        options_(options),
        system_(system),
        linearizer_(linearizer),
        result_(result),
        lm_(options.method == OptimizerOptions::Method::kLevenbergMarquardt),
        error_(result.final_error),
        lambda_(lm_ ? options.initial_lambda : 0.0) {
    // The symbolic analysis, once for the structure; then everything an iteration touches.
    const auto analyze_start = Clock::now();
    result_.solver = options.solver;
    if (result_.solver == Solver::kAuto) {
      result_.solver = system.isBlockTridiagonal() ? Solver::kBlockTridiagonal : Solver::kCholmod;
    }
    solver_ = result_.solver == Solver::kBlockTridiagonal
                  ? internal::makeBlockTridiagonalSolver(system)
                  : internal::makeCholmodSolver(system);
    result_.setup_ms += msSince(analyze_start);
    hessian_.resize(system.nonZeros());
    damped_.resize(system.nonZeros());
    gradient_.resize(system.dimension());
    step_.resize(system.dimension());
    candidate_ = result_.values;
    result_.iterations.reserve(
        static_cast<std::size_t>(std::min(options.termination.maxIterations().value_or(256), 256)));
  }

  // Iterates until converged, failed or stopped by the termination.
  void defaultOptimize() {
    std::optional<OptimizerStatus> status = stopAfter(0);
    for (int done = 0; !status;) {
      status = iterate(++done);
      if (!status) status = stopAfter(done);
    }
    result_.final_error = error_;
    result_.status = *status;
    if (!lm_ && result_.status == OptimizerStatus::kConverged && error_ > result_.initial_error) {
      result_.status = OptimizerStatus::kFailed;  // Gauss-Newton came to rest above its start
    }
  }

 private:
  // After `done` iterations: the deadline, then the iteration cap (a cancel is seen at the next
  // iteration's start; before the first, it comes first).
  std::optional<OptimizerStatus> stopAfter(int done) const {
    const Termination& termination = options_.termination;
    if (done == 0 && termination.cancelled()) return OptimizerStatus::kCancelled;
    if (termination.pastDeadline()) return OptimizerStatus::kDeadline;
    if (termination.reachedIterations(done)) return OptimizerStatus::kMaxIterations;
    return std::nullopt;
  }

  // One linearization and the solves on it; a status when it ends the optimization.
  std::optional<OptimizerStatus> iterate(int iteration) {
    if (options_.termination.cancelled()) return OptimizerStatus::kCancelled;
    const auto iteration_start = Clock::now();
    IterationReport report;
    report.iteration = iteration;
    report.error = error_;
    report.lambda = lambda_;
    std::optional<OptimizerStatus> status;
    const internal::Linearizer::Linearization linearization = linearizer_.linearize(result_.values);
    report.linearize_ms = msSince(iteration_start);
    report.active_rows = linearization.active_rows;
    if (!linearization.finite) {
      status = OptimizerStatus::kFailed;
    } else {
      const auto solve_start = Clock::now();
      linearizer_.assemble(hessian_, gradient_);
      report.solve_ms += msSince(solve_start);
      if (gradient_.lpNorm<Eigen::Infinity>() == 0.0) {  // a stationary point: no step can help
        status = OptimizerStatus::kConverged;
      } else {
        status = lm_ ? dampUntilDecrease(report) : gaussNewtonStep(report);
        report.error = error_;
      }
    }
    report.total_ms = msSince(iteration_start);
    result_.iterations.push_back(report);
    return status;
  }

  // Gauss-Newton takes every finite step, even one that raises the error.
  std::optional<OptimizerStatus> gaussNewtonStep(IterationReport& report) {
    if (options_.termination.cancelled()) return OptimizerStatus::kCancelled;
    if (!solve(report)) return OptimizerStatus::kFailed;
    const double candidate_error = evaluateCandidate();
    if (!std::isfinite(candidate_error)) return OptimizerStatus::kFailed;
    const double previous = accept(candidate_error, report);
    if (checkConvergence(options_, previous, error_)) return OptimizerStatus::kConverged;
    return std::nullopt;
  }

  // Levenberg-Marquardt: solve, and retry with more damping until a candidate lowers the error.
  std::optional<OptimizerStatus> dampUntilDecrease(IterationReport& report) {
    for (;;) {
      if (options_.termination.cancelled()) return OptimizerStatus::kCancelled;
      if (!solve(report)) {
        lambda_ *= options_.lambda_factor;
        if (lambda_ > options_.max_lambda) return OptimizerStatus::kFailed;
        continue;
      }
      const double candidate_error = evaluateCandidate();
      const bool finite = std::isfinite(candidate_error);
      if (finite && candidate_error < error_) {
        const double previous = accept(candidate_error, report);
        lambda_ = std::max(lambda_ / options_.lambda_factor, options_.min_lambda);
        if (checkConvergence(options_, previous, error_)) return OptimizerStatus::kConverged;
        return std::nullopt;
      }
      lambda_ *= options_.lambda_factor;
      if (lambda_ > options_.max_lambda) {
        // No decrease even with the smallest steps: a minimum to working precision, unless the
        // candidates were not finite (then nothing is known about the neighbourhood).
        return finite ? OptimizerStatus::kConverged : OptimizerStatus::kFailed;
      }
      if (options_.termination.pastDeadline()) return OptimizerStatus::kDeadline;
    }
  }

  // (J^T J + lambda D) step = -J^T r; false when the system is not positive definite.
  bool solve(IterationReport& report) {
    const auto solve_start = Clock::now();
    damped_ = hessian_;
    if (lm_) {
      for (const std::int64_t p : system_.diagonalPositions()) {
        damped_[p] += lambda_ * std::max(hessian_[p], kMinDiagonal);
      }
    }
    ++report.solves;
    report.lambda = lambda_;
    const bool factored = solver_->factorize(damped_);
    if (factored) {
      solver_->solve(gradient_, step_);
      step_ = -step_;
    }
    report.solve_ms += msSince(solve_start);
    return factored;
  }

  // The candidate project(values + step) and its error (NaN for non-finite values).
  double evaluateCandidate() {
    candidate_ = result_.values;
    for (int k = 0; k < graph_.variableCount(); ++k) {
      candidate_[k] += step_.segment(system_.variableOffset(k), system_.variableSize(k));
    }
    if (options_.project) {
      options_.project(candidate_);
      checkProjected(candidate_, graph_);
    }
    const bool finite_values = std::all_of(candidate_.begin(), candidate_.end(),
                                           [](const Eigen::VectorXd& v) { return v.allFinite(); });
    return finite_values ? linearizer_.error(candidate_) : kNaN;
  }

  // Takes the candidate as the iterate; returns the error before it.
  double accept(double candidate_error, IterationReport& report) {
    const double previous = error_;
    std::swap(result_.values, candidate_);
    error_ = candidate_error;
    report.accepted = true;
    return previous;
  }

  const FactorGraph& graph_;
  const OptimizerOptions& options_;
  const internal::BlockSystem& system_;
  internal::Linearizer& linearizer_;
  OptimizerResult& result_;
  const bool lm_;
  std::unique_ptr<internal::LinearSolver> solver_;
  Eigen::VectorXd hessian_, damped_, gradient_, step_;
  Values candidate_;
  double error_;
  double lambda_;
};

}  // namespace

OptimizerResult optimize(const FactorGraph& graph, Values initial,
                         const OptimizerOptions& options) {
  graph.checkValues(initial);
  checkOptions(options);
  const auto setup_start = Clock::now();
  const internal::BlockSystem system(graph.variableSizes(), factorKeys(graph));
  if (options.solver == Solver::kBlockTridiagonal && !system.isBlockTridiagonal()) {
    throw std::invalid_argument(
        "OptimizerOptions::solver: kBlockTridiagonal needs every factor to touch one variable or "
        "two consecutive ones");
  }
  internal::Linearizer linearizer(graph, system, threadCount(options, graph.factors().size()));

  OptimizerResult result;
  result.values = std::move(initial);
  result.initial_error = linearizer.error(result.values);
  result.final_error = result.initial_error;
  result.setup_ms = msSince(setup_start);
  if (!std::isfinite(result.initial_error)) {
    result.status = OptimizerStatus::kFailed;
    return result;
  }
  if (result.initial_error <= options.absolute_error) {
    result.status = OptimizerStatus::kConverged;
    return result;
  }
  Iterations(graph, options, system, linearizer, result).defaultOptimize();
  return result;
}

}  // namespace cast::graph
