// The certificate with and without the cables (Release), on the example plan
// (examples/post_and_lintel/plan.json, the build's first maneuver): the plan is made once as
// `cast plan` makes it (bar_lab's learned hose models and tool-loop envelopes in the optimizer's
// cable term) but certified without the cables (with them its pre-grasp fails: the tool loop's
// bin touches the column it is about to pick), then its trajectory is certified
//   BM_Certify/with_cables     the learned curves' tubes (every branch) and the envelopes'
//                              gravity bins at every dense configuration (the pass ends at the
//                              first cable contact);
//   BM_Certify/learned_curves  the learned curves only;
//   BM_Certify/without_cables  the same links, scene and trajectory, no cable.
// Counters: exact_queries and configurations of the certificate, cable_m its cable clearance.
// A summary (time per certificate with / without, the cable clearance and its pair) goes to
// stdout; progress to stderr.

#include "cast/api/plan_json.hpp"
#include "cast/cable/cable_model.hpp"
#include "cast/planning/pipeline.hpp"
#include "cast/planning/robot_geometry.hpp"
#include "cast/planning/workspace.hpp"
#include "cast/robot/builtin_robots.hpp"

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

namespace {

using namespace cast;

struct ExamplePlan {
  std::shared_ptr<const robot::RobotModel> model;
  std::unique_ptr<planning::Workspace> workspace;
  planning::MotionScene scene;
  planning::PlanResult result;
};

enum class Cables { kAll, kCurves, kNone };

const ExamplePlan& examplePlan() {
  static const std::unique_ptr<ExamplePlan> example = [] {
    auto out = std::make_unique<ExamplePlan>();
    std::ifstream file(std::string(CAST_SOURCE_DIR) + "/examples/post_and_lintel/plan.json");
    const nlohmann::json request = nlohmann::json::parse(file);
    api::SceneReference reference = api::sceneReferenceFromJson(request);
    api::Scene& scene = *reference.inline_scene;
    out->model = robot::loadBuiltinRobot(scene.robotId());
    std::vector<std::string> ids;
    for (const api::SceneObject& object : scene.objects) ids.push_back(object.id);
    const api::PlanRequest plan = api::planRequestFromJson(request, *out->model, ids);
    const auto dir = robot::builtinRobotsDir() / scene.robotId();
    planning::RobotGeometry geometry = planning::loadRobotGeometry(out->model, dir);
    std::vector<planning::WorkspaceObject> objects;
    for (api::SceneObject& object : scene.objects) {
      objects.push_back({object.id, std::move(object.mesh_W), object.X_WO});
    }
    planning::WorkspaceOptions options;
    options.field = scene.field;
    options.certifier = geometry.certifier;
    options.cables = cable::findCableModels(*out->model, dir);
    out->workspace = std::make_unique<planning::Workspace>(out->model, std::move(geometry.spheres),
                                                           std::move(geometry.pairs),
                                                           std::move(objects), options);
    std::vector<planning::CarriedObject> carried;
    for (const api::AttachRequest& a : plan.attached) {
      carried.push_back(out->workspace->pick(a.object, a.link, plan.start, a.X_LO));
    }
    std::vector<std::string> groups;
    for (const auto& [name, goal] : plan.goal) groups.push_back(name);
    out->scene = out->workspace->motionScene(carried, groups, {});
    std::cerr << "planning the example (certified without the cables)...\n";
    planning::MotionScene planned = out->scene;
    planned.certify.cables = nullptr;
    out->result = planning::planMotion(planned, plan.start, plan.goal, plan.options);
    if (out->result.trajectory.samples.empty()) {
      throw std::runtime_error("the example plan has no trajectory: " + out->result.message);
    }
    const auto& samples = out->result.trajectory.samples;
    const std::vector<Eigen::VectorXd> ends{samples.front().q, samples.back().q};
    const auto at = out->scene.certifier->clearances(*out->scene.robot, out->scene.certify,
                                                     out->result.trajectory, ends);
    std::cout << "example: " << out->result.trajectory.duration_s << " s; cable clearance at the "
              << "start " << at[0].cable.distance_m << " m (" << at[0].cable.link << " to '"
              << at[0].cable.other << "'), at the goal " << at[1].cable.distance_m << " m ("
              << at[1].cable.link << " to '" << at[1].cable.other << "')\n";
    return out;
  }();
  return *example;
}

void BM_Certify(benchmark::State& state, Cables cables) {
  const ExamplePlan& plan = examplePlan();
  planning::CertifyScene scene = plan.scene.certify;
  if (cables == Cables::kNone) scene.cables = nullptr;
  if (cables == Cables::kCurves) {
    auto curves = std::make_shared<cable::CableModels>(*scene.cables);
    curves->envelopes.clear();
    scene.cables = curves;
  }
  planning::Certificate c;
  for (auto _ : state) {
    c = plan.scene.certifier->certify(*plan.scene.robot, scene, plan.result.trajectory);
    benchmark::DoNotOptimize(c.exact_queries);
  }
  state.counters["exact_queries"] = static_cast<double>(c.exact_queries);
  state.counters["configurations"] = static_cast<double>(c.configurations);
  state.counters["cable_m"] = c.cable.distance_m;
  std::cout << (cables == Cables::kAll      ? "with_cables"
                : cables == Cables::kCurves ? "learned_curves"
                                            : "without_cables")
            << ": " << (c.passed() ? "passed" : "failed") << ", obstacle " << c.obstacle.distance_m
            << " m, cable " << c.cable.distance_m << " m (" << c.cable.link << " branch "
            << c.cable.branch << " to '" << c.cable.other << "' at t = " << c.cable.time_s << " s) "
            << c.violation << "\n";
}

BENCHMARK_CAPTURE(BM_Certify, with_cables, Cables::kAll)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Certify, learned_curves, Cables::kCurves)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Certify, without_cables, Cables::kNone)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
