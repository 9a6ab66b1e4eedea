#include "geometry_commands.hpp"

#include "arguments.hpp"
#include "cast/api/api_error.hpp"
#include "cast/api/json_parse.hpp"
#include "cast/api/robot_json.hpp"
#include "cast/api/scene_json.hpp"
#include "cast/geometry/distance_field.hpp"
#include "cast/robot/kinematics.hpp"
#include "cast/robot/robot_spheres.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <fstream>
#include <iostream>
#include <sstream>

namespace cast::cli {

int runSpheres(std::span<const std::string> args) {
  const Arguments arguments(args, {"robot", "package-dir", "srdf", "joints"});
  if (!arguments.positionals().empty()) {
    throw UsageError("spheres: unexpected argument '" + arguments.positionals().front() + "'");
  }
  const auto model = loadRobotArgument(arguments.value("robot"), arguments.values("package-dir"),
                                       arguments.value("srdf"));
  const std::optional<std::string> joints = arguments.value("joints");
  const Eigen::VectorXd q =
      joints ? parseJointValues(*joints, model->dof()) : Eigen::VectorXd::Zero(model->dof());
  std::cerr << "cast: fitting spheres to " << model->name() << "'s links...\n";
  const robot::RobotSpheres spheres = robot::fitRobotSpheres(*model);
  robot::KinematicsWorkspace ws(*model);
  robot::forwardKinematics(*model, ws, q);
  nlohmann::json out = api::spheresJson(*model, spheres, ws);
  out["report"] = api::sphereReportJson(*model, spheres);
  std::cout << out.dump(2) << "\n";
  return 0;
}

namespace {

Eigen::Vector3d parsePoint(const std::string& text) {
  std::istringstream in(text);
  Eigen::Vector3d p;
  char comma = 0;
  if (!(in >> p.x() >> comma) || comma != ',' || !(in >> p.y() >> comma) || comma != ',' ||
      !(in >> p.z()) || !(in >> std::ws).eof() || !p.allFinite()) {
    throw UsageError("--query: expected x,y,z (three finite numbers), got '" + text + "'");
  }
  return p;
}

}  // namespace

int runField(std::span<const std::string> args) {
  const Arguments arguments(args, {"cell", "query"});
  if (arguments.positionals().size() != 1) {
    throw UsageError("field: expected one SCENE.json argument");
  }
  std::vector<Eigen::Vector3d> queries;
  for (const std::string& text : arguments.values("query")) queries.push_back(parsePoint(text));
  if (queries.empty()) throw UsageError("field: at least one --query x,y,z is required");

  const std::string& file = arguments.positionals().front();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw UsageError("field: cannot read '" + file + "'");
  std::ostringstream text;
  text << in.rdbuf();
  api::Scene scene;
  try {
    scene = api::sceneFromJson(api::parseJson(text.str()));
  } catch (const api::ApiError& e) {
    throw UsageError(file + ": " + e.what());
  }
  if (const std::optional<std::string> cell = arguments.value("cell")) {
    try {
      std::size_t used = 0;
      scene.field.cell_m = std::stod(*cell, &used);
      if (used != cell->size() || !(scene.field.cell_m > 0.0)) throw std::invalid_argument("");
    } catch (const std::logic_error&) {
      throw UsageError("--cell: expected a positive number, got '" + *cell + "'");
    }
  }

  const auto start = std::chrono::steady_clock::now();
  geometry::DistanceField field = [&] {
    try {
      return geometry::DistanceField::build(scene.fieldObjects(), scene.field);
    } catch (const geometry::FieldError& e) {
      throw UsageError(file + ": " + e.what());
    }
  }();
  const double build_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();

  nlohmann::json results = nlohmann::json::array();
  for (const Eigen::Vector3d& p : queries) {
    Eigen::Vector3d gradient;
    const double distance = field.distance(p, &gradient);
    results.push_back({{"point", {p.x(), p.y(), p.z()}},
                       {"distance", distance},
                       {"gradient", {gradient.x(), gradient.y(), gradient.z()}}});
  }
  const nlohmann::json out = {
      {"dims", {field.dims().x(), field.dims().y(), field.dims().z()}},
      {"cell_m", field.cellSize()},
      {"origin", {field.origin().x(), field.origin().y(), field.origin().z()}},
      {"nodes", field.nodeCount()},
      {"build_ms", build_ms},
      {"queries", std::move(results)}};
  std::cout << out.dump(2) << "\n";
  return 0;
}

}  // namespace cast::cli
