#include "cast/api/scene_json.hpp"

#include "cast/api/api_error.hpp"
#include "cast/api/compas_mesh.hpp"
#include "cast/api/json_parse.hpp"
#include "cast/api/json_path.hpp"
#include "cast/robot/builtin_robots.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <set>
#include <utility>

namespace cast::api {
namespace {

ApiError invalid(const std::string& path, const std::string& message) {
  return ApiError(ErrorCode::kInvalidRequest, path, message);
}

double positiveNumber(const nlohmann::json& value, const std::string& path) {
  if (!value.is_number() || !std::isfinite(value.get<double>()) || value.get<double>() <= 0.0) {
    throw invalid(path, "expected a positive number, got " + value.dump());
  }
  return value.get<double>();
}

Eigen::Vector3d point3(const nlohmann::json& value, const std::string& path) {
  if (!value.is_array() || value.size() != 3) throw invalid(path, "expected [x, y, z]");
  Eigen::Vector3d p;
  for (std::size_t i = 0; i < 3; ++i) {
    const nlohmann::json& c = value.at(i);
    if (!c.is_number() || !std::isfinite(c.get<double>())) {
      throw invalid(jsonPointerChild(path, i), "expected a finite number");
    }
    p[static_cast<Eigen::Index>(i)] = c.get<double>();
  }
  return p;
}

// Ids name objects in URLs (DELETE /v1/scenes/{id}/objects/{object_id}) and in messages.
void checkObjectId(const std::string& id, const std::string& path) {
  constexpr std::size_t kMaxIdLength = 256;
  if (id.size() > kMaxIdLength) {
    throw invalid(path, "expected an id of at most " + std::to_string(kMaxIdLength) + " bytes");
  }
  for (const char c : id) {
    if (c == '/') {
      throw invalid(path,
                    "an object id may not contain '/' (ids are path segments of "
                    "/v1/scenes/{id}/objects/{object_id}), got '" +
                        id + "'");
    }
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      throw invalid(path, "an object id may not contain control characters");
    }
  }
}

// `scale` (the scene's units) applies to the region; cell_m and max_distance_m are metres by name.
geometry::FieldOptions fieldOptions(const nlohmann::json& scene, const std::string& path,
                                    double scale) {
  geometry::FieldOptions options;
  if (!scene.contains("field")) return options;
  const std::string field_path = jsonPointerChild(path, "field");
  const nlohmann::json& field = scene.at("field");
  if (!field.is_object()) throw invalid(field_path, "expected an object");
  rejectUnknownFields(field, field_path, {"cell_m", "max_distance_m", "min", "max"});
  if (field.contains("cell_m")) {
    options.cell_m = positiveNumber(field.at("cell_m"), jsonPointerChild(field_path, "cell_m"));
  }
  if (field.contains("max_distance_m")) {
    options.max_distance_m =
        positiveNumber(field.at("max_distance_m"), jsonPointerChild(field_path, "max_distance_m"));
    options.margin_m = options.max_distance_m;
  }
  const bool has_min = field.contains("min");
  const bool has_max = field.contains("max");
  if (has_min != has_max) {
    throw invalid(jsonPointerChild(field_path, has_min ? "max" : "min"),
                  "min and max are given together");
  }
  if (has_min) {
    const Eigen::Vector3d lo = scale * point3(field.at("min"), jsonPointerChild(field_path, "min"));
    const Eigen::Vector3d hi = scale * point3(field.at("max"), jsonPointerChild(field_path, "max"));
    if ((hi.array() <= lo.array()).any()) {
      throw invalid(jsonPointerChild(field_path, "max"), "expected max > min in x, y and z");
    }
    for (const auto& [corner, key] : {std::pair{lo, "min"}, std::pair{hi, "max"}}) {
      if (corner.cwiseAbs().maxCoeff() > geometry::kWorldBound_m) {
        throw invalid(jsonPointerChild(field_path, key),
                      std::string("beyond the world bound of 1000 m") +
                          (scale == 1.0 ? " (millimetres? set \"units\": \"mm\": it applies to the "
                                          "region too)"
                                        : ""));
      }
    }
    options.region = Eigen::AlignedBox3d(lo, hi);
  }
  return options;
}

}  // namespace

std::string Scene::robotId() const {
  return robot.empty() ? std::string(robot::kDefaultRobot) : robot;
}

std::vector<geometry::FieldObject> Scene::fieldObjects() const {
  std::vector<geometry::FieldObject> out;
  out.reserve(objects.size());
  for (const SceneObject& object : objects) out.push_back({object.id, object.mesh_W});
  return out;
}

Scene sceneFromJson(const nlohmann::json& value, const std::string& path, const SceneLimits& limits,
                    const std::vector<std::string_view>& also_known) {
  if (!value.is_object()) throw invalid(path, "expected a scene object");
  std::vector<std::string_view> known = {"robot", "units", "field", "objects"};
  known.insert(known.end(), also_known.begin(), also_known.end());
  rejectUnknownFields(value, path, known);
  Scene scene;
  if (value.contains("robot")) {
    if (!value.at("robot").is_string() || value.at("robot").get<std::string>().empty()) {
      throw invalid(jsonPointerChild(path, "robot"), "expected a robot id");
    }
    scene.robot = value.at("robot").get<std::string>();
  }
  double scale = 1.0;
  if (value.contains("units")) {
    const nlohmann::json& units = value.at("units");
    if (units == "mm") {
      scale = 0.001;
    } else if (units != "m") {
      throw invalid(jsonPointerChild(path, "units"), "expected \"m\" or \"mm\"");
    }
  }
  scene.field = fieldOptions(value, path, scale);

  const std::string objects_path = jsonPointerChild(path, "objects");
  if (!value.contains("objects")) throw invalid(objects_path, "missing (a list of objects)");
  const nlohmann::json& objects = value.at("objects");
  if (!objects.is_array()) throw invalid(objects_path, "expected a list of objects");
  if (objects.size() > limits.max_objects) {
    throw invalid(objects_path, "more than " + std::to_string(limits.max_objects) + " objects");
  }
  std::set<std::string> ids;
  std::size_t total_triangles = 0;
  geometry::ImportOptions import;
  import.scale = scale;
  import.limits = limits.per_mesh;
  import.isolation = limits.isolation;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const std::string object_path = jsonPointerChild(objects_path, i);
    const nlohmann::json& object = objects.at(i);
    if (!object.is_object()) throw invalid(object_path, "expected an object");
    rejectUnknownFields(object, object_path, {"id", "mesh", "frame"});
    const std::string id_path = jsonPointerChild(object_path, "id");
    if (!object.contains("id") || !object.at("id").is_string() ||
        object.at("id").get<std::string>().empty()) {
      throw invalid(id_path, "expected a non-empty string id");
    }
    const std::string id = object.at("id").get<std::string>();
    checkObjectId(id, id_path);
    if (!ids.insert(id).second) throw invalid(id_path, "duplicate object id '" + id + "'");
    if (!object.contains("mesh")) throw invalid(jsonPointerChild(object_path, "mesh"), "missing");

    SceneObject out;
    out.id = id;
    if (object.contains("frame")) {
      out.X_WO = compasFrameFromJson(object.at("frame"), jsonPointerChild(object_path, "frame"));
      out.X_WO.translation() *= scale;
    }
    import.isolation.termination =
        limits.isolation.termination || Termination::after(limits.import_time_limit_s);
    geometry::ImportedMesh imported =
        meshFromJson(object.at("mesh"), jsonPointerChild(object_path, "mesh"), id, import);
    total_triangles += imported.mesh.triangleCount();
    if (total_triangles > limits.max_total_triangles) {
      throw ApiError(ErrorCode::kInvalidMesh, object_path,
                     "the scene exceeds " + std::to_string(limits.max_total_triangles) +
                         " triangles in total");
    }
    out.mesh_W = geometry::transformed(imported.mesh, out.X_WO);
    try {
      geometry::checkWithinWorld(out.mesh_W, id);
    } catch (const geometry::MeshError& e) {
      throw ApiError(ErrorCode::kInvalidMesh,
                     jsonPointerChild(object_path, object.contains("frame") ? "frame" : "mesh"),
                     std::string(e.what()) + " once placed");
    }
    out.degenerate_dropped = imported.cleanup.degenerate_dropped;
    scene.objects.push_back(std::move(out));
  }
  return scene;
}

}  // namespace cast::api
