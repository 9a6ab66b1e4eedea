// Execution (Release): folding a measurement into a converged plan. The graph is bench_optimizer's
// free transit (N = 41, K = 5, the whole 18-DoF bar_lab, converged with the planner's defaults);
// the measurement moves bridge1_joint_EA_X by 5 cm at support state k = 5, 20 or 35 (sigma
// 0.01 m), with the past free. Compared in the same run:
//   - EstimatorUpdate: TrajectoryEstimator::add, the incremental update (the estimator is built
//     outside the timed region, as a live execution keeps it);
//   - BatchReSolve: Levenberg-Marquardt on the same graph with the measurement, warm-started at
//     the plan, with the planner's settings.
// And the whole update of an execution (MotionExecution::apply: checks, estimator, re-planned
// and checked remainder), streamed from the simulated cell at 10 and 50 Hz along the same plan
// timed as the planner times it, on a cell without lag (complete feedforward, no bumps) and on
// the default lagging, bumped cell: ExecutionUpdate reports the median and p99 update time of the
// measurements in the first, middle and last third of the motion, the largest deviation from the
// remainder executed, and the remainder-start gap (each offered remainder's first configuration
// against the measurement it answers: median and largest).
// And executions of the generated problems of bench_motion (support/motion_problems.hpp: six
// families, 4 problems each): every certified plan executed on the simulated cell at 10 Hz
// (planning::simulateExecution, the default lagging, bumped cell); GeneratedProblems reports the
// median and p99 over the plans of their median update times, the remainders offered and
// refused per update, and the largest remainder-start gap.
// Counters: cpu_ms (the process's CPU time per update, the figure GTSAM's iSAM2 was measured in
// on this machine type: 16 / 3.2 / 1.0 ms at k = 5 / 20 / 35), the passes and factor
// relinearizations of an update, and cost_rel, the update's cost relative to a batch solve of the
// same graph converged to 1e-12 (0 is exact; the target is |cost_rel| <= 1e-6).

#include "bench_transit.hpp"
#include "support/motion_problems.hpp"

#include "cast/gp/measurement_factor.hpp"
#include "cast/planning/execution.hpp"
#include "cast/planning/simulated_cell.hpp"
#include "cast/planning/trajectory_estimator.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <map>
#include <stdexcept>

namespace {

using namespace cast;

struct Converged {
  planning::GpmpOptions options;
  std::vector<Eigen::VectorXd> states;
  int joint = -1;  // bridge1_joint_EA_X
};

const Converged& converged(int threads) {
  static std::map<int, Converged> cache;
  auto [it, inserted] = cache.try_emplace(threads);
  Converged& c = it->second;
  if (inserted) {
    const planning::GpmpProblem& problem = bench::transitProblem(false);
    c.options.threads = threads;
    const planning::GpmpResult plan = planning::optimizeTrajectory(problem, c.options);
    if (plan.status != graph::OptimizerStatus::kConverged) {
      throw std::runtime_error("the transit did not converge");
    }
    c.states = plan.states;
    const robot::RobotModel& model = problem.robot->robot();
    for (int i = 0; i < model.dof(); ++i) {
      if (model.actuatedJoint(i).name == "bridge1_joint_EA_X") c.joint = i;
    }
  }
  return c;
}

planning::JointMeasurement gantryMoved(const Converged& c, int k, double dt) {
  planning::JointMeasurement z;
  z.time_s = k * dt;
  z.joints = {c.joint};
  z.q = Eigen::VectorXd::Constant(1, c.states[static_cast<std::size_t>(k)][c.joint] + 0.05);
  z.sigma_q = Eigen::VectorXd::Constant(1, 0.01);
  return z;
}

double processCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

// The same graph as the estimator's after the update, solved by LM from the plan.
graph::OptimizerResult batchSolve(const Converged& c, int k, const graph::OptimizerOptions& lm,
                                  double* dt_out = nullptr) {
  const planning::GpmpProblem& problem = bench::transitProblem(false);
  planning::GpmpGraph built = planning::buildGpmpGraph(problem, c.options);
  const planning::JointMeasurement z = gantryMoved(c, k, built.dt);
  built.graph.add(
      std::make_shared<gp::JointMeasurementFactor>(k, problem.robot->robot().dof(), z.joints, z.q,
                                                   false, graph::NoiseModel::diagonal(z.sigma_q)));
  graph::OptimizerOptions options = lm;
  options.threads = built.threads;
  options.project = built.project;
  if (dt_out != nullptr) *dt_out = built.dt;
  return graph::optimize(built.graph, c.states, options);
}

double reconvergedCost(const Converged& c, int k) {
  graph::OptimizerOptions tight = c.options.optimizer;
  tight.relative_decrease = 1e-12;
  tight.absolute_decrease = 0.0;
  tight.termination = cast::Termination::afterIterations(1000);
  return batchSolve(c, k, tight).final_error;
}

void BM_EstimatorUpdate(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  const Converged& c = converged(static_cast<int>(state.range(1)));
  const planning::GpmpProblem& problem = bench::transitProblem(false);
  double cpu = 0.0, cost = 0.0;
  int passes = 0, relinearized = 0, first_key = 0;
  double linearize_ms = 0.0, solve_ms = 0.0, evaluate_ms = 0.0;
  int skipped = 0;
  for (auto _ : state) {
    state.PauseTiming();
    planning::TrajectoryEstimator estimator(problem, c.options, c.states);
    const planning::JointMeasurement z = gantryMoved(c, k, estimator.dt());
    state.ResumeTiming();
    const double cpu_start = processCpuMs();
    const graph::IncrementalReport report = estimator.add({z});
    cpu += processCpuMs() - cpu_start;
    state.PauseTiming();
    if (report.status == graph::OptimizerStatus::kFailed) state.SkipWithError("update failed");
    passes = report.passes;
    relinearized = report.relinearized;
    first_key = report.first_key;
    linearize_ms = report.linearize_ms;
    solve_ms = report.solve_ms;
    evaluate_ms = report.evaluate_ms;
    skipped = report.skipped;
    cost = estimator.solver().error();
    state.ResumeTiming();
  }
  const double reference = reconvergedCost(c, k);
  state.counters["cpu_ms"] = cpu / static_cast<double>(state.iterations());
  state.counters["passes"] = passes;
  state.counters["relinearized"] = relinearized;
  state.counters["first_key"] = first_key;
  state.counters["linearize_ms"] = linearize_ms;
  state.counters["solve_ms"] = solve_ms;
  state.counters["evaluate_ms"] = evaluate_ms;
  state.counters["skipped"] = skipped;
  state.counters["cost_rel"] = (cost - reference) / reference;
}
BENCHMARK(BM_EstimatorUpdate)
    ->ArgNames({"k", "threads"})
    ->ArgsProduct({{5, 20, 35}, {1, 2}})
    ->Unit(benchmark::kMillisecond);

void BM_BatchReSolve(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  const Converged& c = converged(static_cast<int>(state.range(1)));
  double cpu = 0.0, cost = 0.0;
  std::size_t iterations = 0;
  for (auto _ : state) {
    const double cpu_start = processCpuMs();
    const graph::OptimizerResult result = batchSolve(c, k, c.options.optimizer);
    cpu += processCpuMs() - cpu_start;
    cost = result.final_error;
    iterations = result.iterations.size();
  }
  const double reference = reconvergedCost(c, k);
  state.counters["cpu_ms"] = cpu / static_cast<double>(state.iterations());
  state.counters["iterations"] = static_cast<double>(iterations);
  state.counters["cost_rel"] = (cost - reference) / reference;
}
BENCHMARK(BM_BatchReSolve)
    ->ArgNames({"k", "threads"})
    ->ArgsProduct({{5, 20, 35}, {1, 2}})
    ->Unit(benchmark::kMillisecond);

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto n = static_cast<double>(v.size());
  return v[static_cast<std::size_t>(std::min(n - 1.0, std::floor(q * n)))];
}

void BM_ExecutionUpdate(benchmark::State& state) {
  const double rate = static_cast<double>(state.range(0));
  // lagging 0: a servo with complete feedforward and no bumps; 1: the default cell (a 2 cm
  // following error at 1 m/s, a bump every 10 s on average).
  planning::CellOptions cell_options;
  if (state.range(1) == 0) cell_options.following_error_s = cell_options.bumps_per_s = 0.0;
  const Converged& c = converged(1);
  const planning::GpmpProblem& problem = bench::transitProblem(false);
  const robot::RobotModel& model = problem.robot->robot();
  // The plan as the pipeline hands it out: ends exact, knot velocities from the positions.
  std::vector<Eigen::VectorXd> states = c.states;
  const int dof = model.dof();
  states.front().tail(dof).setZero();
  states.back().tail(dof).setZero();
  const double dt = c.options.duration_s / (c.options.support_states - 1);
  states = planning::velocitiesFromPositions(std::move(states), dt);
  const planning::TimingOptions timing;
  const planning::TimedTrajectory first = planning::timeParameterize(model, states, dt, timing);
  std::vector<double> phases[3];
  int replanned = 0, refused = 0;
  std::vector<double> estimator_ms, replan_ms, passes, phase_estimator[3], phase_passes[3];
  std::vector<double> gaps, deviations;
  for (auto _ : state) {
    state.PauseTiming();
    planning::MotionExecution execution(problem, c.options, states, timing, first);
    planning::SimulatedCell cell(model, states.front().head(dof), cell_options);
    state.ResumeTiming();
    for (double t = 1.0 / rate; t < first.duration_s; t += 1.0 / rate) {
      planning::ExecutionMeasurement m;
      m.t = t;
      for (int j = 0; j < dof; ++j) m.joints.push_back(j);
      m.q = cell.advance(t, [&](double time) { return execution.plannedAt(time); });
      m.sigma_q = Eigen::VectorXd::Constant(dof, 5e-4);
      const planning::ExecutionUpdate update = execution.apply({m});
      const int phase = std::min(2, static_cast<int>(3.0 * t / first.duration_s));
      phases[phase].push_back(update.update_ms);
      estimator_ms.push_back(update.estimator_ms);
      replan_ms.push_back(update.replan_ms);
      phase_estimator[phase].push_back(update.estimator_ms);
      phase_passes[phase].push_back(update.estimator.passes);
      passes.push_back(update.estimator.passes);
      replanned += update.replanned ? 1 : 0;
      refused += update.replanned ? 0 : 1;
      deviations.push_back(update.deviation);
      if (update.replanned) gaps.push_back((execution.plannedAt(t) - m.q).cwiseAbs().maxCoeff());
    }
  }
  const char* names[] = {"early", "mid", "late"};
  for (int p = 0; p < 3; ++p) {
    state.counters[std::string(names[p]) + "_median_ms"] = quantile(phases[p], 0.5);
    state.counters[std::string(names[p]) + "_p99_ms"] = quantile(phases[p], 0.99);
    state.counters[std::string(names[p]) + "_estimator_ms"] = quantile(phase_estimator[p], 0.5);
    state.counters[std::string(names[p]) + "_passes"] = quantile(phase_passes[p], 0.5);
  }
  state.counters["estimator_median_ms"] = quantile(estimator_ms, 0.5);
  state.counters["replan_median_ms"] = quantile(replan_ms, 0.5);
  state.counters["passes_median"] = quantile(passes, 0.5);
  state.counters["deviation_max_mm"] = 1000.0 * quantile(deviations, 1.0);
  state.counters["start_gap_median_mm"] = 1000.0 * quantile(gaps, 0.5);
  state.counters["start_gap_max_mm"] = 1000.0 * quantile(gaps, 1.0);
  state.counters["replanned"] = replanned / static_cast<double>(state.iterations());
  state.counters["refused"] = refused / static_cast<double>(state.iterations());
}
BENCHMARK(BM_ExecutionUpdate)
    ->ArgNames({"hz", "lagging"})
    ->ArgsProduct({{10, 50}, {0, 1}})
    ->Unit(benchmark::kMillisecond);

void BM_GeneratedProblems(benchmark::State& state) {
  std::vector<double> medians, p99s;
  double offered = 0.0, refused = 0.0, updates = 0.0, flagged = 0.0, start_gap_max = 0.0;
  int executed = 0, plans = 0;
  for (auto _ : state) {
    for (const std::string& name : testing::motionFamilies()) {
      testing::ProblemOptions generate;
      generate.problems = 4;
      const testing::ProblemFamily family = testing::generateFamily(name, generate);
      for (const testing::MotionProblem& problem : family.problems) {
        const testing::ProblemScene& scene = family.scenes[problem.scene];
        const planning::MotionScene motion = scene.workspace->motionScene({}, problem.groups, {});
        planning::PlanOptions options;
        options.time_limit_s = 10.0;
        const planning::PlanResult plan = planning::planMotion(
            motion, problem.start, problem.groupGoals(scene.workspace->robot()), options);
        ++plans;
        if (plan.status != planning::PlanStatus::kSucceeded) continue;
        const planning::ExecutionSummary e =
            planning::simulateExecution(motion, plan, options, 10.0);
        ++executed;
        medians.push_back(e.update_median_ms);
        p99s.push_back(e.update_p99_ms);
        offered += e.replanned;
        refused += e.refused;
        flagged += e.flagged;
        updates += e.updates;
        start_gap_max = std::max(start_gap_max, e.start_gap_max);
      }
    }
  }
  state.counters["plans"] = plans;
  state.counters["executed"] = executed;
  state.counters["update_median_ms"] = quantile(medians, 0.5);
  state.counters["update_p99_of_medians_ms"] = quantile(medians, 0.99);
  state.counters["update_p99_median_ms"] = quantile(p99s, 0.5);
  state.counters["offered_per_update"] = updates > 0 ? offered / updates : 0.0;
  state.counters["refused_per_update"] = updates > 0 ? refused / updates : 0.0;
  state.counters["flagged"] = flagged;
  state.counters["start_gap_max_mm"] = 1000.0 * start_gap_max;
}
BENCHMARK(BM_GeneratedProblems)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
