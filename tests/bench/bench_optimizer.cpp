// The trajectory optimizer (Release) on the post-and-lintel scene with the defaults (N = 41
// support states, K = 5 interpolated points per interval, the whole 18-DoF bar_lab): robot1
// moves from over the rack to over the work table while robot2 waits, high or low. The benchmark
// time is the whole optimizeTrajectory call (graph setup included, well under 1 ms). Reported per
// run: time to convergence (the benchmark time) and, as counters, the median linearization and
// linear-solve time of one LM iteration and the iteration count; cable:1 with bar_lab's cable
// models (the cable term), cable:0 without.

#include "bench_transit.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>

namespace {

using namespace cast;

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

void BM_OptimizeToConvergence(benchmark::State& state) {
  // setup is not timed
  const planning::GpmpProblem& p = bench::transitProblem(state.range(1) == 1, state.range(2) == 1);
  planning::GpmpOptions options;
  options.threads = static_cast<int>(state.range(0));
  std::vector<double> linearize, solve, iteration;
  std::size_t iterations = 0;
  double error = 0.0;
  bool converged = true;
  for (auto _ : state) {
    const planning::GpmpResult result = planning::optimizeTrajectory(p, options);
    for (const auto& r : result.iterations) {
      linearize.push_back(r.linearize_ms);
      // One linear solve: an iteration's solve time covers every damping retry it needed.
      solve.push_back(r.solve_ms / std::max(1, r.solves));
      iteration.push_back(r.total_ms);
    }
    iterations = result.iterations.size();
    error = result.final_error;
    converged = converged && result.status == graph::OptimizerStatus::kConverged;
  }
  if (!converged) state.SkipWithError("the optimizer did not converge");
  state.counters["linearize_ms"] = median(linearize);
  state.counters["solve_ms"] = median(solve);
  state.counters["iteration_ms"] = median(iteration);
  state.counters["iterations"] = static_cast<double>(iterations);
  state.counters["final_error"] = error;
}
BENCHMARK(BM_OptimizeToConvergence)
    ->ArgNames({"threads", "low", "cable"})
    ->ArgsProduct({{1, 2}, {0, 1}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
