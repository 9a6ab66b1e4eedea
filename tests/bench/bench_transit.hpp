#pragma once
// The benchmark transit of bench_optimizer and bench_execution: on the post-and-lintel scene with
// the whole 18-DoF bar_lab, robot1 moves from over the rack to over the work table while robot2
// waits.

#include "cast/api/json_parse.hpp"
#include "cast/api/scene_json.hpp"
#include "cast/cable/cable_model.hpp"
#include "cast/planning/gpmp.hpp"
#include "cast/robot/builtin_robots.hpp"
#include "cast/robot/self_collision_pairs.hpp"

#include <nlohmann/json.hpp>

#include <fstream>
#include <sstream>
#include <string>

namespace cast::bench {

// low = false: robot1's TCP at z 1.56 from over the rack to over the table (a free transit);
// low = true: the same at z 1.16, grazing the members on the rack and the base on the table, so
// obstacle costs are active along the way. cable = true: with bar_lab's committed cable models
// (the cable term on).
inline const planning::GpmpProblem& transitProblem(bool low, bool cable = false) {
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
  static const auto with_cables = [](planning::GpmpProblem out) {
    out.cables = cable::findCableModels(out.robot->robot(), robot::builtinRobotsDir() / "bar_lab");
    return out;
  };
  static const planning::GpmpProblem high_cable = with_cables(high_transit);
  static const planning::GpmpProblem low_cable = with_cables(low_transit);
  if (cable) return low ? low_cable : high_cable;
  return low ? low_transit : high_transit;
}

}  // namespace cast::bench
