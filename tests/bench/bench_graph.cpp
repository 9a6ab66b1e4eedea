// Factor-graph solver benchmarks (Release) on a synthetic trajectory-shaped problem: a chain of
// N = 41 variables of size 36 ([q; qdot] of the 18-DoF bar_lab system), with
//   - a binary factor of dim 36 between consecutive states (dense, full information noise
//     model: the shape of the GP prior), and
//   - a unary factor of dim 232 on every state with 10% non-zero rows whose Jacobian touches the
//     18 q columns only (the shape of an obstacle factor with a few active hinges).
// Parts: one linearization (1 and 2 threads), assembly, CHOLMOD analyze / factorize / solve in
// five configurations, the block-tridiagonal Cholesky, and whole LM iterations.

#include "block_system.hpp"
#include "linear_solver.hpp"
#include "linearizer.hpp"

#include "cast/graph/optimizer.hpp"

#include <benchmark/benchmark.h>

#include <memory>
#include <random>

namespace {

using cast::graph::EvalContext;
using cast::graph::Factor;
using cast::graph::FactorGraph;
using cast::graph::NoiseModel;
using cast::graph::Values;
using cast::graph::internal::BlockSystem;
using cast::graph::internal::CholmodOptions;
using cast::graph::internal::Linearizer;

constexpr int kStates = 41;
constexpr int kSize = 36;
constexpr int kDof = 18;
constexpr int kHingeRows = 232;

Eigen::MatrixXd randomMatrix(int rows, int cols, std::mt19937& rng) {
  std::normal_distribution<double> normal;
  Eigen::MatrixXd m(rows, cols);
  for (int j = 0; j < cols; ++j) {
    for (int i = 0; i < rows; ++i) m(i, j) = normal(rng);
  }
  return m;
}

// e = A x_i + B x_{i+1} - c, dense.
class PriorLikeFactor final : public Factor {
 public:
  PriorLikeFactor(int i, std::mt19937& rng, std::shared_ptr<const NoiseModel> noise)
      : Factor({i, i + 1}, std::move(noise)),
        A_(randomMatrix(kSize, kSize, rng)),
        B_(randomMatrix(kSize, kSize, rng)),
        c_(randomMatrix(kSize, 1, rng)) {}
  void evaluate(const Values& values, Eigen::Ref<Eigen::VectorXd> e,
                std::vector<Eigen::MatrixXd>* H, const EvalContext& ctx) const override {
    e = errorOf(values, H, ctx);
  }
  Eigen::VectorXd errorOf(const Values& values, std::vector<Eigen::MatrixXd>* H,
                          const EvalContext&) const {
    if (H != nullptr) {
      (*H)[0] = A_;
      (*H)[1] = B_;
    }
    return A_ * values[keys()[0]] + B_ * values[keys()[1]] - c_;
  }

 private:
  Eigen::MatrixXd A_, B_;
  Eigen::VectorXd c_;
};

// Hinges on the q half: every 10th row active (e = c - a^T q), the rest exactly zero. The
// Jacobian arrives zero-filled; only active rows are written.
class HingeLikeFactor final : public Factor {
 public:
  HingeLikeFactor(int i, std::mt19937& rng)
      : Factor({i}, NoiseModel::isotropic(kHingeRows, 0.05)),
        a_(randomMatrix(kHingeRows, kDof, rng)),
        c_(randomMatrix(kHingeRows, 1, rng)) {}
  void evaluate(const Values& values, Eigen::Ref<Eigen::VectorXd> e,
                std::vector<Eigen::MatrixXd>* H, const EvalContext& ctx) const override {
    e = errorOf(values, H, ctx);
  }
  Eigen::VectorXd errorOf(const Values& values, std::vector<Eigen::MatrixXd>* H,
                          const EvalContext&) const {
    Eigen::VectorXd e = Eigen::VectorXd::Zero(kHingeRows);
    const auto q = values[keys()[0]].head(kDof);
    for (int r = 0; r < kHingeRows; r += 10) {
      e[r] = c_[r] - a_.row(r).dot(q);
      if (H != nullptr) (*H)[0].row(r).head(kDof) = -a_.row(r);
    }
    return e;
  }

 private:
  Eigen::MatrixXd a_;
  Eigen::VectorXd c_;
};

struct Problem {
  FactorGraph graph;
  Values values;
};

const Problem& problem() {
  static const Problem instance = [] {
    Problem p;
    std::mt19937 rng(1);
    for (int k = 0; k < kStates; ++k) p.graph.addVariable(kSize);
    const Eigen::MatrixXd L = randomMatrix(kSize, kSize, rng);
    const auto information = NoiseModel::information(
        L * L.transpose() + kSize * Eigen::MatrixXd::Identity(kSize, kSize));
    for (int k = 0; k + 1 < kStates; ++k) {
      p.graph.add(std::make_shared<PriorLikeFactor>(k, rng, information));
    }
    for (int k = 0; k < kStates; ++k) p.graph.add(std::make_shared<HingeLikeFactor>(k, rng));
    for (int k = 0; k < kStates; ++k) p.values.push_back(randomMatrix(kSize, 1, rng));
    return p;
  }();
  return instance;
}

std::vector<std::vector<int>> factorKeys(const FactorGraph& graph) {
  std::vector<std::vector<int>> keys;
  for (const auto& factor : graph.factors()) keys.push_back(factor->keys());
  return keys;
}

// The assembled, Marquardt-damped system of the problem (lambda = 1e-3).
struct System {
  BlockSystem blocks;
  Eigen::VectorXd hessian;
  Eigen::VectorXd gradient;
};

const System& assembled() {
  static const System instance = [] {
    const Problem& p = problem();
    System s{BlockSystem(p.graph.variableSizes(), factorKeys(p.graph)), {}, {}};
    Linearizer linearizer(p.graph, s.blocks, 1);
    s.hessian.resize(s.blocks.nonZeros());
    s.gradient.resize(s.blocks.dimension());
    linearizer.linearize(p.values);
    linearizer.assemble(s.hessian, s.gradient);
    for (const auto pos : s.blocks.diagonalPositions()) s.hessian[pos] *= 1.0 + 1e-3;
    return s;
  }();
  return instance;
}

void BM_Linearize(benchmark::State& state) {
  const Problem& p = problem();
  const BlockSystem blocks(p.graph.variableSizes(), factorKeys(p.graph));
  Linearizer linearizer(p.graph, blocks, static_cast<int>(state.range(0)));
  int rows = 0;
  for (auto _ : state) rows = linearizer.linearize(p.values).active_rows;
  state.counters["active_rows"] = rows;
}
BENCHMARK(BM_Linearize)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond);

void BM_Assemble(benchmark::State& state) {
  const Problem& p = problem();
  const BlockSystem blocks(p.graph.variableSizes(), factorKeys(p.graph));
  Linearizer linearizer(p.graph, blocks, static_cast<int>(state.range(0)));
  linearizer.linearize(p.values);
  Eigen::VectorXd hessian(blocks.nonZeros());
  Eigen::VectorXd gradient(blocks.dimension());
  for (auto _ : state) {
    linearizer.assemble(hessian, gradient);
    benchmark::DoNotOptimize(hessian.data());
  }
  state.counters["nonzeros"] = static_cast<double>(blocks.nonZeros());
}
BENCHMARK(BM_Assemble)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond);

void BM_ErrorEvaluation(benchmark::State& state) {
  const Problem& p = problem();
  const BlockSystem blocks(p.graph.variableSizes(), factorKeys(p.graph));
  Linearizer linearizer(p.graph, blocks, static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(linearizer.error(p.values));
}
BENCHMARK(BM_ErrorEvaluation)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond);

// Arg: 0 natural + simplicial LDL^T, 1 natural + simplicial LL^T (the default),
//      2 natural + supernodal, 3 AMD + simplicial LDL^T, 4 AMD + supernodal.
CholmodOptions cholmodOptions(std::int64_t which) {
  using O = CholmodOptions::Ordering;
  using F = CholmodOptions::Factorization;
  switch (which) {
    case 1: return {O::kNatural, F::kSimplicial, true};
    case 2: return {O::kNatural, F::kSupernodal, false};
    case 3: return {O::kAmd, F::kSimplicial, false};
    case 4: return {O::kAmd, F::kSupernodal, false};
    default: return {O::kNatural, F::kSimplicial, false};
  }
}

void BM_CholmodAnalyze(benchmark::State& state) {
  const System& s = assembled();
  const CholmodOptions options = cholmodOptions(state.range(0));
  for (auto _ : state)
    benchmark::DoNotOptimize(cast::graph::internal::makeCholmodSolver(s.blocks, options));
}
BENCHMARK(BM_CholmodAnalyze)->ArgName("config")->DenseRange(0, 4)->Unit(benchmark::kMicrosecond);

void BM_CholmodFactorize(benchmark::State& state) {
  const System& s = assembled();
  const auto solver =
      cast::graph::internal::makeCholmodSolver(s.blocks, cholmodOptions(state.range(0)));
  for (auto _ : state) {
    if (!solver->factorize(s.hessian)) state.SkipWithError("not positive definite");
  }
}
BENCHMARK(BM_CholmodFactorize)->ArgName("config")->DenseRange(0, 4)->Unit(benchmark::kMicrosecond);

void BM_CholmodSolve(benchmark::State& state) {
  const System& s = assembled();
  const auto solver =
      cast::graph::internal::makeCholmodSolver(s.blocks, cholmodOptions(state.range(0)));
  solver->factorize(s.hessian);
  Eigen::VectorXd x(s.blocks.dimension());
  for (auto _ : state) {
    solver->solve(s.gradient, x);
    benchmark::DoNotOptimize(x.data());
  }
}
BENCHMARK(BM_CholmodSolve)->ArgName("config")->DenseRange(0, 4)->Unit(benchmark::kMicrosecond);

void BM_BlockTridiagonalFactorize(benchmark::State& state) {
  const System& s = assembled();
  const auto solver = cast::graph::internal::makeBlockTridiagonalSolver(s.blocks);
  for (auto _ : state) {
    if (!solver->factorize(s.hessian)) state.SkipWithError("not positive definite");
  }
}
BENCHMARK(BM_BlockTridiagonalFactorize)->Unit(benchmark::kMicrosecond);

void BM_BlockTridiagonalSolve(benchmark::State& state) {
  const System& s = assembled();
  const auto solver = cast::graph::internal::makeBlockTridiagonalSolver(s.blocks);
  solver->factorize(s.hessian);
  Eigen::VectorXd x(s.blocks.dimension());
  for (auto _ : state) {
    solver->solve(s.gradient, x);
    benchmark::DoNotOptimize(x.data());
  }
}
BENCHMARK(BM_BlockTridiagonalSolve)->Unit(benchmark::kMicrosecond);

// One LM iteration whose first step is accepted, as optimize() runs it: linearize, assemble,
// damp (lambda = 1e-3), factorize, solve, form the candidate and evaluate its error.
// Args: threads, solver (1 CHOLMOD natural + simplicial, 2 block-tridiagonal).
void BM_LmIteration(benchmark::State& state) {
  const Problem& p = problem();
  const BlockSystem blocks(p.graph.variableSizes(), factorKeys(p.graph));
  Linearizer linearizer(p.graph, blocks, static_cast<int>(state.range(0)));
  const auto solver = state.range(1) == 1
                          ? cast::graph::internal::makeCholmodSolver(blocks)
                          : cast::graph::internal::makeBlockTridiagonalSolver(blocks);
  Eigen::VectorXd hessian(blocks.nonZeros()), damped(blocks.nonZeros());
  Eigen::VectorXd gradient(blocks.dimension()), step(blocks.dimension());
  Values candidate = p.values;
  for (auto _ : state) {
    linearizer.linearize(p.values);
    linearizer.assemble(hessian, gradient);
    damped = hessian;
    for (const auto pos : blocks.diagonalPositions()) damped[pos] += 1e-3 * hessian[pos];
    if (!solver->factorize(damped)) state.SkipWithError("not positive definite");
    solver->solve(gradient, step);
    for (int k = 0; k < kStates; ++k) {
      candidate[k] = p.values[k] - step.segment(blocks.variableOffset(k), kSize);
    }
    benchmark::DoNotOptimize(linearizer.error(candidate));
  }
}
BENCHMARK(BM_LmIteration)
    ->ArgNames({"threads", "solver"})
    ->Args({1, 1})
    ->Args({2, 1})
    ->Args({1, 2})
    ->Args({2, 2})
    ->Unit(benchmark::kMillisecond);

// optimize() with an iteration cap of 1, as a planner call pays it: setup (pattern, per-factor
// buffers, threads, symbolic analysis), the initial error and the first iteration (which also
// pays CHOLMOD's numeric allocation). Counters: the optimizer's own reports (ms).
void BM_OptimizeOneIteration(benchmark::State& state) {
  const Problem& p = problem();
  cast::graph::OptimizerOptions options;
  options.termination = cast::Termination::afterIterations(1);
  options.threads = static_cast<int>(state.range(0));
  options.solver = state.range(1) == 1 ? cast::graph::OptimizerOptions::Solver::kCholmod
                                       : cast::graph::OptimizerOptions::Solver::kBlockTridiagonal;
  double setup = 0.0, iteration = 0.0, linearize = 0.0, solve = 0.0, solves = 0.0;
  for (auto _ : state) {
    const auto result = cast::graph::optimize(p.graph, p.values, options);
    setup += result.setup_ms;
    iteration += result.iterations.at(0).total_ms;
    linearize += result.iterations[0].linearize_ms;
    solve += result.iterations[0].solve_ms;
    solves += result.iterations[0].solves;
  }
  const auto runs = static_cast<double>(state.iterations());
  state.counters["setup_ms"] = setup / runs;
  state.counters["iteration_ms"] = iteration / runs;
  state.counters["linearize_ms"] = linearize / runs;
  state.counters["solve_ms"] = solve / runs;
  state.counters["solves"] = solves / runs;
}
BENCHMARK(BM_OptimizeOneIteration)
    ->ArgNames({"threads", "solver"})
    ->Args({1, 1})
    ->Args({2, 1})
    ->Args({1, 2})
    ->Args({2, 2})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
