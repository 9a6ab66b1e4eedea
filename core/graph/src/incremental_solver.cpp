#include "cast/graph/incremental_solver.hpp"

#include "block_system.hpp"
#include "linear_solver.hpp"
#include "linearizer.hpp"

#include <algorithm>
#include <chrono>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>

namespace cast::graph {
namespace {

using Clock = std::chrono::steady_clock;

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
    delta.setZero(system->dimension());
    estimate = theta;
    fixed.assign(static_cast<std::size_t>(count), 0);
    fixing.assign(static_cast<std::size_t>(count), 0);
    factors_of.resize(static_cast<std::size_t>(count));
    block_dirty.assign(system->blocks().size(), 0);
    key_dirty.assign(static_cast<std::size_t>(count), 0);
    for (int f = 0; f < static_cast<int>(graph.factors().size()); ++f) noteFactor(f);
    invalid_from = 0;
  }

  void noteFactor(int f) {
    for (const int k : graph.factors()[f]->keys()) factors_of[k].push_back(f);
    factor_dirty.push_back(0);
    markDirty(f);
  }

  void markDirty(int f) {
    if (factor_dirty[f]) return;
    factor_dirty[f] = 1;
    dirty_factors.push_back(f);
  }

  Eigen::Ref<Eigen::VectorXd> deltaOf(int k) {
    return delta.segment(system->variableOffset(k), system->variableSize(k));
  }

  bool needsRelinearization(int k) {
    if (fixing[k]) return true;
    if (fixed[k]) return false;
    const auto d = deltaOf(k);
    return d.size() > 0 && d.cwiseAbs().maxCoeff() > options.relinearize_threshold;
  }

  // Moves the linearization point of the variables that need it and marks their factors.
  void relinearize() {
    for (int k = 0; k < graph.variableCount(); ++k) {
      if (!needsRelinearization(k)) continue;
      theta[k] += deltaOf(k);
      deltaOf(k).setZero();
      if (fixing[k]) {
        fixing[k] = 0;
        fixed[k] = 1;
      }
      for (const int f : factors_of[k]) markDirty(f);
      // A newly fixed variable's rows and columns change even where no factor's does.
      for (const int other : {k - 1, k, k + 1}) {
        if (other < 0 || other >= graph.variableCount()) continue;
        const int b = system->blockIndex(std::min(k, other), std::max(k, other));
        if (b >= 0) dirty_blocks_pending.push_back(b);
      }
    }
  }

  // One Gauss-Newton pass over the dirty factors. Returns false on a non-finite linearization or
  // a system that is not positive definite.
  bool pass(IncrementalReport& report) {
    const auto linearize_start = Clock::now();
    const auto linearization = linearizer->linearize(theta, dirty_factors);
    report.linearize_ms += msSince(linearize_start);
    report.relinearized += static_cast<int>(dirty_factors.size());
    if (!linearization.finite) return false;

    const auto solve_start = Clock::now();
    std::vector<int> blocks, keys;
    auto addBlock = [&](int b) {
      if (!block_dirty[b]) {
        block_dirty[b] = 1;
        blocks.push_back(b);
      }
    };
    for (const int b : dirty_blocks_pending) addBlock(b);
    dirty_blocks_pending.clear();
    for (const int f : dirty_factors) {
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
      factor_dirty[f] = 0;
    }
    dirty_factors.clear();
    linearizer->assemble(hessian, gradient, blocks, keys);
    int first = invalid_from;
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
    report.first_key = std::min(report.first_key, first);
    if (!solver->factorize(hessian, first)) {
      invalid_from = first;
      report.solve_ms += msSince(solve_start);
      return false;
    }
    solver->solve(gradient, step, first);
    delta = -step;
    invalid_from = graph.variableCount();
    report.solve_ms += msSince(solve_start);
    for (int k = 0; k < graph.variableCount(); ++k) estimate[k] = theta[k] + deltaOf(k);
    return true;
  }

  IncrementalReport update(const Termination& termination) {
    const auto start = Clock::now();
    IncrementalReport report;
    report.first_key = graph.variableCount();
    for (;;) {
      bool needed = !dirty_factors.empty() || invalid_from < graph.variableCount();
      for (int k = 0; k < graph.variableCount() && !needed; ++k) needed = needsRelinearization(k);
      if (!needed) {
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
      if (!pass(report)) {
        report.status = OptimizerStatus::kFailed;
        break;
      }
    }
    report.total_ms = msSince(start);
    return report;
  }

  FactorGraph graph;
  IncrementalOptions options;
  std::unique_ptr<internal::BlockSystem> system;
  std::unique_ptr<internal::Linearizer> linearizer;
  std::unique_ptr<internal::BlockTridiagonalSolver> solver;
  Values theta;     // linearization point
  Values estimate;  // theta + delta
  Eigen::VectorXd delta, step, hessian, gradient;
  std::vector<char> fixed, fixing;
  std::vector<std::vector<int>> factors_of;  // per key, in factor order
  std::vector<char> factor_dirty, block_dirty, key_dirty;
  std::vector<int> dirty_factors;
  std::vector<int> dirty_blocks_pending;  // blocks of newly fixed variables
  int invalid_from = 0;                   // the factorization is not valid from this block on
  IncrementalReport initial_report;
};

IncrementalSolver::IncrementalSolver(FactorGraph graph, Values initial,
                                     const IncrementalOptions& options)
    : state_(std::make_unique<State>(std::move(graph), std::move(initial), options)) {
  state_->initial_report = state_->update({});
}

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
const IncrementalReport& IncrementalSolver::initialReport() const {
  return state_->initial_report;
}
double IncrementalSolver::error() const {
  return state_->graph.error(state_->estimate);
}

}  // namespace cast::graph
