// The planner on generated problems (Release): scenes and start/goal pairs from
// tests/support/motion_problems.hpp (six families of bar_lab scenes, 18 problems per family by
// default), each problem planned by both methods in one run:
//   FAMILY/pipeline       planMotion to the goal configuration of each moving group (RRT-Connect
//                         seed -> GPMP -> timing -> certification);
//   FAMILY/ompl_baseline  planOmplBaseline with the same start, goal and joints;
// both with PlanOptions::time_limit_s = 10 and the other options at their defaults. Every
// certified trajectory is re-checked by the library's independent dense mesh check
// (DenseMeshCheck, not the certifier); the check is not timed.
//
// One benchmark entry per family and method, one iteration over the family's problems (its time:
// the wall time of the plans, the check left out); its counters: problems, success (certified /
// problems, all of which have valid ends), rejected (certified plans the independent check finds in
// contact), total_ms / seed_ms / search_ms / optimize_ms / certify_ms medians and p95 over every
// problem (PlanResult::timing; search_ms is the seed's RRT-Connect or direct motion without its
// simplification; for the baseline both are RRT-Connect), and over the certified plans: clearance_m (median, min of the certificate's mesh
// obstacle clearance), duration_s and length (medians; the joint-space length of the timed
// trajectory), length_ratio (median, p95, max of that length over PlanResult::seed_length). After
// the benchmarks a markdown summary with the targets, the failures and any rejections goes to
// stdout; progress goes to stderr.
//
// Flags (besides Google Benchmark's): --problems=N per family, --families=a,b (a subset of
// tables, shelves, portals, wall, pillars, clutter), --seed=S for the problem generator, --cable
// to plan and certify the pipeline's motions with bar_lab's cable models (the cable term on; the
// counter cable_clearance_median is then the certified plans' least hose clearance).

#include "cast/cable/cable_model.hpp"
#include "cast/planning/baseline.hpp"
#include "cast/robot/builtin_robots.hpp"
#include "support/motion_problems.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using namespace cast;

constexpr const char* kPipeline = "pipeline";
constexpr const char* kBaseline = "ompl_baseline";
constexpr double kTimeLimitS = 10.0;

// The targets of the issue.
constexpr double kMedianTotalTargetMs = 500.0;
constexpr double kP95TotalTargetMs = 2000.0;
constexpr double kMedianSeedTargetMs = 5.0;

// One plan of one problem by one method.
struct Run {
  std::string problem;
  planning::PlanStatus status = planning::PlanStatus::kPlanningFailed;
  std::string message;
  planning::PlanResult::Timing timing;
  // Of a certified plan:
  double clearance_m = 0.0, duration_s = 0.0, length = 0.0, seed_length = 0.0;
  double cable_m = std::numeric_limits<double>::infinity();  // the hoses' least clearance
  std::string contact;  // what the independent check found ("" = nothing)

  bool certified() const { return status == planning::PlanStatus::kSucceeded; }
};

// The cable models the pipeline plans with (--cable), null without.
std::shared_ptr<const cable::CableModels>& pipelineCables() {
  static std::shared_ptr<const cable::CableModels> models;
  return models;
}

// family -> method -> runs, filled by the benchmarks for the tables.
std::map<std::string, std::map<std::string, std::vector<Run>>>& runs() {
  static std::map<std::string, std::map<std::string, std::vector<Run>>> store;
  return store;
}

double pathLength(const planning::TimedTrajectory& trajectory) {
  double length = 0.0;
  const auto& samples = trajectory.samples;
  for (std::size_t k = 1; k < samples.size(); ++k) {
    length += (samples[k].q - samples[k - 1].q).norm();
  }
  return length;
}

// Nearest-rank percentile (NaN for no values).
double percentile(std::vector<double> values, double p) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const auto rank =
      static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(values.size())));
  return values[std::clamp<std::size_t>(rank, 1, values.size()) - 1];
}

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double minimum(const std::vector<double>& values) {
  return values.empty() ? std::numeric_limits<double>::quiet_NaN()
                        : *std::min_element(values.begin(), values.end());
}

std::string fixed(double value, int digits) {
  if (!std::isfinite(value)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, value);
  return buffer;
}

planning::PlanResult plan(const testing::ProblemFamily& family,
                          const testing::MotionProblem& problem, const std::string& method) {
  const testing::ProblemScene& scene = family.scenes[problem.scene];
  planning::MotionScene motion = scene.workspace->motionScene({}, problem.groups, {});
  const robot::RobotModel& model = scene.workspace->robot();
  planning::PlanOptions options;
  options.time_limit_s = kTimeLimitS;
  if (method == kPipeline) {
    motion.cables = pipelineCables();
    motion.certify.cables = pipelineCables();
    return planning::planMotion(motion, problem.start, problem.groupGoals(model), options);
  }
  return planning::planOmplBaseline(motion, problem.start, problem.goal, options,
                                    problem.joints(model));
}

// The figures of one plan; a certified trajectory re-checked by the independent check.
Run runOf(const testing::ProblemScene& scene, const testing::MotionProblem& problem,
          const planning::PlanResult& plan) {
  Run run;
  run.problem = problem.name;
  run.status = plan.status;
  run.message = plan.message;
  run.timing = plan.timing;
  if (run.certified()) {
    run.clearance_m = plan.certificate.obstacle.distance_m;
    run.cable_m = plan.certificate.cable.distance_m;
    run.duration_s = plan.trajectory.duration_s;
    run.length = pathLength(plan.trajectory);
    run.seed_length = plan.seed_length;
    run.contact = scene.check->firstContact(plan.trajectory);
  }
  return run;
}

// The figures of a set of runs, as the counters and the summary rows show them.
struct Figures {
  int problems = 0, certified = 0, rejected = 0;
  int certified_in_time = 0;                                          // within the time limit
  std::vector<double> total_ms, seed_ms, search_ms, optimize_ms, certify_ms;  // every run
  std::vector<double> clearance_m, duration_s, length, length_ratio;  // certified runs
  std::vector<double> cable_m;  // certified runs that checked a cable

  void add(const Run& run) {
    ++problems;
    total_ms.push_back(run.timing.total_ms);
    seed_ms.push_back(run.timing.seed_ms);
    search_ms.push_back(run.timing.search_ms);
    optimize_ms.push_back(run.timing.optimize_ms);
    certify_ms.push_back(run.timing.certify_ms);
    if (!run.certified()) return;
    ++certified;
    if (run.timing.total_ms <= kTimeLimitS * 1000.0) ++certified_in_time;
    if (!run.contact.empty()) ++rejected;
    clearance_m.push_back(run.clearance_m);
    if (std::isfinite(run.cable_m)) cable_m.push_back(run.cable_m);
    duration_s.push_back(run.duration_s);
    length.push_back(run.length);
    if (run.seed_length > 0.0) length_ratio.push_back(run.length / run.seed_length);
  }
  double success() const { return problems == 0 ? 0.0 : static_cast<double>(certified) / problems; }
};

Figures figuresOf(const std::vector<Run>& runs) {
  Figures f;
  for (const Run& run : runs) f.add(run);
  return f;
}

void benchmarkFamily(benchmark::State& state, const testing::ProblemFamily& family,
                     const std::string& method) {
  std::vector<Run>& out = runs()[family.name][method];
  out.clear();
  for (auto _ : state) {
    for (const testing::MotionProblem& problem : family.problems) {
      const planning::PlanResult result = plan(family, problem, method);
      state.PauseTiming();
      out.push_back(runOf(family.scenes[problem.scene], problem, result));
      const Run& run = out.back();
      std::cerr << "bench_motion: " << method << " " << problem.name << ": "
                << planning::planStatusName(run.status) << " in " << fixed(run.timing.total_ms, 0)
                << " ms" << (run.contact.empty() ? "" : "; REJECTED by the independent check: ")
                << run.contact << std::endl;
      state.ResumeTiming();
    }
  }
  const Figures f = figuresOf(out);
  state.counters["problems"] = f.problems;
  state.counters["success"] = f.success();
  state.counters["rejected"] = f.rejected;
  state.counters["total_ms_median"] = median(f.total_ms);
  if (!f.cable_m.empty()) state.counters["cable_clearance_median"] = median(f.cable_m);
  state.counters["total_ms_p95"] = percentile(f.total_ms, 95);
  state.counters["seed_ms_median"] = median(f.seed_ms);
  state.counters["seed_ms_p95"] = percentile(f.seed_ms, 95);
  state.counters["search_ms_median"] = median(f.search_ms);
  state.counters["search_ms_p95"] = percentile(f.search_ms, 95);
  state.counters["optimize_ms_median"] = median(f.optimize_ms);
  state.counters["optimize_ms_p95"] = percentile(f.optimize_ms, 95);
  state.counters["certify_ms_median"] = median(f.certify_ms);
  state.counters["certify_ms_p95"] = percentile(f.certify_ms, 95);
  if (f.certified > 0) {  // trajectory figures only where there are trajectories
    state.counters["clearance_m_median"] = median(f.clearance_m);
    state.counters["clearance_m_min"] = minimum(f.clearance_m);
    state.counters["duration_s_median"] = median(f.duration_s);
    state.counters["length_median"] = median(f.length);
    state.counters["length_ratio_median"] = median(f.length_ratio);
    state.counters["length_ratio_p95"] = percentile(f.length_ratio, 95);
    state.counters["length_ratio_max"] = percentile(f.length_ratio, 100);
  }
}

std::string percent(int k, int n) {
  return n == 0 ? "-" : fixed(100.0 * k / n, 1) + " %";
}

std::string meets(bool ok) {
  return ok ? "yes" : "**no**";
}

void printProblems(const std::vector<testing::ProblemFamily>& families, unsigned seed) {
  std::cout << "\n## Generated problems (seed " << seed
            << "; every start and goal valid: limits, spheres, arm meshes, independent check, "
               "bridges >= 1.5 m apart)\n\n"
               "| family | scenes | obstacles per scene | field nodes (largest) | problems | "
               "robot1 / robot2 / both | long gantry moves (> 4 m) |\n"
               "|---|---|---|---|---|---|---|\n";
  for (const testing::ProblemFamily& family : families) {
    std::size_t fewest = std::numeric_limits<std::size_t>::max(), most = 0, nodes = 0;
    for (const testing::ProblemScene& scene : family.scenes) {
      fewest = std::min(fewest, scene.obstacles.size());
      most = std::max(most, scene.obstacles.size());
      nodes = std::max(nodes, scene.workspace->field().nodeCount());
    }
    int moves[3] = {0, 0, 0}, long_moves = 0;
    for (const testing::MotionProblem& problem : family.problems) {
      ++moves[problem.groups.size() == 2 ? 2 : problem.groups[0] == "robot1" ? 0 : 1];
      if (problem.long_move) ++long_moves;
    }
    std::cout << "| " << family.name << " | " << family.scenes.size() << " | " << fewest << "-"
              << most << " | " << nodes << " | " << family.problems.size() << " | " << moves[0]
              << " / " << moves[1] << " / " << moves[2] << " | " << long_moves << " |\n";
  }
  const testing::DenseMeshCheck& check = *families.front().scenes.front().check;
  std::cout
      << "\nIndependent check: every link mesh against the obstacles, the floor and the other "
         "arm's links, a contact query per "
      << fixed(1000.0 * check.maxStep(), 1)
      << " mm of robot-point motion (|dp| <= sum_j |dq_j| lever_j, lever 1 for the gantry "
         "axes and "
      << fixed(check.revoluteLever(), 2) << " m/rad for the arm joints).\n";
}

void printResults(const std::vector<testing::ProblemFamily>& families) {
  std::cout << "\n## Results (time limit " << fixed(kTimeLimitS, 0)
            << " s; stage times over every problem, trajectory figures over the certified "
               "plans)\n\n"
               "| family | method | certified | rejected by the independent check | total ms "
               "median / p95 | seed ms median / p95 | of it RRT-Connect ms median / p95 | "
               "optimize ms median / p95 | certify ms median / p95 | clearance m median / min | "
               "duration s median | path length median | length / seed median / p95 / max |\n"
               "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  auto row = [](const std::string& family, const std::string& method, const Figures& f) {
    auto pair = [](const std::vector<double>& v, int digits) {
      return fixed(median(v), digits) + " / " + fixed(percentile(v, 95), digits);
    };
    std::cout << "| " << family << " | " << method << " | " << f.certified << "/" << f.problems
              << " (" << percent(f.certified, f.problems) << ") | " << f.rejected << " | "
              << pair(f.total_ms, 0) << " | " << pair(f.seed_ms, 1) << " | "
              << pair(f.search_ms, 1) << " | " << pair(f.optimize_ms, 0) << " | " << pair(f.certify_ms, 0) << " | "
              << fixed(median(f.clearance_m), 3) << " / " << fixed(minimum(f.clearance_m), 3)
              << " | " << fixed(median(f.duration_s), 2) << " | " << fixed(median(f.length), 2)
              << " | " << pair(f.length_ratio, 2) << " / "
              << fixed(percentile(f.length_ratio, 100), 2) << " |\n";
  };
  for (const testing::ProblemFamily& family : families) {
    for (const char* method : {kPipeline, kBaseline}) {
      row(family.name, method, figuresOf(runs()[family.name][method]));
    }
  }
  std::map<std::string, Figures> overall;
  for (const char* method : {kPipeline, kBaseline}) {
    for (const testing::ProblemFamily& family : families) {
      for (const Run& run : runs()[family.name][method]) overall[method].add(run);
    }
    row("**overall**", method, overall[method]);
  }

  std::cout << "\n## Targets (overall)\n\n| target | pipeline | OMPL baseline |\n|---|---|---|\n";
  auto target = [&](const std::string& name, auto value, auto ok) {
    std::cout << "| " << name << " |";
    for (const char* method : {kPipeline, kBaseline}) {
      const Figures& f = overall[method];
      std::cout << " " << value(f) << " " << meets(ok(f)) << " |";
    }
    std::cout << "\n";
  };
  target(
      "100 % certified within 10 s",
      [](const Figures& f) { return percent(f.certified_in_time, f.problems); },
      [](const Figures& f) { return f.problems > 0 && f.certified_in_time == f.problems; });
  target(
      "median total plan time <= 0.5 s",
      [](const Figures& f) { return fixed(median(f.total_ms), 0) + " ms"; },
      [](const Figures& f) { return median(f.total_ms) <= kMedianTotalTargetMs; });
  target(
      "p95 total plan time <= 2 s",
      [](const Figures& f) { return fixed(percentile(f.total_ms, 95), 0) + " ms"; },
      [](const Figures& f) { return percentile(f.total_ms, 95) <= kP95TotalTargetMs; });
  target(
      "median RRT-Connect (the seed's search: timing.search_ms) <= 5 ms",
      [](const Figures& f) { return fixed(median(f.search_ms), 1) + " ms"; },
      [](const Figures& f) { return median(f.search_ms) <= kMedianSeedTargetMs; });
  target(
      "(median seed with its simplification: timing.seed_ms)",
      [](const Figures& f) { return fixed(median(f.seed_ms), 1) + " ms"; },
      [](const Figures& f) { return median(f.seed_ms) <= kMedianSeedTargetMs; });
  target(
      "certified plans rejected by the independent check: 0",
      [](const Figures& f) { return std::to_string(f.rejected); },
      [](const Figures& f) { return f.rejected == 0; });

  auto list = [&](const std::string& title, auto selected, auto describe) {
    bool header = false;
    for (const char* method : {kPipeline, kBaseline}) {
      for (const testing::ProblemFamily& family : families) {
        for (const Run& run : runs()[family.name][method]) {
          if (!selected(run)) continue;
          if (!header) std::cout << "\n## " << title << "\n\n";
          header = true;
          std::cout << "- " << method << " " << run.problem << ": " << describe(run) << "\n";
        }
      }
    }
  };
  list(
      "Failures", [](const Run& run) { return !run.certified(); },
      [](const Run& run) {
        return std::string(planning::planStatusName(run.status)) +
               (run.message.empty() ? "" : ": " + run.message) + " (" +
               fixed(run.timing.total_ms, 0) + " ms)";
      });
  list(
      "Certified plans rejected by the independent check",
      [](const Run& run) { return !run.contact.empty(); },
      [](const Run& run) { return run.contact; });
}

struct BenchOptions {
  int problems = 18;  // per family
  unsigned seed = 1;
  bool cable = false;
  std::vector<std::string> families = testing::motionFamilies();
};

// Takes --problems=N, --families=a,b and --seed=S out of the arguments (Google Benchmark would
// reject them). @throws std::invalid_argument for a bad value or an unknown family.
BenchOptions takeOptions(int* argc, char** argv) {
  BenchOptions options;
  auto value = [](const char* arg, const char* flag) -> const char* {
    const std::size_t n = std::strlen(flag);
    return std::strncmp(arg, flag, n) == 0 ? arg + n : nullptr;
  };
  int out = 1;
  for (int i = 1; i < *argc; ++i) {
    if (const char* count = value(argv[i], "--problems=")) {
      options.problems = std::atoi(count);
      if (options.problems < 1) {
        throw std::invalid_argument(std::string("--problems: expected a count >= 1, got '") +
                                    count + "'");
      }
    } else if (std::strcmp(argv[i], "--cable") == 0) {
      options.cable = true;
    } else if (const char* seed = value(argv[i], "--seed=")) {
      options.seed = static_cast<unsigned>(std::strtoul(seed, nullptr, 10));
    } else if (const char* names = value(argv[i], "--families=")) {
      options.families.clear();
      std::stringstream list(names);
      for (std::string name; std::getline(list, name, ',');) {
        const auto& known = testing::motionFamilies();
        if (std::find(known.begin(), known.end(), name) == known.end()) {
          throw std::invalid_argument("--families: unknown family '" + name + "'");
        }
        options.families.push_back(name);
      }
      if (options.families.empty()) {
        throw std::invalid_argument("--families: expected at least one family");
      }
    } else {
      argv[out++] = argv[i];
    }
  }
  *argc = out;
  return options;
}

double secondsSince(std::chrono::steady_clock::time_point begin) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
}

}  // namespace

int main(int argc, char** argv) {
  const auto begin = std::chrono::steady_clock::now();
  BenchOptions options;
  try {
    options = takeOptions(&argc, argv);
  } catch (const std::invalid_argument& e) {
    std::cerr << "bench_motion: " << e.what() << std::endl;
    return 2;
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  try {
    if (options.cable) {
      const auto robot = robot::loadBuiltinRobot(robot::kDefaultRobot);
      pipelineCables() = cable::findCableModels(
          *robot, robot::builtinRobotsDir() / std::string(robot::kDefaultRobot));
      if (!pipelineCables()) throw std::runtime_error("--cable: bar_lab has no cable models");
    }
    std::vector<testing::ProblemFamily> families;
    testing::ProblemOptions generate;
    generate.seed = options.seed;
    generate.problems = options.problems;
    for (const std::string& name : options.families) {
      const auto family_begin = std::chrono::steady_clock::now();
      families.push_back(testing::generateFamily(name, generate));
      std::cerr << "bench_motion: generated " << name << " (" << families.back().scenes.size()
                << " scenes, " << families.back().problems.size() << " problems) in "
                << fixed(secondsSince(family_begin), 1) << " s" << std::endl;
    }
    const double generation_s = secondsSince(begin);
    for (const testing::ProblemFamily& family : families) {
      for (const char* method : {kPipeline, kBaseline}) {
        benchmark::RegisterBenchmark(
            (family.name + "/" + method).c_str(),
            [&family, method](benchmark::State& state) { benchmarkFamily(state, family, method); })
            ->Iterations(1)
            ->Unit(benchmark::kMillisecond);
      }
    }
    benchmark::RunSpecifiedBenchmarks();
    printProblems(families, options.seed);
    printResults(families);
    std::cout << "\nWall time: " << fixed(secondsSince(begin), 0) << " s (generating the problems "
              << fixed(generation_s, 0) << " s)\n"
              << std::flush;
  } catch (const std::exception& e) {
    std::cerr << "bench_motion: " << e.what() << std::endl;
    return 1;
  }
  benchmark::Shutdown();
  return 0;
}
