// Geometry benchmarks (Release) on the post-and-lintel scene at 0.02 m:
//   - full field build, and the incremental add of one 1.2 m beam (baseline: a full rebuild with
//     the beam, run in the same process);
//   - one distance + gradient query (baseline: the exact nearest-triangle distance the field
//     stands in for, over the same scene's meshes);
//   - the sphere model of the whole bar_lab robot.

#include "cast/api/json_parse.hpp"
#include "cast/api/scene_json.hpp"
#include "cast/geometry/distance_field.hpp"
#include "cast/geometry/triangle_tree.hpp"
#include "cast/robot/builtin_robots.hpp"
#include "cast/robot/robot_spheres.hpp"

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

namespace {

using cast::geometry::DistanceField;
using cast::geometry::FieldObject;

const cast::api::Scene& scene() {
  static const cast::api::Scene s = [] {
    std::ifstream in(std::string(CAST_SOURCE_DIR) + "/examples/post_and_lintel/scene.json");
    std::ostringstream text;
    text << in.rdbuf();
    return cast::api::sceneFromJson(cast::api::parseJson(text.str()));
  }();
  return s;
}

// The lintel placed across the column tops (examples/post_and_lintel/placements.json).
FieldObject beamOnColumns() {
  const Eigen::Vector3d size(1.2, 0.14, 0.09);
  cast::geometry::TriangleMesh mesh = cast::geometry::boxMesh(size);
  for (Eigen::Vector3d& v : mesh.vertices) v += Eigen::Vector3d(6.5, 3.65, 1.485);
  return {"beam_placed", mesh};
}

void BM_FieldBuildPostAndLintel(benchmark::State& state) {
  const auto objects = scene().fieldObjects();
  std::size_t nodes = 0;
  for (auto _ : state) {
    const DistanceField field = DistanceField::build(objects, scene().field);
    nodes = field.nodeCount();
    benchmark::DoNotOptimize(field.nodes().data());
  }
  state.counters["nodes"] = static_cast<double>(nodes);
}
BENCHMARK(BM_FieldBuildPostAndLintel)->Unit(benchmark::kMillisecond)->Iterations(5);

void BM_FieldIncrementalAddBeam(benchmark::State& state) {
  const DistanceField field = DistanceField::build(scene().fieldObjects(), scene().field);
  const FieldObject beam = beamOnColumns();
  for (auto _ : state) {
    const DistanceField next = field.withObject(beam);
    benchmark::DoNotOptimize(next.nodes().data());
  }
}
BENCHMARK(BM_FieldIncrementalAddBeam)->Unit(benchmark::kMillisecond)->Iterations(10);

void BM_Baseline_FieldFullRebuildWithBeam(benchmark::State& state) {
  auto objects = scene().fieldObjects();
  objects.push_back(beamOnColumns());
  for (auto _ : state) {
    const DistanceField field = DistanceField::build(objects, scene().field);
    benchmark::DoNotOptimize(field.nodes().data());
  }
}
BENCHMARK(BM_Baseline_FieldFullRebuildWithBeam)->Unit(benchmark::kMillisecond)->Iterations(5);

// Random points over the grid (each query a cache miss) or, as the planner queries, a random
// walk in 1 cm steps (sphere centres along a trajectory).
std::vector<Eigen::Vector3d> queryPoints(const DistanceField& field, bool coherent) {
  std::mt19937 rng(3);
  const Eigen::AlignedBox3d box = field.gridBox();
  std::vector<Eigen::Vector3d> points;
  std::normal_distribution<double> step(0.0, 0.01 / std::sqrt(3.0));
  Eigen::Vector3d p = box.center();
  for (int i = 0; i < 4096; ++i) {
    for (int a = 0; a < 3; ++a) {
      p[a] = coherent ? std::clamp(p[a] + step(rng), box.min()[a], box.max()[a])
                      : std::uniform_real_distribution<double>(box.min()[a], box.max()[a])(rng);
    }
    points.push_back(p);
  }
  return points;
}

void BM_FieldDistanceAndGradient(benchmark::State& state) {
  const DistanceField field = DistanceField::build(scene().fieldObjects(), scene().field);
  const std::vector<Eigen::Vector3d> points = queryPoints(field, state.range(0) == 1);
  std::size_t i = 0;
  Eigen::Vector3d gradient;
  for (auto _ : state) {
    benchmark::DoNotOptimize(field.distance(points[i++ & 4095], &gradient));
    benchmark::DoNotOptimize(gradient);
  }
}
BENCHMARK(BM_FieldDistanceAndGradient)->ArgName("coherent")->Arg(1)->Arg(0);

void BM_Baseline_ExactNearestTriangleDistance(benchmark::State& state) {
  std::vector<cast::geometry::TriangleTree> trees;
  for (const auto& object : scene().objects) trees.emplace_back(object.mesh_W);
  const DistanceField field = DistanceField::build(scene().fieldObjects(), scene().field);
  const std::vector<Eigen::Vector3d> points = queryPoints(field, true);
  std::size_t i = 0;
  for (auto _ : state) {
    const Eigen::Vector3d& p = points[i++ & 4095];
    double best = 0.5;
    for (const auto& tree : trees) best = tree.distance(p, best);
    benchmark::DoNotOptimize(best);
  }
}
BENCHMARK(BM_Baseline_ExactNearestTriangleDistance);

void BM_SphereModelBarLab(benchmark::State& state) {
  const auto model = cast::robot::loadBuiltinRobot("bar_lab");
  int count = 0;
  for (auto _ : state) {
    const cast::robot::RobotSpheres spheres = cast::robot::fitRobotSpheres(*model);
    count = spheres.report().count;
    benchmark::DoNotOptimize(spheres.spheres().data());
  }
  state.counters["spheres"] = count;
}
BENCHMARK(BM_SphereModelBarLab)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
