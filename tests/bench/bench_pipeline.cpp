// The motion pipeline against an OMPL baseline (Release) on the post-and-lintel build
// (examples/post_and_lintel/assembly.json). The assembly runs once as `cast assemble` runs it;
// every planned maneuver that succeeds is recorded with its scene, start and goal configuration
// (after IK) and then replayed `--runs` times (default 3) by each method:
//   pipeline/NN_name       planMotion to the recorded goal configuration (IK is out of the
//                          comparison): RRT-Connect seed -> GPMP -> timing -> certification;
//   ompl_baseline/NN_name  planOmplBaseline: the same RRT-Connect in the same subspace, OMPL's
//                          reduceVertices + shortcutPath + smoothBSpline -> the same timing ->
//                          certification.
// NN is the maneuver's number in the assembly (as in `cast assemble --format table`). One
// benchmark row per maneuver and method: the benchmark time is the mean wall time of one plan;
// the counters are medians over the runs (success: the fraction of runs certified):
//   plan_ms, rrt_ms        the planner's total and seed time (the pipeline's seed includes its
//                          shortcutting, the baseline's is RRT-Connect alone);
//   path_length            sum over consecutive trajectory samples of the joint-space norm;
//   peak_jerk              max over samples and joints of |qdd_{k+1} - qdd_k| / (t_{k+1} - t_k),
//                          intervals shorter than half the sample period left out (the last one);
//   duration_s, mesh_clearance_m, self_clearance_m   of the timed, certified trajectory;
//   end_clearance_m        the mesh obstacle clearance of the start and goal themselves (the most
//                          any path between them can keep).
// The clearance target (>= 0.10 m outside the scripted nail approaches, all of which are scripted
// maneuvers) is judged against min(0.10 m, end_clearance_m) less 5 mm: a planned maneuver that
// starts or ends near a grasp cannot keep more clearance than its ends have.
// After the benchmarks a markdown summary (medians over maneuvers, targets, pipeline / baseline)
// and a per-maneuver table go to stdout; progress goes to stderr.

#include "cast/api/assembly_json.hpp"
#include "cast/api/json_parse.hpp"
#include "cast/planning/assembly.hpp"
#include "cast/planning/baseline.hpp"
#include "cast/robot/builtin_robots.hpp"
#include "cast/robot/self_collision_pairs.hpp"

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using namespace cast;

constexpr const char* kPipeline = "pipeline";
constexpr const char* kBaseline = "ompl_baseline";

// The targets of the issue (the seed paper's figures).
constexpr double kRrtInitTargetMs = 10.0;
constexpr double kOfflineGenerationTargetMs = 1000.0;
constexpr double kClearanceTargetM = 0.10;
constexpr double kClearanceSlackM = 0.005;  // near an end the path may dip slightly below it

struct RecordedManeuver {
  std::string label;  // "NN_name"
  std::string step;
  planning::MotionScene scene;  // shared_ptrs keep the snapshot alive after the assembly moves on
  Eigen::VectorXd start;
  Eigen::VectorXd goal;  // the configuration the assembly's plan reached (after IK)
  std::vector<std::string> groups;
  std::vector<int> joints;       // the groups' stacked indices, sorted
  double end_clearance_m = 0.0;  // mesh obstacle clearance of the start and the goal (min)
  planning::PlanResult in_run;   // the assembly's own plan (IK included)
};

struct RunFigures {
  bool success = false;
  double plan_ms = 0.0, rrt_ms = 0.0;
  double path_length = 0.0, peak_jerk = 0.0, duration_s = 0.0;
  double mesh_clearance_m = 0.0, self_clearance_m = 0.0;
  bool clear = false;  // meets the clearance target
  std::string status;
  double seed_length = 0.0;                     // PlanResult::seed_length
  planning::CostReport initial_costs, final_costs;  // the pipeline's optimizer
};

struct Recorded {
  planning::AssemblyTask task;
  std::vector<RecordedManeuver> maneuvers;
};

// method -> maneuver label -> runs, filled by the benchmarks for the tables.
std::map<std::string, std::map<std::string, std::vector<RunFigures>>>& figures() {
  static std::map<std::string, std::map<std::string, std::vector<RunFigures>>> store;
  return store;
}

std::string fixed(double value, int digits) {
  if (!std::isfinite(value)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, value);
  return buffer;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double pathLength(const planning::TimedTrajectory& trajectory) {
  double length = 0.0;
  const auto& samples = trajectory.samples;
  for (std::size_t k = 1; k < samples.size(); ++k)
    length += (samples[k].q - samples[k - 1].q).norm();
  return length;
}

double peakJerk(const planning::TimedTrajectory& trajectory, double rate_hz) {
  double peak = 0.0;
  const auto& samples = trajectory.samples;
  for (std::size_t k = 1; k < samples.size(); ++k) {
    const double dt = samples[k].t - samples[k - 1].t;
    if (dt < 0.5 / rate_hz) continue;  // the short last interval would amplify any step in qdd
    peak = std::max(peak, (samples[k].qdd - samples[k - 1].qdd).cwiseAbs().maxCoeff() / dt);
  }
  return peak;
}

// The mesh obstacle clearance at q: the certifier checks only links that move, so the probe
// moves q by 1e-6 (m or rad) toward `toward`.
double clearanceAt(const planning::MotionScene& scene, const Eigen::VectorXd& q,
                   const Eigen::VectorXd& toward, const planning::CertifyOptions& options) {
  const Eigen::VectorXd direction = toward - q;
  if (direction.norm() == 0.0) return std::numeric_limits<double>::infinity();
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(q.size());
  planning::TimedTrajectory probe;
  probe.samples = {{0.0, q, zero, zero}, {1.0, q + 1e-6 * direction.normalized(), zero, zero}};
  probe.duration_s = 1.0;
  return scene.certifier->certify(*scene.robot, scene.certify, probe, options).obstacle.distance_m;
}

RunFigures figuresOf(const planning::PlanResult& plan, const planning::PlanOptions& options,
                     double end_clearance_m) {
  RunFigures f;
  f.success = plan.status == planning::PlanStatus::kSucceeded;
  f.status = planning::planStatusName(plan.status);
  if (!plan.message.empty()) f.status += ": " + plan.message;
  f.plan_ms = plan.timing.total_ms;
  f.rrt_ms = plan.timing.seed_ms;
  if (f.success) {
    f.path_length = pathLength(plan.trajectory);
    f.peak_jerk = peakJerk(plan.trajectory, options.timing.rate_hz);
    f.duration_s = plan.trajectory.duration_s;
    f.mesh_clearance_m = plan.certificate.obstacle.distance_m;
    f.self_clearance_m = plan.certificate.self.distance_m;
    f.clear = f.mesh_clearance_m >= std::min(kClearanceTargetM, end_clearance_m) - kClearanceSlackM;
    f.seed_length = plan.seed_length;
    f.initial_costs = plan.initial_costs;
    f.final_costs = plan.final_costs;
  }
  return f;
}

std::string labelOf(int number, const std::string& name) {
  char prefix[16];
  std::snprintf(prefix, sizeof prefix, "%02d_", number);
  std::string label = prefix + name;
  for (std::size_t i = 3; i < label.size(); ++i) {
    if (!std::isalnum(static_cast<unsigned char>(label[i]))) label[i] = '_';
  }
  return label;
}

// Loads the example, builds the workspace as `cast assemble` does and runs the assembly once,
// recording every planned maneuver that succeeded.
Recorded recordAssembly() {
  const std::string file = std::string(CAST_SOURCE_DIR) + "/examples/post_and_lintel/assembly.json";
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + file);
  std::ostringstream text;
  text << in.rdbuf();
  const nlohmann::json request = api::parseJson(text.str());
  api::Scene scene = api::assemblySceneFromJson(request);
  const auto model = robot::loadBuiltinRobot(scene.robot.empty() ? "bar_lab" : scene.robot);
  std::vector<std::string> ids;
  for (const api::SceneObject& object : scene.objects) ids.push_back(object.id);
  Recorded recorded;
  recorded.task = api::assemblyTaskFromJson(request, *model, ids);

  std::cerr << "bench_pipeline: fitting spheres, building the field..." << std::endl;
  robot::RobotSpheres spheres = robot::fitRobotSpheres(*model);
  auto pairs = robot::selfCollisionPairs(*model, spheres);
  std::vector<planning::WorkspaceObject> objects;
  for (api::SceneObject& object : scene.objects) {
    objects.push_back({object.id, std::move(object.mesh_W), object.X_WO});
  }
  planning::WorkspaceOptions options;
  options.field = scene.field;
  planning::Workspace workspace(model, std::move(spheres), std::move(pairs), std::move(objects),
                                options);

  // Maneuver numbers in the assembly, by (step, name).
  std::map<std::pair<std::size_t, std::string>, int> numbers;
  std::map<std::pair<std::size_t, std::string>, std::vector<std::string>> groups;
  int number = 0;
  for (std::size_t s = 0; s < recorded.task.steps.size(); ++s) {
    for (const planning::Maneuver& m : recorded.task.steps[s].maneuvers) {
      numbers[{s, m.name}] = ++number;
      for (const auto& [group, goal] : m.goal) groups[{s, m.name}].push_back(group);
    }
  }
  const auto observer = [&](const planning::ManeuverResult& result,
                            const planning::MotionScene& motion_scene,
                            const Eigen::VectorXd& start) {
    if (result.scripted || result.plan.status != planning::PlanStatus::kSucceeded) return;
    RecordedManeuver m;
    m.label = labelOf(numbers.at({result.step, result.name}), result.name);
    m.step = recorded.task.steps[result.step].name;
    m.scene = motion_scene;
    m.start = start;
    m.goal = result.plan.goal;
    m.groups = groups.at({result.step, result.name});
    for (const std::string& g : m.groups) {
      const auto& q = model->findGroup(g)->q_indices;
      m.joints.insert(m.joints.end(), q.begin(), q.end());
    }
    std::sort(m.joints.begin(), m.joints.end());
    m.in_run = result.plan;
    m.end_clearance_m =
        std::min(clearanceAt(m.scene, m.start, m.goal, recorded.task.options.certify),
                 clearanceAt(m.scene, m.goal, m.start, recorded.task.options.certify));
    std::cerr << "bench_pipeline: recorded " << m.label << " (planned in the assembly in "
              << fixed(m.in_run.timing.total_ms, 0) << " ms, mesh clearance "
              << fixed(m.in_run.certificate.obstacle.distance_m, 3) << " m; at its ends "
              << fixed(m.end_clearance_m, 3) << " m)" << std::endl;
    recorded.maneuvers.push_back(std::move(m));
  };
  const planning::AssemblyResult result = planning::runAssembly(
      workspace, recorded.task,
      [](std::size_t done, std::size_t total, const std::string& what) {
        std::cerr << "bench_pipeline: assembly [" << done << "/" << total << "] " << what
                  << std::endl;
      },
      observer);
  if (!result.succeeded) {
    std::cerr << "bench_pipeline: the assembly stopped (" << result.failure
              << "); benchmarking the maneuvers planned before it" << std::endl;
  }
  return recorded;
}

void replay(benchmark::State& state, const Recorded& recorded, const RecordedManeuver& m,
            const std::string& method) {
  const planning::PlanOptions& options = recorded.task.options;
  const robot::RobotModel& model = m.scene.robot->robot();
  std::map<std::string, planning::GroupGoal> goals;
  for (const std::string& g : m.groups) {
    const auto& q = model.findGroup(g)->q_indices;
    Eigen::VectorXd values(static_cast<Eigen::Index>(q.size()));
    for (std::size_t i = 0; i < q.size(); ++i) values[static_cast<Eigen::Index>(i)] = m.goal[q[i]];
    goals[g] = planning::GroupGoal::toConfiguration(values);
  }
  std::vector<RunFigures>& runs = figures()[method][m.label];
  runs.clear();
  for (auto _ : state) {
    const planning::PlanResult plan =
        method == kPipeline
            ? planning::planMotion(m.scene, m.start, goals, options)
            : planning::planOmplBaseline(m.scene, m.start, m.goal, options, m.joints);
    runs.push_back(figuresOf(plan, options, m.end_clearance_m));
    const RunFigures& f = runs.back();
    std::cerr << "bench_pipeline: " << method << "/" << m.label << " run " << runs.size() << ": "
              << f.status << " in " << fixed(f.plan_ms, 0) << " ms" << std::endl;
  }
  auto medianOf = [&](double RunFigures::*field, bool successful_only) {
    std::vector<double> values;
    for (const RunFigures& f : runs) {
      if (!successful_only || f.success) values.push_back(f.*field);
    }
    return median(values);
  };
  const auto succeeded =
      std::count_if(runs.begin(), runs.end(), [](const RunFigures& f) { return f.success; });
  state.counters["success"] = static_cast<double>(succeeded) / static_cast<double>(runs.size());
  state.counters["plan_ms"] = medianOf(&RunFigures::plan_ms, false);
  state.counters["rrt_ms"] = medianOf(&RunFigures::rrt_ms, false);
  state.counters["end_clearance_m"] = m.end_clearance_m;
  if (succeeded > 0) {  // trajectory figures only where there is a trajectory
    state.counters["path_length"] = medianOf(&RunFigures::path_length, true);
    state.counters["peak_jerk"] = medianOf(&RunFigures::peak_jerk, true);
    state.counters["duration_s"] = medianOf(&RunFigures::duration_s, true);
    state.counters["mesh_clearance_m"] = medianOf(&RunFigures::mesh_clearance_m, true);
    state.counters["self_clearance_m"] = medianOf(&RunFigures::self_clearance_m, true);
  } else {
    state.SkipWithError(("no certified trajectory: " + runs.back().status).c_str());
  }
}

// Per method over the maneuvers it ran: medians of the per-maneuver medians, extremes, counts.
struct MethodSummary {
  int maneuvers = 0, runs = 0, succeeded = 0, maneuvers_all_succeeded = 0;
  int runs_clear = 0;  // certified runs that meet the clearance target
  double plan_ms = 0.0, rrt_ms = 0.0, path_length = 0.0, peak_jerk = 0.0, duration_s = 0.0;
  double median_clearance_m = 0.0, self_clearance_m = 0.0;
  double min_clearance_m = std::numeric_limits<double>::quiet_NaN();
};

MethodSummary summarize(const std::map<std::string, std::vector<RunFigures>>& by_maneuver) {
  MethodSummary s;
  std::vector<double> plan, rrt, length, jerk, duration, clearance, self;
  for (const auto& [label, runs] : by_maneuver) {
    if (runs.empty()) continue;
    ++s.maneuvers;
    std::vector<double> p, r, l, j, d, c, sc;
    for (const RunFigures& f : runs) {
      ++s.runs;
      p.push_back(f.plan_ms);
      r.push_back(f.rrt_ms);
      if (!f.success) continue;
      ++s.succeeded;
      l.push_back(f.path_length);
      j.push_back(f.peak_jerk);
      d.push_back(f.duration_s);
      c.push_back(f.mesh_clearance_m);
      sc.push_back(f.self_clearance_m);
      if (f.clear) ++s.runs_clear;
      if (!(f.mesh_clearance_m >= s.min_clearance_m)) s.min_clearance_m = f.mesh_clearance_m;
    }
    if (static_cast<std::size_t>(std::count_if(runs.begin(), runs.end(), [](const RunFigures& f) {
          return f.success;
        })) == runs.size()) {
      ++s.maneuvers_all_succeeded;
    }
    plan.push_back(median(p));
    rrt.push_back(median(r));
    if (l.empty()) continue;
    length.push_back(median(l));
    jerk.push_back(median(j));
    duration.push_back(median(d));
    clearance.push_back(median(c));
    self.push_back(median(sc));
  }
  s.plan_ms = median(plan);
  s.rrt_ms = median(rrt);
  s.path_length = median(length);
  s.peak_jerk = median(jerk);
  s.duration_s = median(duration);
  s.median_clearance_m = median(clearance);
  s.self_clearance_m = median(self);
  return s;
}

std::string ratio(double ours, double theirs) {
  if (!std::isfinite(ours) || !std::isfinite(theirs) || theirs == 0.0) return "-";
  return fixed(ours / theirs, 2);
}

std::string meets(bool ok) {
  return ok ? "yes" : "**no**";
}

void printTables(const Recorded& recorded) {
  const MethodSummary ours = summarize(figures()[kPipeline]);
  const MethodSummary base = summarize(figures()[kBaseline]);
  auto count = [](int k, int n) { return std::to_string(k) + "/" + std::to_string(n); };
  std::cout << "\n## Pipeline vs OMPL baseline (post_and_lintel, planned maneuvers; medians over "
               "maneuvers of each maneuver's median over its runs)\n\n"
               "| metric | pipeline | OMPL baseline | pipeline / baseline | target | pipeline "
               "meets | baseline meets |\n"
               "|---|---|---|---|---|---|---|\n";
  auto row = [](const std::string& metric, double a, double b, int digits,
                const std::string& target, const std::string& ma, const std::string& mb) {
    std::cout << "| " << metric << " | " << fixed(a, digits) << " | " << fixed(b, digits) << " | "
              << ratio(a, b) << " | " << target << " | " << ma << " | " << mb << " |\n";
  };
  row("RRT init (ms; pipeline: RRT-Connect and the seed's shortcutting)", ours.rrt_ms, base.rrt_ms,
      1, "<= 10 ms median", meets(ours.rrt_ms <= kRrtInitTargetMs),
      meets(base.rrt_ms <= kRrtInitTargetMs));
  row("plan time, offline generation (ms)", ours.plan_ms, base.plan_ms, 0, "<= 1 s median",
      meets(ours.plan_ms <= kOfflineGenerationTargetMs),
      meets(base.plan_ms <= kOfflineGenerationTargetMs));
  row("joint-space path length", ours.path_length, base.path_length, 3, "-", "", "");
  row("peak jerk (m/s^3 or rad/s^3)", ours.peak_jerk, base.peak_jerk, 1, "-", "", "");
  row("trajectory duration (s)", ours.duration_s, base.duration_s, 2, "-", "", "");
  row("min mesh obstacle clearance (m)", ours.median_clearance_m, base.median_clearance_m, 3, "-",
      "", "");
  row("lowest min mesh obstacle clearance, any run (m)", ours.min_clearance_m, base.min_clearance_m,
      3, "-", "", "");
  row("min mesh self clearance (m)", ours.self_clearance_m, base.self_clearance_m, 3, "-", "", "");
  std::cout << "| certified runs keeping >= 0.10 m (or their ends' clearance, when less) | "
            << count(ours.runs_clear, ours.succeeded) << " | "
            << count(base.runs_clear, base.succeeded) << " | - | all | "
            << meets(ours.runs_clear == ours.succeeded && ours.succeeded > 0) << " | "
            << meets(base.runs_clear == base.succeeded && base.succeeded > 0) << " |\n";
  std::cout << "| certified success (runs) | " << count(ours.succeeded, ours.runs) << " | "
            << count(base.succeeded, base.runs) << " | - | 100% | "
            << meets(ours.succeeded == ours.runs && ours.runs > 0) << " | "
            << meets(base.succeeded == base.runs && base.runs > 0) << " |\n";
  std::cout << "| maneuvers certified in every run | "
            << count(ours.maneuvers_all_succeeded, ours.maneuvers) << " | "
            << count(base.maneuvers_all_succeeded, base.maneuvers) << " | - | all | - | - |\n";

  std::cout << "\n## Per maneuver (medians over runs; pipeline | baseline)\n\n"
               "| maneuver | group | certified | plan (ms) | RRT (ms) | path length | peak jerk | "
               "mesh clearance (m) | at the ends (m) |\n"
               "|---|---|---|---|---|---|---|---|---|\n";
  for (const RecordedManeuver& m : recorded.maneuvers) {
    const auto a = figures()[kPipeline].find(m.label);
    const auto b = figures()[kBaseline].find(m.label);
    if (a == figures()[kPipeline].end() && b == figures()[kBaseline].end()) continue;
    auto cell = [&](double RunFigures::*field, bool successful_only, int digits) {
      auto one = [&](const auto& it, const auto& end) {
        if (it == end) return std::string("-");
        std::vector<double> v;
        for (const RunFigures& f : it->second) {
          if (!successful_only || f.success) v.push_back(f.*field);
        }
        return fixed(median(v), digits);
      };
      return one(a, figures()[kPipeline].end()) + " \\| " + one(b, figures()[kBaseline].end());
    };
    auto certified = [&](const auto& it, const auto& end) {
      if (it == end) return std::string("-");
      const auto& runs = it->second;
      const auto k =
          std::count_if(runs.begin(), runs.end(), [](const RunFigures& f) { return f.success; });
      return std::to_string(k) + "/" + std::to_string(runs.size());
    };
    std::string groups;
    for (const std::string& g : m.groups) groups += (groups.empty() ? "" : "+") + g;
    std::cout << "| " << m.label << " | " << groups << " | "
              << certified(a, figures()[kPipeline].end()) << " \\| "
              << certified(b, figures()[kBaseline].end()) << " | "
              << cell(&RunFigures::plan_ms, false, 0) << " | "
              << cell(&RunFigures::rrt_ms, false, 1) << " | "
              << cell(&RunFigures::path_length, true, 3) << " | "
              << cell(&RunFigures::peak_jerk, true, 1) << " | "
              << cell(&RunFigures::mesh_clearance_m, true, 3) << " | "
              << fixed(m.end_clearance_m, 3) << " |\n";
  }
  // The optimizer's effect per maneuver: path length against the seed's, and the cost terms
  // before and after (the pipeline's first certified run).
  std::cout << "\n## Optimizer: path length against the seed and cost terms (pipeline, first "
               "certified run)\n\n"
               "| maneuver | seed length | optimized length | optimized / seed | prior before -> "
               "after | obstacle before -> after | self before -> after | mesh clearance (m) |\n"
               "|---|---|---|---|---|---|---|---|\n";
  std::vector<double> ratios;
  for (const RecordedManeuver& m : recorded.maneuvers) {
    const auto it = figures()[kPipeline].find(m.label);
    if (it == figures()[kPipeline].end()) continue;
    const auto run = std::find_if(it->second.begin(), it->second.end(),
                                  [](const RunFigures& f) { return f.success; });
    if (run == it->second.end() || run->seed_length <= 0.0) continue;
    const double ratio = run->path_length / run->seed_length;
    ratios.push_back(ratio);
    auto change = [](double before, double after) {
      return fixed(before, 4) + " -> " + fixed(after, 4);
    };
    std::cout << "| " << m.label << " | " << fixed(run->seed_length, 3) << " | "
              << fixed(run->path_length, 3) << " | " << fixed(ratio, 2) << " | "
              << change(run->initial_costs["prior"], run->final_costs["prior"]) << " | "
              << change(run->initial_costs["obstacle"], run->final_costs["obstacle"]) << " | "
              << change(run->initial_costs["self"], run->final_costs["self"]) << " | "
              << fixed(run->mesh_clearance_m, 3) << " |\n";
  }
  if (!ratios.empty()) {
    std::sort(ratios.begin(), ratios.end());
    std::cout << "\nOptimized / seed path length over " << ratios.size()
              << " maneuvers: median " << fixed(median(ratios), 2) << ", p95 "
              << fixed(ratios[std::min(ratios.size() - 1, (ratios.size() * 95 + 99) / 100 - 1)], 2)
              << ", max " << fixed(ratios.back(), 2) << "\n";
  }
  // Why the failed runs failed (first message per maneuver and method).
  bool header = false;
  for (const char* method : {kPipeline, kBaseline}) {
    for (const auto& [label, runs] : figures()[method]) {
      for (const RunFigures& f : runs) {
        if (f.success) continue;
        if (!header) std::cout << "\nFailed runs:\n";
        header = true;
        std::cout << "- " << method << "/" << label << ": " << f.status << "\n";
        break;
      }
    }
  }
  std::cout << std::flush;
}

// Takes --runs=N (plans per maneuver and method) out of the arguments.
int takeRuns(int* argc, char** argv) {
  int runs = 3;
  int out = 1;
  for (int i = 1; i < *argc; ++i) {
    if (std::strncmp(argv[i], "--runs=", 7) == 0) {
      runs = std::max(1, std::atoi(argv[i] + 7));
      continue;
    }
    argv[out++] = argv[i];
  }
  *argc = out;
  return runs;
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  const int runs = takeRuns(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  try {
    const Recorded recorded = recordAssembly();
    std::cerr << "bench_pipeline: " << recorded.maneuvers.size() << " planned maneuvers recorded; "
              << runs << " runs per maneuver and method" << std::endl;
    for (const RecordedManeuver& m : recorded.maneuvers) {
      for (const char* method : {kPipeline, kBaseline}) {
        const std::string name = std::string(method) + "/" + m.label;
        benchmark::RegisterBenchmark(name.c_str(),
                                     [&recorded, &m, method](benchmark::State& state) {
                                       replay(state, recorded, m, method);
                                     })
            ->Iterations(runs)
            ->Unit(benchmark::kMillisecond);
      }
    }
    benchmark::RunSpecifiedBenchmarks();
    printTables(recorded);
  } catch (const std::exception& e) {
    std::cerr << "bench_pipeline: " << e.what() << std::endl;
    return 1;
  }
  benchmark::Shutdown();
  return 0;
}
