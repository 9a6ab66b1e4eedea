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
  if (options.max_iterations < 0) bad("expected max_iterations >= 0");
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

OptimizerResult optimize(const FactorGraph& graph, Values initial,
                         const OptimizerOptions& options) {
  graph.checkValues(initial);
  checkOptions(options);
  const bool lm = options.method == OptimizerOptions::Method::kLevenbergMarquardt;
  auto cancelled = [&] { return options.termination.cancelled(); };
  auto pastDeadline = [&] { return options.termination.pastDeadline(); };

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
  double error = linearizer.error(result.values);
  result.initial_error = error;
  result.final_error = error;
  result.setup_ms = msSince(setup_start);

  if (!std::isfinite(error)) {
    result.status = OptimizerStatus::kFailed;
    return result;
  }
  if (error <= options.absolute_error) {
    result.status = OptimizerStatus::kConverged;
    return result;
  }

  // The symbolic analysis, once for the structure; then everything an iteration touches.
  const auto analyze_start = Clock::now();
  result.solver = options.solver;
  if (result.solver == Solver::kAuto) {
    result.solver = system.isBlockTridiagonal() ? Solver::kBlockTridiagonal : Solver::kCholmod;
  }
  const std::unique_ptr<internal::LinearSolver> solver =
      result.solver == Solver::kBlockTridiagonal ? internal::makeBlockTridiagonalSolver(system)
                                                 : internal::makeCholmodSolver(system);
  result.setup_ms += msSince(analyze_start);
  Eigen::VectorXd hessian(system.nonZeros());
  Eigen::VectorXd damped(system.nonZeros());
  Eigen::VectorXd gradient(system.dimension());
  Eigen::VectorXd step(system.dimension());
  Values candidate = result.values;
  double lambda = lm ? options.initial_lambda : 0.0;
  const double rel_tol = options.relative_decrease;
  const double abs_tol = options.absolute_decrease;

  result.iterations.reserve(static_cast<std::size_t>(std::min(options.max_iterations, 256)));
  std::optional<OptimizerStatus> status;
  if (cancelled()) status = OptimizerStatus::kCancelled;
  if (!status && pastDeadline()) status = OptimizerStatus::kDeadline;

  for (int iteration = 1; !status && iteration <= options.max_iterations; ++iteration) {
    if (cancelled()) {
      status = OptimizerStatus::kCancelled;
      break;
    }
    const auto iteration_start = Clock::now();
    IterationReport report;
    report.iteration = iteration;
    report.error = error;
    report.lambda = lambda;

    const internal::Linearizer::Linearization linearization = linearizer.linearize(result.values);
    report.linearize_ms = msSince(iteration_start);
    report.active_rows = linearization.active_rows;
    if (!linearization.finite) {
      status = OptimizerStatus::kFailed;
      report.total_ms = msSince(iteration_start);
      result.iterations.push_back(report);
      break;
    }

    auto solve_start = Clock::now();
    linearizer.assemble(hessian, gradient);
    report.solve_ms += msSince(solve_start);

    if (gradient.lpNorm<Eigen::Infinity>() == 0.0) {  // a stationary point: no step can help
      status = OptimizerStatus::kConverged;
      report.total_ms = msSince(iteration_start);
      result.iterations.push_back(report);
      break;
    }

    // Solve, and for LM retry with more damping until a candidate lowers the error.
    for (;;) {
      if (cancelled()) {
        status = OptimizerStatus::kCancelled;
        break;
      }
      solve_start = Clock::now();
      damped = hessian;
      if (lm) {
        for (const std::int64_t p : system.diagonalPositions()) {
          damped[p] += lambda * std::max(hessian[p], kMinDiagonal);
        }
      }
      ++report.solves;
      report.lambda = lambda;
      const bool factored = solver->factorize(damped);
      if (factored) {
        solver->solve(gradient, step);
        step = -step;
      }
      report.solve_ms += msSince(solve_start);

      if (!factored) {
        if (!lm) {
          status = OptimizerStatus::kFailed;
          break;
        }
        lambda *= options.lambda_factor;
        if (lambda > options.max_lambda) {
          status = OptimizerStatus::kFailed;
          break;
        }
        continue;
      }

      candidate = result.values;
      for (int k = 0; k < graph.variableCount(); ++k) {
        candidate[k] += step.segment(system.variableOffset(k), system.variableSize(k));
      }
      if (options.project) {
        options.project(candidate);
        checkProjected(candidate, graph);
      }
      const bool finite_values =
          std::all_of(candidate.begin(), candidate.end(),
                      [](const Eigen::VectorXd& v) { return v.allFinite(); });
      const double candidate_error = finite_values ? linearizer.error(candidate) : kNaN;
      const bool finite = std::isfinite(candidate_error);
      const double previous = error;
      const double decrease = previous - candidate_error;

      if (!lm) {  // Gauss-Newton: take every finite step; stop when the error stops changing
        if (!finite) {
          status = OptimizerStatus::kFailed;
          break;
        }
        std::swap(result.values, candidate);
        error = candidate_error;
        report.accepted = true;
        // Converged when the error stopped decreasing: a small decrease, or an increase within
        // round-off. A larger increase is taken, but is never convergence.
        const bool small_decrease = decrease < abs_tol || decrease < rel_tol * previous;
        if (error <= options.absolute_error ||
            (small_decrease && decrease >= -kRoundOff * previous)) {
          status = OptimizerStatus::kConverged;
        }
        break;
      }

      if (finite && candidate_error < previous) {
        std::swap(result.values, candidate);
        error = candidate_error;
        report.accepted = true;
        lambda = std::max(lambda / options.lambda_factor, options.min_lambda);
        if (error <= options.absolute_error || decrease < abs_tol ||
            decrease < rel_tol * previous) {
          status = OptimizerStatus::kConverged;
        }
        break;
      }
      lambda *= options.lambda_factor;
      if (lambda > options.max_lambda) {
        // No decrease even with the smallest steps: a minimum to working precision, unless the
        // candidates were not finite (then nothing is known about the neighbourhood).
        status = finite ? OptimizerStatus::kConverged : OptimizerStatus::kFailed;
        break;
      }
      if (pastDeadline()) {
        status = OptimizerStatus::kDeadline;
        break;
      }
    }

    report.error = error;
    report.total_ms = msSince(iteration_start);
    result.iterations.push_back(report);
    if (!status && pastDeadline()) status = OptimizerStatus::kDeadline;
  }

  result.final_error = error;
  result.status = status.value_or(OptimizerStatus::kMaxIterations);
  if (!lm && result.status == OptimizerStatus::kConverged && error > result.initial_error) {
    result.status = OptimizerStatus::kFailed;  // Gauss-Newton came to rest above its start
  }
  return result;
}

}  // namespace cast::graph
