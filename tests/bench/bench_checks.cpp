// The collision checks of planning and certification (Release), on the post-and-lintel scene
// (examples/post_and_lintel/scene.json, field at 0.02 m) with bar_lab's 245 spheres:
//   StateCheck/free|near            SphereChecker::valid at configurations of robot1 over the
//                                   work area, all valid: far from the scene (free) or within
//                                   0.1 m of it (near);
//   Baseline_StateCheckBefore       the same states checked as the seed did before: every
//                                   obstacle sphere against the field, the self pairs through
//                                   their links' bounding spheres;
//   MotionCheck                     SphereChecker::motionValid (conservative advancement) on
//                                   random RRT-like edges (0.05-0.5 in joint space) between valid
//                                   states; counters: state evaluations per edge;
//   Baseline_MotionCheck1cm         the same edges by valid states 1 cm of robot motion apart
//                                   (the bound summed over every joint's largest reach): the
//                                   seed's motion check before conservative advancement.
// Each benchmark cycles over 256 prepared inputs; the time is per check.

#include "cast/api/json_parse.hpp"
#include "cast/api/scene_json.hpp"
#include "cast/planning/sphere_checker.hpp"
#include "cast/robot/builtin_robots.hpp"
#include "cast/robot/self_collision_pairs.hpp"

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <random>
#include <sstream>
#include <vector>

namespace {

using namespace cast;

struct Fixture {
  std::shared_ptr<const costs::RobotCollisionModel> robot;
  std::shared_ptr<const geometry::DistanceField> field;
  std::vector<Eigen::VectorXd> free_states, near_states;
  std::vector<std::pair<Eigen::VectorXd, Eigen::VectorXd>> edges;
};

// The smallest obstacle clearance of the spheres at q (field less its bound, less the radius).
double clearance(const Fixture& f, const Eigen::VectorXd& q) {
  robot::KinematicsWorkspace ws(f.robot->robot());
  robot::forwardKinematics(f.robot->robot(), ws, q);
  double least = 1e9;
  for (int k : f.robot->obstacleSpheres()) {
    const auto& s = f.robot->spheres().spheres()[static_cast<std::size_t>(k)];
    least = std::min(least, f.field->distance(ws.X_WL(s.link) * s.sphere.center) -
                                f.field->interpolationBound() - s.sphere.radius);
  }
  return least;
}

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture out;
    std::ifstream in(std::string(CAST_SOURCE_DIR) + "/examples/post_and_lintel/scene.json");
    std::ostringstream text;
    text << in.rdbuf();
    const api::Scene scene = api::sceneFromJson(api::parseJson(text.str()));
    const auto model = robot::loadBuiltinRobot("bar_lab");
    robot::RobotSpheres spheres = robot::fitRobotSpheres(*model);
    auto pairs = robot::selfCollisionPairs(*model, spheres);
    out.robot = std::make_shared<const costs::RobotCollisionModel>(model, std::move(spheres),
                                                                   std::move(pairs));
    out.field = std::make_shared<const geometry::DistanceField>(
        geometry::DistanceField::build(scene.fieldObjects(), scene.field));
    planning::SphereChecker checker(*out.robot, *out.field);
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> x(2.5, 8.0), y(0.5, 5.0), z(0.0, 1.5), turn(-1.5, 1.5);
    Eigen::VectorXd park(18);
    park << 2.1, 1.3, 1.0, 0.0, 0.3, -0.4, 0.0, -1.4708, 0.0, 12.0, 5.0, 0.5, 0.0, 0.2, -0.3, 0.0,
        -1.4708, 0.0;
    auto random = [&] {
      Eigen::VectorXd q = park;
      q[0] = x(rng);
      q[1] = y(rng);
      q[2] = z(rng);
      for (int j = 3; j < 9; ++j) q[j] += turn(rng);
      return Eigen::VectorXd(
          q.cwiseMax(model->lowerLimits()).cwiseMin(model->upperLimits()));
    };
    while (out.free_states.size() < 256 || out.near_states.size() < 256) {
      const Eigen::VectorXd q = random();
      if (!checker.valid(q)) continue;
      auto& bucket = clearance(out, q) < 0.1 ? out.near_states : out.free_states;
      if (bucket.size() < 256) bucket.push_back(q);
    }
    while (out.edges.size() < 256) {
      const Eigen::VectorXd a = random();
      const Eigen::VectorXd toward = random();
      const double length = std::uniform_real_distribution<double>(0.05, 0.5)(rng);
      const Eigen::VectorXd b = a + (toward - a).normalized() * length;
      if (checker.valid(a) && checker.valid(b)) out.edges.emplace_back(a, b);
    }
    return out;
  }();
  return f;
}

// The state check as the seed had it: every obstacle sphere against the field, the self pairs
// through their links' bounding spheres.
bool previousValid(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field,
                   robot::KinematicsWorkspace& ws, const Eigen::VectorXd& q) {
  robot::forwardKinematics(robot.robot(), ws, q);
  const auto spheres = robot.spheres().spheres();
  auto centre = [&](int k) {
    const auto& s = spheres[static_cast<std::size_t>(k)];
    return Eigen::Vector3d(ws.X_WL(s.link) * s.sphere.center);
  };
  for (int k : robot.obstacleSpheres()) {
    if (field.distance(centre(k)) - field.interpolationBound() < robot.radius(k)) return false;
  }
  for (const auto& p : robot.pairs()) {
    const Eigen::Vector3d ba = ws.X_WL(p.link_a) * robot.boundCenter(p.link_a);
    const Eigen::Vector3d bb = ws.X_WL(p.link_b) * robot.boundCenter(p.link_b);
    if ((ba - bb).norm() >= robot.boundRadius(p.link_a) + robot.boundRadius(p.link_b)) continue;
    for (int s = p.first_a; s < p.first_a + p.count_a; ++s) {
      const Eigen::Vector3d cs = centre(s);
      for (int t = p.first_b; t < p.first_b + p.count_b; ++t) {
        if ((cs - centre(t)).norm() < robot.radius(s) + robot.radius(t)) return false;
      }
    }
  }
  return true;
}

void BM_StateCheck(benchmark::State& state) {
  const Fixture& f = fixture();
  const auto& states = state.range(0) == 0 ? f.free_states : f.near_states;
  planning::SphereChecker checker(*f.robot, *f.field);
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(checker.valid(states[i++ % states.size()]));
  state.SetLabel(state.range(0) == 0 ? "free" : "near");
}
BENCHMARK(BM_StateCheck)->Arg(0)->Arg(1);

void BM_Baseline_StateCheckBefore(benchmark::State& state) {
  const Fixture& f = fixture();
  const auto& states = state.range(0) == 0 ? f.free_states : f.near_states;
  robot::KinematicsWorkspace ws(f.robot->robot());
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(previousValid(*f.robot, *f.field, ws, states[i++ % states.size()]));
  }
  state.SetLabel(state.range(0) == 0 ? "free" : "near");
}
BENCHMARK(BM_Baseline_StateCheckBefore)->Arg(0)->Arg(1);

void BM_MotionCheck(benchmark::State& state) {
  const Fixture& f = fixture();
  planning::SphereChecker checker(*f.robot, *f.field);
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& [a, b] = f.edges[i++ % f.edges.size()];
    benchmark::DoNotOptimize(checker.motionValid(a, b));
  }
  state.counters["evaluations_per_edge"] =
      static_cast<double>(checker.stateChecks()) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_MotionCheck);

void BM_Baseline_MotionCheck1cm(benchmark::State& state) {
  const Fixture& f = fixture();
  const robot::RobotModel& model = f.robot->robot();
  std::vector<double> reach(static_cast<std::size_t>(model.dof()), 0.0);
  for (int l = 0; l < static_cast<int>(model.links().size()); ++l) {
    for (const auto& term : f.robot->motionBounds().terms(l)) {
      reach[static_cast<std::size_t>(term.q)] =
          std::max(reach[static_cast<std::size_t>(term.q)], term.reach);
    }
  }
  robot::KinematicsWorkspace ws(model);
  std::size_t i = 0, evaluations = 0;
  for (auto _ : state) {
    const auto& [a, b] = f.edges[i++ % f.edges.size()];
    double motion = 0.0;
    for (int j = 0; j < model.dof(); ++j) motion += std::abs(b[j] - a[j]) * reach[j];
    const int steps = std::max(1, static_cast<int>(std::ceil(motion / 0.01)));
    bool valid = true;
    for (int s = 1; s <= steps && valid; ++s, ++evaluations) {
      valid = previousValid(*f.robot, *f.field, ws, a + (b - a) * (static_cast<double>(s) / steps));
    }
    benchmark::DoNotOptimize(valid);
  }
  state.counters["evaluations_per_edge"] =
      static_cast<double>(evaluations) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_Baseline_MotionCheck1cm);

}  // namespace

BENCHMARK_MAIN();
