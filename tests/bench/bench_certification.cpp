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
#include "cast/cable/cable_simulation.hpp"
#include "cast/geometry/exact_distance.hpp"
#include "cast/planning/pipeline.hpp"
#include "cast/planning/robot_geometry.hpp"
#include "cast/planning/workspace.hpp"
#include "cast/robot/builtin_robots.hpp"

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include <algorithm>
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
  std::shared_ptr<const robot::RobotSpheres> spheres;  // the link spheres (the rod's obstacles)
  std::vector<std::pair<int, int>> pairs;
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
    out->spheres = std::make_shared<const robot::RobotSpheres>(geometry.spheres);
    out->pairs = geometry.pairs;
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

// The least clearance of balls of radius `radius` about the columns of `points` to the scene's
// objects and the floor, up to 1 m.
double hoseClearance(const Eigen::Matrix3Xd& points, double radius,
                     const planning::CertifyScene& scene) {
  double best = 1.0;
  for (Eigen::Index k = 0; k < points.cols(); ++k) {
    best = std::min(best, std::max(points(2, k) - radius, 0.0));
    for (const auto& mesh : scene.obstacles) {
      geometry::DistanceOptions bounded;
      bounded.distance_bound = best;
      if (mesh->localBounds().exteriorDistance(points.col(k)) - radius >= best) continue;
      const auto r = geometry::sphereMeshDistance(points.col(k), radius, *mesh,
                                                  Eigen::Isometry3d::Identity(), bounded);
      if (!r.beyond_bound) best = std::min(best, r.in_collision ? 0.0 : r.distance);
    }
  }
  return best;
}

// The learned hose re-simulated along the plan: at the three samples where the predicted tube is
// closest to the scene (at least 10 samples apart), the rod (xpbd_rod.hpp) followed through every
// sample from the rest shape at the plan's start (each sample relaxed from the last, its ends
// moved to the brackets, at most 100 frames), and its clearance (hose radius, no model error)
// against the predicted curve's, with and without the pinned ends (which both share). Not a
// benchmark: a figure printed once after them.
void printResimulation() {
  const ExamplePlan& plan = examplePlan();
  const robot::RobotModel& model = *plan.model;
  const planning::TimedTrajectory& trajectory = plan.result.trajectory;
  planning::CertifyScene scene = plan.scene.certify;
  auto curves = std::make_shared<cable::CableModels>(*scene.cables);
  curves->envelopes.clear();
  scene.cables = curves;
  std::vector<Eigen::VectorXd> qs;
  for (const planning::TimedSample& s : trajectory.samples) qs.push_back(s.q);
  const auto at = plan.scene.certifier->clearances(*plan.scene.robot, scene, trajectory, qs);
  std::vector<std::size_t> order(qs.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return at[a].cable.distance_m < at[b].cable.distance_m;
  });
  std::vector<std::size_t> targets;
  for (std::size_t k : order) {
    if (targets.size() == 3 || at[k].cable.link.empty()) break;
    if (std::none_of(targets.begin(), targets.end(),
                     [&](std::size_t t) { return (t > k ? t - k : k - t) < 10; })) {
      targets.push_back(k);
    }
  }
  std::cout << "\n| t (s) | cable | predicted tube (m) | predicted hose (m) | simulated hose (m) "
               "| interior predicted / simulated (m) | largest point gap (m) |\n"
               "|---|---|---|---|---|---|---|\n";
  for (std::size_t target : targets) {
    const std::string& name = at[target].cable.link;
    int index = -1;
    for (std::size_t c = 0; c < model.cables().size(); ++c) {
      if (model.cables()[c].name == name) index = static_cast<int>(c);
    }
    const robot::Cable& hose = model.cables()[static_cast<std::size_t>(index)];
    cable::XpbdSettings settings;
    settings.max_frames = 100;
    const cable::CableSimulator simulator(plan.model, *plan.spheres, plan.pairs, index, settings);
    robot::KinematicsWorkspace ws(model);
    auto inputs = [&](const Eigen::VectorXd& q) {
      Eigen::VectorXd u(static_cast<Eigen::Index>(hose.inputs.size()));
      for (std::size_t k = 0; k < hose.inputs.size(); ++k) {
        u[static_cast<Eigen::Index>(k)] = q[hose.inputs[k]];
      }
      return u;
    };
    const cable::CableRest first = simulator.rest(inputs(qs[0]), ws, cable::StartBow::kDown);
    robot::forwardKinematics(model, ws, qs[0]);
    Eigen::Matrix3Xd shape = ws.X_WL(hose.frame_link) * first.chain_F;
    const int last = static_cast<int>(shape.cols()) - 1;
    bool failed = false;
    for (std::size_t j = 1; j <= target && !failed; ++j) {
      robot::forwardKinematics(model, ws, qs[j]);
      const Eigen::Vector3d p_a = ws.X_WL(hose.link_a) * hose.p_a;
      const Eigen::Vector3d p_b = ws.X_WL(hose.link_b) * hose.p_b;
      const Eigen::Vector3d d_a = p_a - shape.col(0);
      const Eigen::Vector3d d_b = p_b - shape.col(last);
      for (int k = 0; k <= last; ++k) {
        const double s = static_cast<double>(k) / last;
        shape.col(k) += (1.0 - s) * d_a + s * d_b;
      }
      std::vector<geometry::Sphere> obstacles;
      for (const robot::LinkSphere& sphere : plan.spheres->spheres()) {
        const auto support = model.supportingJoints(sphere.link);
        const auto frame = model.supportingJoints(hose.frame_link);
        if (!std::includes(support.begin(), support.end(), frame.begin(), frame.end())) continue;
        obstacles.push_back({ws.X_WL(sphere.link) * sphere.sphere.center, sphere.sphere.radius});
      }
      try {
        shape = cable::relaxRod(simulator.rod(), p_a, p_b, obstacles, settings, shape).points;
      } catch (const cable::RodError& e) {
        std::cout << "| " << trajectory.samples[target].t << " | " << name << " | - | - | "
                  << "rod error: " << e.what() << " | - |\n";
        failed = true;
      }
    }
    if (failed) continue;
    robot::forwardKinematics(model, ws, qs[target]);
    cable::MlpWorkspace mlp;
    const Eigen::Matrix3Xd predicted = cable::predictedCurve(
        *curves->curves[static_cast<std::size_t>(index)], hose, ws, qs[target], 0, last + 1, mlp);
    const double gap = (predicted - shape).colwise().norm().maxCoeff();
    std::cout << "| " << trajectory.samples[target].t << " | " << name << " | "
              << at[target].cable.distance_m << " | "
              << hoseClearance(predicted, hose.radius_m, scene) << " | "
              << hoseClearance(shape, hose.radius_m, scene) << " | "
              << hoseClearance(predicted.middleCols(1, last - 1), hose.radius_m, scene) << " / "
              << hoseClearance(shape.middleCols(1, last - 1), hose.radius_m, scene) << " | " << gap
              << " |\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  printResimulation();
  return 0;
}
