#include "cast/graph/incremental_solver.hpp"

#include "block_system.hpp"
#include "linear_solver.hpp"
#include "linearizer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>

namespace cast::graph {
namespace {

using Clock = std::chrono::steady_clock;

// The damping of a step that would raise the error: Marquardt's lambda diag(J^T J), the diagonal
// clamped below as in the batch optimizer, starting at the planner's floor.
constexpr double kFirstLambda = 1e-5;
constexpr double kLambdaFactor = 10.0;
constexpr double kMaxLambda = 1e10;
constexpr double kMinDiagonal = 1e-6;
// An error increase up to this fraction of the error is round-off.
constexpr double kRoundOff = 64.0 * std::numeric_limits<double>::epsilon();

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

std::vector<std::vector<int>> factorKeys(const FactorGraph& graph) {
  std::vector<std::vector<int>> keys;
  keys.reserve(graph.factors().size());
  for (const auto& factor : graph.factors()) keys.push_back(factor->keys());
  return keys;
}

void checkOptions(const IncrementalOptions& options) {
  if (!(options.relinearize_threshold >= 0.0)) {
    throw std::invalid_argument("IncrementalOptions: expected relinearize_threshold >= 0");
  }
  if (options.max_passes < 1) {
    throw std::invalid_argument("IncrementalOptions: expected max_passes >= 1");
  }
  if (options.threads < 0) {
    throw std::invalid_argument("IncrementalOptions: expected threads >= 0 (0: all hardware)");
  }
}

}  // namespace

struct IncrementalSolver::State {
  State(FactorGraph g, Values initial, const IncrementalOptions& o)
      : graph(std::move(g)), options(o), theta(std::move(initial)) {
    checkOptions(options);
    graph.checkValues(theta);
    system = std::make_unique<internal::BlockSystem>(graph.variableSizes(), factorKeys(graph));
    if (!system->isBlockTridiagonal()) {
      throw std::invalid_argument(
          "IncrementalSolver: the graph must be a chain (every factor on one variable or two "
          "consecutive ones)");
    }
    int threads = options.threads;
    if (threads == 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    threads = std::max(1, std::min(threads, static_cast<int>(graph.factors().size())));
    linearizer = std::make_unique<internal::Linearizer>(graph, *system, threads);
    solver = std::make_unique<internal::BlockTridiagonalSolver>(*system);
    const int count = graph.variableCount();
    hessian.setZero(system->nonZeros());
    gradient.setZero(system->dimension());
    step.setZero(system->dimension());
    estimate = theta;
    candidate = theta;
    damped.setZero(system->nonZeros());
    rhs.setZero(system->dimension());
    fixed.assign(static_cast<std::size_t>(count), 0);
    fixing.assign(static_cast<std::size_t>(count), 0);
    moved.assign(static_cast<std::size_t>(count), 0);
    factors_of.resize(static_cast<std::size_t>(count));
    block_dirty.assign(system->blocks().size(), 0);
    key_dirty.assign(static_cast<std::size_t>(count), 0);
    for (int f = 0; f < static_cast<int>(graph.factors().size()); ++f) noteFactor(f);
    // The estimate starts at `initial`: linearize and factorize there, take no step yet.
    new_factors.clear();
    linearizer->evaluate(estimate, dirty_factors, true);
    for (int f = 0; f < static_cast<int>(errors.size()); ++f)
      errors[f] = linearizer->factorError(f);
    std::vector<int> zero;
    for (const int f : dirty_factors) {
      if (errors[f] == 0.0 && !graph.factors()[f]->linear()) zero.push_back(f);
    }
    noteZeroPoints(estimate, zero);
    IncrementalReport unused;
    const int first = relinearizeDirty(unused);
    invalid_from = 0;
    if (first >= 0 && solver->factorize(hessian, 0)) {
      invalid_from = graph.variableCount();
      solver->solve(gradient, step, 0);  // the forward substitution the first update builds on
    }
  }

  int firstFree() const {
    int k = 0;
    while (k < graph.variableCount() && fixed[k]) ++k;
    return k;
  }

  void noteFactor(int f) {
    for (const int k : graph.factors()[f]->keys()) factors_of[k].push_back(f);
    factor_dirty.push_back(0);
    factor_changed.push_back(0);
    errors.push_back(0.0);
    candidate_errors.push_back(0.0);
    zero_at.emplace_back();
    new_factors.push_back(f);
    markDirty(f);
  }

  void markDirty(int f) {
    if (factor_dirty[f]) return;
    factor_dirty[f] = 1;
    dirty_factors.push_back(f);
  }

  // Fluid relinearization: moved beyond the threshold, and some nonlinear factor on the variable
  // is active at the linearization point or at the estimate (a factor that is linear, or a hinge
  // inactive at both, has the same linearization at both points).
  bool needsRelinearization(int k) const {
    if (fixing[k]) return true;
    if (fixed[k]) return false;
    if ((estimate[k] - theta[k]).cwiseAbs().maxCoeff() <= options.relinearize_threshold) {
      return false;
    }
    return std::any_of(factors_of[k].begin(), factors_of[k].end(), [&](int f) {
      return !graph.factors()[f]->linear() && (linearizer->activeRows(f) > 0 || errors[f] > 0.0);
    });
  }

  // Moves the linearization point of the variables that need it and marks their factors.
  // A factor whose variables are all fixed no longer contributes to the system (its blocks are
  // overridden), so it is not relinearized.
  void relinearize() {
    for (int k = 0; k < graph.variableCount(); ++k) {
      if (!fixing[k]) continue;
      fixing[k] = 0;
      fixed[k] = 1;
      // A newly fixed variable's rows and columns change even where no factor's does (the
      // coupling to a fixed predecessor is zero already).
      for (const int other : {k - 1, k, k + 1}) {
        if (other < 0 || other >= graph.variableCount() || (other == k - 1 && fixed[other])) {
          continue;
        }
        const int b = system->blockIndex(std::min(k, other), std::max(k, other));
        if (b >= 0) dirty_blocks_pending.push_back(b);
      }
      dirty_keys_pending.push_back(k);
      moved[k] = estimate[k] != theta[k];
    }
    for (int k = 0; k < graph.variableCount(); ++k) {
      if (!fixed[k]) moved[k] = needsRelinearization(k);
      if (!moved[k]) continue;
      moved[k] = 0;
      moveLinearizationPoint(k);
    }
  }

  void moveLinearizationPoint(int k) {
    theta[k] = estimate[k];
    for (const int f : factors_of[k]) {
      const auto& keys = graph.factors()[f]->keys();
      if (std::any_of(keys.begin(), keys.end(), [&](int key) { return !fixed[key]; })) {
        markDirty(f);
      }
    }
  }

  // Re-linearizes and re-assembles what is dirty; returns the lowest block that changed, or -1
  // for a non-finite linearization.
  //
  // A nonlinear factor relinearized where one of its variables' linearization points moved and
  // another's did not is linearized at a mixed point, which may make it active although it is
  // inactive at the estimate (a hinge next to an obstacle the estimate has left). Its model would
  // then pull the estimate for nothing. So the relinearization is closed: the other variables of
  // an active relinearized factor that moved beyond the threshold move their points too.
  int relinearizeDirty(IncrementalReport& report) {
    std::vector<int> linearized;
    while (!dirty_factors.empty()) {
      const auto linearize_start = Clock::now();
      const auto linearization = linearizer->linearize(theta, dirty_factors);
      report.linearize_ms += msSince(linearize_start);
      report.relinearized += static_cast<int>(dirty_factors.size());
      if (!linearization.finite) return -1;
      std::vector<int> batch;
      batch.swap(dirty_factors);
      for (const int f : batch) factor_dirty[f] = 0;
      for (const int f : batch) {
        linearized.push_back(f);
        if (graph.factors()[f]->linear() || linearizer->activeRows(f) == 0) continue;
        for (const int k : graph.factors()[f]->keys()) {
          if (!fixed[k] &&
              (estimate[k] - theta[k]).cwiseAbs().maxCoeff() > options.relinearize_threshold) {
            moveLinearizationPoint(k);  // marks its factors (this one again) for the next round
          }
        }
      }
    }
    std::vector<int> blocks, keys;
    auto addBlock = [&](int b) {
      if (!block_dirty[b]) {
        block_dirty[b] = 1;
        blocks.push_back(b);
      }
    };
    for (const int b : dirty_blocks_pending) addBlock(b);
    dirty_blocks_pending.clear();
    for (const int k : dirty_keys_pending) {
      if (!key_dirty[k]) {
        key_dirty[k] = 1;
        keys.push_back(k);
      }
    }
    dirty_keys_pending.clear();
    for (const int f : linearized) {
      const auto& fk = graph.factors()[f]->keys();
      for (const int a : fk) {
        if (!key_dirty[a]) {
          key_dirty[a] = 1;
          keys.push_back(a);
        }
        for (const int b : fk) {
          if (a <= b) addBlock(system->blockIndex(a, b));
        }
      }
    }
    linearizer->assemble(hessian, gradient, blocks, keys);
    int first = graph.variableCount();
    for (const int b : blocks) {
      block_dirty[b] = 0;
      const auto& block = system->blocks()[b];
      first = std::min(first, block.row_key);
      if (fixed[block.row_key] || fixed[block.col_key]) {
        auto target = system->block(hessian, b);
        if (block.row_key == block.col_key) {
          target.setIdentity();
        } else {
          target.setZero();
        }
      }
    }
    for (const int k : keys) {
      key_dirty[k] = 0;
      if (fixed[k]) gradient.segment(system->variableOffset(k), system->variableSize(k)).setZero();
    }
    return first;
  }

  // Factorizes the damped system from block `from` and solves it into `candidate`. The damping
  // pulls towards the estimate, not the linearization point (they differ for variables that were
  // not relinearized): the step minimizes the model plus lambda |D (theta + dx - estimate)|^2,
  //   (H + lambda D) dx = -g + lambda D (estimate - theta),
  // so that a heavily damped step stays at the estimate. Fixed variables are not damped: their
  // blocks are the identity without coupling, so a fixed prefix's factorization does not depend
  // on lambda and is kept when lambda changes. On return `from` is the first block re-eliminated.
  bool solveDamped(int& from) {
    if (lambda != factored_lambda) from = std::min(from, firstFree());
    from = std::min(from, invalid_from);
    damped = hessian;
    rhs = gradient;
    if (lambda > 0.0) {
      const auto& diagonal = system->diagonalPositions();
      for (int k = firstFree(); k < graph.variableCount(); ++k) {
        if (fixed[k]) continue;
        const int offset = system->variableOffset(k);
        for (int i = 0; i < system->variableSize(k); ++i) {
          const std::int64_t p = diagonal[static_cast<std::size_t>(offset + i)];
          const double d = lambda * std::max(hessian[p], kMinDiagonal);
          damped[p] += d;
          rhs[offset + i] -= d * (estimate[k][i] - theta[k][i]);
        }
      }
    }
    if (!solver->factorize(damped, from)) {
      invalid_from = std::min(invalid_from, from);
      return false;
    }
    invalid_from = graph.variableCount();
    factored_lambda = lambda;
    // The forward substitution before `from` is kept only if neither this right-hand side nor the
    // last one carried the damping term.
    const int solve_from = lambda > 0.0 || solved_lambda > 0.0 ? std::min(from, firstFree()) : from;
    solver->solve(rhs, step, solve_from);
    solved_lambda = lambda;
    for (int k = 0; k < graph.variableCount(); ++k) {
      candidate[k] = theta[k] - step.segment(system->variableOffset(k), system->variableSize(k));
    }
    return true;
  }

  // The graph's error at `candidate`: the factors whose variables differ from the estimate are
  // evaluated, except those the step leaves within their zero region (Factor::zeroRegion, known
  // from an earlier evaluation: exactly zero there); the others keep their errors.
  double candidateError() {
    changed_factors.clear();
    for (int k = 0; k < graph.variableCount(); ++k) {
      if (candidate[k] == estimate[k]) continue;
      for (const int f : factors_of[k]) {
        if (!factor_changed[f]) {
          factor_changed[f] = 1;
          changed_factors.push_back(f);
        }
      }
    }
    to_evaluate.clear();
    for (const int f : changed_factors) {
      if (withinZeroRegion(f)) {
        candidate_errors[f] = 0.0;
        ++skipped;
      } else {
        to_evaluate.push_back(f);
      }
    }
    linearizer->evaluate(candidate, to_evaluate, true);
    to_bound.clear();
    for (const int f : to_evaluate) {
      candidate_errors[f] = linearizer->factorError(f);
      if (candidate_errors[f] == 0.0 && !graph.factors()[f]->linear()) to_bound.push_back(f);
    }
    noteZeroPoints(candidate, to_bound);
    double sum = 0.0;  // in factor order
    for (int f = 0; f < static_cast<int>(errors.size()); ++f) {
      sum += factor_changed[f] ? candidate_errors[f] : errors[f];
    }
    return sum;
  }

  // Whether `candidate` is within factor f's recorded zero region: sum w_i |x_i - at_i| <= 1.
  bool withinZeroRegion(int f) const {
    const Eigen::VectorXd* weights = linearizer->zeroRegion(f);
    if (weights == nullptr) return false;
    const Eigen::VectorXd& at = zero_at[f];
    double sum = 0.0;
    Eigen::Index offset = 0;
    for (const int k : graph.factors()[f]->keys()) {
      const Eigen::Index n = candidate[k].size();
      sum += weights->segment(offset, n).dot((candidate[k] - at.segment(offset, n)).cwiseAbs());
      offset += n;
    }
    return sum <= 1.0;  // false for a non-finite sum
  }

  // Records where the zero regions of factors whose error the linearizer found zero at `values`
  // (and computed their regions) are centred.
  void noteZeroPoints(const Values& values, const std::vector<int>& factors) {
    for (const int f : factors) {
      if (linearizer->zeroRegion(f) == nullptr) continue;
      Eigen::VectorXd& at = zero_at[f];
      at.resize(linearizer->zeroRegion(f)->size());
      Eigen::Index offset = 0;
      for (const int k : graph.factors()[f]->keys()) {
        at.segment(offset, values[k].size()) = values[k];
        offset += values[k].size();
      }
    }
  }

  void acceptCandidate(double error) {
    for (const int f : changed_factors) errors[f] = candidate_errors[f];
    std::swap(estimate, candidate);
    current_error = error;
  }

  void clearChanged() {
    for (const int f : changed_factors) factor_changed[f] = 0;
    changed_factors.clear();
  }

  // One pass: relinearize, then Gauss-Newton, damped (Levenberg-Marquardt) only while a step
  // would raise the error. Returns false on a failure (non-finite linearization, or no positive
  // definite system even at the largest damping).
  bool pass(IncrementalReport& report, bool& stalled) {
    const int first = relinearizeDirty(report);
    if (first < 0) return false;
    const auto solve_start = Clock::now();
    bool ok = true;
    for (;;) {
      int from = first;
      const bool solved = solveDamped(from);
      report.first_key = std::min(report.first_key, from);
      if (solved) {
        const auto evaluate_start = Clock::now();
        const double error = candidateError();
        report.evaluate_ms += msSince(evaluate_start);
        const bool better =
            std::isfinite(error) && error <= current_error + kRoundOff * current_error;
        if (better) {
          acceptCandidate(error);
          clearChanged();
          lambda = lambda / kLambdaFactor < kFirstLambda ? 0.0 : lambda / kLambdaFactor;
          break;
        }
        clearChanged();
      }
      lambda = lambda == 0.0 ? kFirstLambda : lambda * kLambdaFactor;
      if (lambda > kMaxLambda) {
        // No step lowers the error: a minimum to working precision (if the systems were
        // positive definite), else a failure.
        ok = solved;
        stalled = true;
        break;
      }
    }
    report.solve_ms += msSince(solve_start);
    return ok;
  }

  IncrementalReport update(const Termination& termination) {
    const auto start = Clock::now();
    IncrementalReport report;
    report.first_key = graph.variableCount();
    const long skipped_before = skipped;
    // The new factors' errors at the estimate.
    linearizer->evaluate(estimate, new_factors);
    for (const int f : new_factors) errors[f] = linearizer->factorError(f);
    new_factors.clear();
    current_error = 0.0;
    for (const double e : errors) current_error += e;
    bool stalled = false;
    lambda = 0.0;  // Gauss-Newton first: a linear(ized) update needs no damping
    for (;;) {
      bool needed = unsolved || !dirty_factors.empty() || invalid_from < graph.variableCount();
      for (int k = 0; k < graph.variableCount() && !needed; ++k) needed = needsRelinearization(k);
      if (!needed || stalled) {
        report.status = OptimizerStatus::kConverged;
        break;
      }
      if (report.passes == options.max_passes) {
        report.status = OptimizerStatus::kMaxIterations;
        break;
      }
      if (termination.cancelled()) {
        report.status = OptimizerStatus::kCancelled;
        break;
      }
      if (termination.pastDeadline()) {
        report.status = OptimizerStatus::kDeadline;
        break;
      }
      relinearize();
      ++report.passes;
      unsolved = false;
      if (!pass(report, stalled)) {
        report.status = OptimizerStatus::kFailed;
        break;
      }
    }
    report.skipped = static_cast<int>(skipped - skipped_before);
    report.total_ms = msSince(start);
    return report;
  }

  FactorGraph graph;
  IncrementalOptions options;
  std::unique_ptr<internal::BlockSystem> system;
  std::unique_ptr<internal::Linearizer> linearizer;
  std::unique_ptr<internal::BlockTridiagonalSolver> solver;
  Values theta;      // linearization point
  Values estimate;   // theta + the accepted step
  Values candidate;  // of a pass, before it is accepted
  Eigen::VectorXd step, hessian, damped, gradient, rhs;
  std::vector<double> errors;            // per factor, at the estimate
  std::vector<double> candidate_errors;  // per factor, at the candidate (changed factors)
  // Per factor: the point of its variables (concatenated) around which the linearizer holds its
  // zero region (Linearizer::zeroRegion; none known where that is null).
  std::vector<Eigen::VectorXd> zero_at;
  std::vector<int> to_evaluate, to_bound;
  long skipped = 0;  // evaluations skipped by zero regions (for the report)
  double current_error = 0.0;
  std::vector<int> new_factors;  // added since the last update, errors not yet evaluated
  std::vector<char> factor_changed;
  std::vector<int> changed_factors;
  double factored_lambda = 0.0;  // the damping of the kept factorization
  double solved_lambda = 0.0;    // the damping of the kept forward substitution
  double lambda = 0.0;           // of the current update: kept across its passes, as in LM
  bool unsolved = true;          // the system changed since the last pass (construction)
  std::vector<char> moved;       // relinearize(): per key
  std::vector<char> fixed, fixing;
  std::vector<std::vector<int>> factors_of;  // per key, in factor order
  std::vector<char> factor_dirty, block_dirty, key_dirty;
  std::vector<int> dirty_factors;
  std::vector<int> dirty_blocks_pending;  // blocks of newly fixed variables
  std::vector<int> dirty_keys_pending;    // newly fixed variables
  int invalid_from = 0;                   // the factorization is not valid from this block on
};

IncrementalSolver::IncrementalSolver(FactorGraph graph, Values initial,
                                     const IncrementalOptions& options)
    : state_(std::make_unique<State>(std::move(graph), std::move(initial), options)) {}

IncrementalSolver::~IncrementalSolver() = default;
IncrementalSolver::IncrementalSolver(IncrementalSolver&&) noexcept = default;
IncrementalSolver& IncrementalSolver::operator=(IncrementalSolver&&) noexcept = default;

IncrementalReport IncrementalSolver::update(
    const std::vector<std::shared_ptr<const Factor>>& factors, const Termination& termination) {
  State& s = *state_;
  for (const auto& factor : factors) {
    if (!factor) throw std::invalid_argument("IncrementalSolver::update: a null factor");
    const auto& keys = factor->keys();
    for (const int a : keys) {
      if (a >= s.graph.variableCount()) {
        throw std::invalid_argument("IncrementalSolver::update: unknown key " + std::to_string(a));
      }
      for (const int b : keys) {
        if (a <= b && s.system->blockIndex(a, b) < 0) {
          throw std::invalid_argument("IncrementalSolver::update: a factor on variables " +
                                      std::to_string(a) + " and " + std::to_string(b) +
                                      " does not fit the chain (one variable or two consecutive)");
        }
      }
    }
  }
  for (const auto& factor : factors) {
    s.graph.add(factor);
    const int f = static_cast<int>(s.graph.factors().size()) - 1;
    s.linearizer->addFactor(f);
    s.noteFactor(f);
  }
  return s.update(termination);
}

void IncrementalSolver::fix(int first, int last) {
  State& s = *state_;
  if (first < 0 || last > s.graph.variableCount() || first > last) {
    throw std::out_of_range("IncrementalSolver::fix: keys [" + std::to_string(first) + ", " +
                            std::to_string(last) + ") outside the graph's " +
                            std::to_string(s.graph.variableCount()) + " variables");
  }
  for (int k = first; k < last; ++k) {
    if (!s.fixed[k]) s.fixing[k] = 1;
  }
}

bool IncrementalSolver::fixed(int key) const {
  return state_->fixed.at(static_cast<std::size_t>(key)) != 0 ||
         state_->fixing.at(static_cast<std::size_t>(key)) != 0;
}

const FactorGraph& IncrementalSolver::graph() const {
  return state_->graph;
}
const Values& IncrementalSolver::estimate() const {
  return state_->estimate;
}
double IncrementalSolver::error() const {
  return state_->graph.error(state_->estimate);
}

}  // namespace cast::graph
