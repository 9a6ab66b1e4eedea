#include "plan_commands.hpp"

#include "arguments.hpp"
#include "cast/api/assembly_json.hpp"
#include "cast/api/json_parse.hpp"
#include "cast/api/plan_json.hpp"
#include "cast/api/plots_svg.hpp"
#include "cast/api/timber_assembly.hpp"
#include "cast/api/trajectory_formats.hpp"
#include "cast/cable/cable_dataset.hpp"
#include "cast/planning/assembly.hpp"
#include "cast/planning/execution.hpp"
#include "cast/planning/robot_geometry.hpp"
#include "cast/robot/builtin_robots.hpp"
#include "execution_tables.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <thread>

namespace cast::cli {
namespace {

using json = nlohmann::json;

constexpr int kPlanningFailed = 3;
// Times per planned maneuver of the clearance curve of `assemble --plots` (exact mesh distances
// at each: a bounded cost per maneuver).
constexpr std::size_t kPlotClearanceTimes = 21;

json readJsonFile(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw UsageError("cannot read '" + file + "'");
  std::ostringstream text;
  text << in.rdbuf();
  try {
    return api::parseJson(text.str());
  } catch (const api::ApiError& e) {
    throw UsageError(file + ": " + e.what());
  }
}

void progress(const std::string& text) {
  std::cerr << "cast: " << text << std::endl;
}

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::vector<std::string> objectIds(const api::Scene& scene) {
  std::vector<std::string> ids;
  for (const api::SceneObject& object : scene.objects) ids.push_back(object.id);
  return ids;
}

// The robot of a scene and a workspace of its objects (spheres fitted, field built).
struct Loaded {
  std::shared_ptr<const robot::RobotModel> model;
  std::unique_ptr<planning::Workspace> workspace;
};

std::shared_ptr<const robot::RobotModel> sceneRobot(const api::Scene& scene) {
  return loadRobotArgument(scene.robotId());
}

std::unique_ptr<planning::Workspace> buildWorkspace(
    const std::shared_ptr<const robot::RobotModel>& model, api::Scene scene,
    const std::string& file) {
  auto start = std::chrono::steady_clock::now();
  const std::filesystem::path cache = planning::defaultGeometryCacheDir();
  progress("loading " + model->name() + "'s sphere model (fitted once, then read from " +
           (cache.empty() ? std::string("nowhere: no cache folder, set CAST_CACHE_DIR")
                          : cache.string()) +
           ")...");
  planning::RobotGeometry geometry = [&] {
    try {
      return planning::loadRobotGeometry(model, robotFolder(scene.robotId()), {}, cache);
    } catch (const cable::CableFileError& e) {
      throw UsageError(e.what());
    }
  }();
  robot::RobotSpheres& spheres = geometry.spheres;
  auto& pairs = geometry.pairs;
  std::ostringstream text;
  text.precision(2);
  text << std::fixed << spheres.spheres().size() << " spheres (" << geometry.envelopes.size()
       << " cable envelopes), " << pairs.size() << " self-collision link pairs ("
       << (geometry.from_cache ? "cached, " : "fitted, ") << secondsSince(start)
       << " s); building the field...";
  progress(text.str());
  std::vector<planning::WorkspaceObject> objects;
  for (api::SceneObject& object : scene.objects) {
    objects.push_back({object.id, std::move(object.mesh_W), object.X_WO});
  }
  planning::WorkspaceOptions options;
  options.field = scene.field;
  options.certifier = geometry.certifier;
  options.cables = cableModelsArgument(scene.robotId(), *model);
  try {
    auto workspace = std::make_unique<planning::Workspace>(
        model, std::move(spheres), std::move(pairs), std::move(objects), options);
    const auto& f = workspace->field();
    std::ostringstream done;
    done << "field " << f.dims().x() << "x" << f.dims().y() << "x" << f.dims().z() << " at "
         << f.cellSize() << " m in " << static_cast<int>(workspace->fieldBuildMs()) << " ms";
    progress(done.str());
    return workspace;
  } catch (const geometry::FieldError& e) {
    throw UsageError(file + ": " + e.what());
  }
}

std::string fixed(double value, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, value);
  return buffer;
}

void printTables(const planning::AssemblyTask& task, const planning::AssemblyResult& result,
                 double field_build_ms) {
  std::cout << "## Maneuvers\n\n"
               "| # | step | maneuver | kind | status | RRT init (ms) | total (s) | duration (s) "
               "| mesh obstacle (m) | mesh self (m) | cable (m) | sphere obstacle (m) |\n"
               "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  int n = 0;
  for (const planning::ManeuverResult& m : result.maneuvers) {
    const planning::PlanResult& p = m.plan;
    const bool ok = p.status == planning::PlanStatus::kSucceeded;
    std::cout << "| " << ++n << " | " << task.steps[m.step].name << " | " << m.name << " | "
              << (m.scripted ? "scripted" : "planned") << " | "
              << planning::planStatusName(p.status) << " | "
              << (m.scripted ? "-" : fixed(p.timing.seed_ms, 1)) << " | "
              << fixed(p.timing.total_ms / 1000.0, 3) << " | "
              << (ok ? fixed(p.trajectory.duration_s, 2) : "-") << " | "
              << (ok ? fixed(p.certificate.obstacle.distance_m, 3) : "-") << " | "
              << (ok ? fixed(p.certificate.self.distance_m, 3) : "-") << " | "
              << (ok && std::isfinite(p.certificate.cable.distance_m)
                      ? fixed(p.certificate.cable.distance_m, 3)
                      : "-")
              << " | " << (ok ? fixed(p.sphere_clearance.obstacle_m, 3) : "-") << " |\n";
  }
  std::cout << "\n## Timing per member (planned maneuvers; the seed paper's Table I)\n\n"
               "| member | planned | RRT init (ms) | offline trajectory generation (s) |\n"
               "|---|---|---|---|\n";
  for (const planning::StepSummary& s : result.steps) {
    if (s.planned == 0) continue;
    std::cout << "| " << s.name << " | " << s.planned << " | " << fixed(s.rrt_init_ms, 1) << " | "
              << fixed(s.offline_generation_s, 2) << " |\n";
  }
  std::cout << "\n## Average minimum clearance per member (m; planned maneuvers; the seed "
               "paper's Table II)\n\n"
               "| member | obstacle (sphere) | self (sphere) | obstacle (mesh) | self (mesh) | "
               "cable |\n|---|---|---|---|---|---|\n";
  for (const planning::StepSummary& s : result.steps) {
    if (s.planned == 0) continue;
    std::cout << "| " << s.name << " | " << fixed(s.sphere_obstacle_m, 3) << " | "
              << fixed(s.sphere_self_m, 3) << " | " << fixed(s.mesh_obstacle_m, 3) << " | "
              << fixed(s.mesh_self_m, 3) << " | "
              << (std::isnan(s.mesh_cable_m) ? "-" : fixed(s.mesh_cable_m, 3)) << " |\n";
  }
  // Per planned maneuver: medians and the lowest clearance.
  std::vector<double> seed_ms, total_s;
  int planned = 0, certified = 0, warned = 0;
  const planning::ManeuverResult* closest = nullptr;
  for (const planning::ManeuverResult& m : result.maneuvers) {
    if (m.scripted) continue;
    ++planned;
    if (m.plan.status != planning::PlanStatus::kSucceeded) continue;
    ++certified;
    warned += m.plan.warnings.empty() ? 0 : 1;
    seed_ms.push_back(m.plan.timing.seed_ms);
    total_s.push_back(m.plan.timing.total_ms / 1000.0);
    if (closest == nullptr ||
        m.plan.certificate.obstacle.distance_m < closest->plan.certificate.obstacle.distance_m) {
      closest = &m;
    }
  }
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  };
  std::cout << "\nPlanned maneuvers: " << certified << " of " << planned
            << " certified; median RRT init " << fixed(median(seed_ms), 1)
            << " ms, median offline generation " << fixed(median(total_s), 2) << " s; " << warned
            << " with warnings (clearance below the target or a reported cable contact; scripted "
               "moves are not planned).\n";
  if (closest != nullptr) {
    const planning::MeshClearance& c = closest->plan.certificate.obstacle;
    std::cout << "Lowest planned mesh obstacle clearance: " << fixed(c.distance_m, 3) << " m ("
              << task.steps[closest->step].name << ", " << closest->name << ", " << c.link << " to "
              << c.other << " at t = " << fixed(c.time_s, 2) << " s).\n";
  }
  double place_ms = 0.0;
  for (const planning::StepSummary& s : result.steps) place_ms += s.place_update_ms;
  std::cout << "\nField: built in " << fixed(field_build_ms, 0) << " ms; places updated it in "
            << fixed(place_ms, 0) << " ms in total.\n";
  std::cout << (result.succeeded ? "Result: succeeded\n"
                                 : "Result: FAILED: " + result.failure + "\n");
}

void writeTrajectories(const std::filesystem::path& dir, const robot::RobotModel& model,
                       const planning::AssemblyTask& task, const planning::AssemblyResult& result) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) throw UsageError("--out: cannot create '" + dir.string() + "'");
  int n = 0;
  for (const planning::ManeuverResult& m : result.maneuvers) {
    ++n;
    if (m.plan.status != planning::PlanStatus::kSucceeded) continue;
    std::string name = task.steps[m.step].name + " " + m.name;
    for (char& c : name) {
      if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
    }
    char prefix[16];
    std::snprintf(prefix, sizeof prefix, "%02d_", n);
    const std::filesystem::path file = dir / (prefix + name + ".json");
    std::ofstream out(file);
    out << api::compasFabTrajectoryJson(model, m.plan.trajectory, m.plan.timing.total_ms / 1000.0)
               .dump()
        << "\n";
    if (!out) throw std::runtime_error("cannot write '" + file.string() + "'");
  }
}

}  // namespace

int runPlan(std::span<const std::string> args) {
  const Arguments arguments(args, {});
  if (arguments.positionals().size() != 1) throw UsageError("plan: expected one REQUEST.json");
  const std::string& file = arguments.positionals().front();
  const json request = readJsonFile(file);
  api::SceneReference reference;
  std::shared_ptr<const robot::RobotModel> model;
  api::PlanRequest plan;
  try {
    reference = api::sceneReferenceFromJson(request);
    if (!reference.inline_scene) {
      throw UsageError(file + ": /scene: the offline 'cast plan' needs an inline scene, not an id");
    }
    model = sceneRobot(*reference.inline_scene);
    plan = api::planRequestFromJson(request, *model, objectIds(*reference.inline_scene));
  } catch (const api::ApiError& e) {
    throw UsageError(file + ": " + e.what());
  }
  auto workspace = buildWorkspace(model, std::move(*reference.inline_scene), file);
  checkCableOption(plan.options.require_cable, workspace->cables(), *model, file);
  std::vector<planning::CarriedObject> carried;
  for (const api::AttachRequest& a : plan.attached) {
    carried.push_back(workspace->pick(a.object, a.link, plan.start, a.X_LO));
  }
  std::vector<std::string> groups;
  for (const auto& [name, goal] : plan.goal) groups.push_back(name);
  progress("planning...");
  const planning::PlanResult result = planning::planMotion(
      workspace->motionScene(carried, groups, {}), plan.start, plan.goal, plan.options);
  progress(std::string(planning::planStatusName(result.status)) + " in " +
           fixed(result.timing.total_ms, 0) + " ms");
  std::cout << api::planResultJson(*model, result).dump(2) << "\n";
  return result.status == planning::PlanStatus::kSucceeded ? 0 : kPlanningFailed;
}

int runAssemble(std::span<const std::string> args) {
  std::vector<std::string> allowed = {"format", "out", "plots", "execute", "workers"};
  allowed.insert(allowed.end(), cellOptionNames().begin(), cellOptionNames().end());
  const Arguments arguments(args, allowed);
  if (arguments.positionals().size() != 1) {
    throw UsageError("assemble: expected one ASSEMBLY.json");
  }
  const std::string format = arguments.value("format").value_or("json");
  if (format != "json" && format != "table") {
    throw UsageError("--format: expected 'json' or 'table', got '" + format + "'");
  }
  const std::string& file = arguments.positionals().front();
  const json request = readJsonFile(file);
  api::Scene scene;
  std::shared_ptr<const robot::RobotModel> model;
  planning::AssemblyTask task;
  try {
    scene = api::assemblySceneFromJson(request);
    model = sceneRobot(scene);
    task = api::assemblyTaskFromJson(request, *model, objectIds(scene));
  } catch (const api::ApiError& e) {
    throw UsageError(file + ": " + e.what());
  }
  double execute_hz = 0.0;
  if (const std::optional<std::string> rate = arguments.value("execute")) {
    execute_hz = parseRate(*rate, "--execute");
  }
  const planning::CellOptions cell = cellArguments(arguments);
  // The maneuvers are planned in parallel once their chain is known: one per core by default.
  const int workers = nonNegativeInteger(
      arguments, "workers", std::max(1, static_cast<int>(std::thread::hardware_concurrency())));
  if (workers < 1 || workers > 256) {
    throw UsageError("--workers: expected 1..256, got " + std::to_string(workers));
  }
  std::vector<ExecutedManeuver> executed;
  auto workspace = buildWorkspace(model, std::move(scene), file);
  checkCableOption(task.options.require_cable, workspace->cables(), *model, file);
  const double field_build_ms = workspace->fieldBuildMs();
  const auto start = std::chrono::steady_clock::now();
  std::size_t maneuver_index = 0;
  const std::optional<std::string> plots = arguments.value("plots");
  std::map<std::size_t, std::vector<api::PlotClearance>> clearances;  // by maneuver index
  const planning::AssemblyResult result = planning::runAssembly(
      *workspace, task,
      [&](std::size_t done, std::size_t total, const std::string& text) {
        std::ostringstream line;
        line << '[' << done << '/' << total << "] " << text << " (" << fixed(secondsSince(start), 1)
             << " s)";
        progress(line.str());
      },
      [&](const planning::ManeuverResult& m, const planning::MotionScene& motion,
          const Eigen::VectorXd&) {
        const std::size_t index = maneuver_index++;
        if (m.scripted || m.plan.status != planning::PlanStatus::kSucceeded) return;
        if (plots) {
          clearances[index] =
              api::maneuverClearances(motion, m.plan.trajectory, kPlotClearanceTimes);
        }
        if (execute_hz == 0.0) return;
        planning::CellOptions maneuver_cell = cell;
        maneuver_cell.seed += index + 1;  // each maneuver its own bumps and noise
        executed.push_back(
            {index + 1, task.steps[m.step].name, m.name,
             planning::simulateExecution(motion, m.plan, task.options, execute_hz, maneuver_cell),
             std::nullopt});
      },
      workers);
  if (const std::optional<std::string> out = arguments.value("out")) {
    writeTrajectories(*out, *model, task, result);
  }
  if (plots) {
    std::vector<api::PlotManeuver> maneuvers;
    for (std::size_t i = 0; i < result.maneuvers.size(); ++i) {
      const planning::ManeuverResult& m = result.maneuvers[i];
      if (m.plan.trajectory.samples.empty()) continue;
      maneuvers.push_back({task.steps[m.step].name + " / " + m.name, &m.plan.trajectory,
                           !m.scripted, m.plan.certificate.obstacle.distance_m,
                           m.plan.certificate.self.distance_m, clearances[i]});
    }
    try {
      for (const std::filesystem::path& written :
           api::writeAssemblyPlots(*model, maneuvers, task.options.clearance_m, *plots)) {
        progress("wrote " + written.string());
      }
    } catch (const std::runtime_error& e) {
      throw UsageError(std::string("--plots: ") + e.what());
    }
  }
  if (format == "table") {
    printTables(task, result, field_build_ms);
    if (execute_hz > 0.0) printExecutionTables(std::cout, execute_hz, "in this process", executed);
  } else {
    json body = api::assemblyResultJson(*model, task, result);
    body["field_build_ms"] = field_build_ms;
    std::cout << body.dump(2) << "\n";
  }
  return result.succeeded ? 0 : kPlanningFailed;
}

int runAssemblyFromTimber(std::span<const std::string> args) {
  const Arguments arguments(args, {"units", "robot", "cell", "out"});
  if (arguments.positionals().size() != 1) {
    throw UsageError("assembly from-timber: expected one MODEL.json (a compas_timber TimberModel)");
  }
  const std::string units = arguments.value("units").value_or("mm");
  if (units != "mm" && units != "m") {
    throw UsageError("--units: expected 'mm' (compas_timber's) or 'm', got '" + units + "'");
  }
  const std::string& file = arguments.positionals().front();
  const json model_json = readJsonFile(file);
  const std::string robot_id = arguments.value("robot").value_or(std::string(robot::kDefaultRobot));
  const auto model = loadRobotArgument(robot_id);
  json assembly;
  try {
    const api::TimberModel timber =
        api::timberModelFromJson(model_json, units == "mm" ? 0.001 : 1.0);
    api::TimberCell cell;
    if (const std::optional<std::string> cell_file = arguments.value("cell")) {
      try {
        cell = api::timberCellFromJson(readJsonFile(*cell_file), "");
      } catch (const api::ApiError& e) {
        throw UsageError(*cell_file + ": " + e.what());
      }
    }
    const api::TimberAssembly built = api::timberAssembly(timber, *model, robot_id, cell, "");
    for (const std::string& warning : built.warnings)
      std::cerr << "cast: warning: " << warning << "\n";
    assembly = built.assembly;
  } catch (const api::ApiError& e) {
    throw UsageError(file + ": " + e.what());
  }
  const std::string text = assembly.dump(1) + "\n";
  if (const std::optional<std::string> out = arguments.value("out")) {
    std::ofstream stream(*out, std::ios::binary);
    if (!(stream << text)) throw UsageError("--out: cannot write '" + *out + "'");
  } else {
    std::cout << text;
  }
  std::size_t maneuvers = 0;
  for (const json& step : assembly.at("steps")) maneuvers += step.at("maneuvers").size();
  progress(std::to_string(assembly.at("steps").size() - 1) + " beams, " +
           std::to_string(maneuvers) + " maneuvers");
  return 0;
}

}  // namespace cast::cli
