// The trajectory optimizer (Release) on the post-and-lintel scene with the defaults (N = 41
// support states, K = 5 interpolated points per interval, the whole 18-DoF bar_lab): robot1
// moves from over the rack to over the work table while robot2 waits, high or low. The benchmark
// time is the whole optimizeTrajectory call (graph setup included, well under 1 ms). Reported per
// run: time to convergence (the benchmark time) and, as counters, the median linearization and
// linear-solve time of one LM iteration and the iteration count.

#include "cast/api/json_parse.hpp"
#include "cast/api/scene_json.hpp"
#include "cast/planning/gpmp.hpp"
#include "cast/robot/builtin_robots.hpp"
#include "cast/robot/self_collision_pairs.hpp"

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <fstream>
#include <sstream>

namespace {

using namespace cast;

// low = false: robot1's TCP at z 1.56 from over the rack to over the table (a free transit);
// low = true: the same at z 1.16, grazing the members on the rack and the base on the table, so
// obstacle costs are active along the way.
const planning::GpmpProblem& problem(bool low) {
  static const planning::GpmpProblem high_transit = [] {
    std::ifstream in(std::string(CAST_SOURCE_DIR) + "/examples/post_and_lintel/scene.json");
    std::ostringstream text;
    text << in.rdbuf();
    const api::Scene scene = api::sceneFromJson(api::parseJson(text.str()));
    planning::GpmpProblem out;
    const auto robot = robot::loadBuiltinRobot("bar_lab");
    robot::RobotSpheres spheres = robot::fitRobotSpheres(*robot);
    auto pairs = robot::selfCollisionPairs(*robot, spheres);
    out.robot = std::make_shared<const costs::RobotCollisionModel>(robot, std::move(spheres),
                                                                   std::move(pairs));
    out.field = std::make_shared<const geometry::DistanceField>(
        geometry::DistanceField::build(scene.fieldObjects(), scene.field));
    // Tools pointing down; robot1's TCP from over the rack (3.6, 1.3) to over the table.
    Eigen::VectorXd q(18);
    q << 2.1, 1.3, 1.0, 0.0, 0.3, -0.4, 0.0, -1.4708, 0.0, 11.0, 5.0, 0.5, 0.0, 0.2, -0.3, 0.0,
        -1.4708, 0.0;
    out.start = q;
    out.goal = q;
    out.goal[0] = 5.0;
    out.goal[1] = 3.65;
    return out;
  }();
  static const planning::GpmpProblem low_transit = [] {
    planning::GpmpProblem out = high_transit;
    out.start[2] = 0.6;
    out.goal[2] = 0.6;
    return out;
  }();
  return low ? low_transit : high_transit;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

void BM_OptimizeToConvergence(benchmark::State& state) {
  const planning::GpmpProblem& p = problem(state.range(1) == 1);  // setup is not timed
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
    ->ArgNames({"threads", "low"})
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
