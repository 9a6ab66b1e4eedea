#pragma once
// A scene in API.md's shape (POST /v1/scenes, and the inline scenes of plans and the CLI):
//   {"robot": "bar_lab", "units": "m"|"mm"?, "objects": [{"id", "mesh", "frame"?}],
//    "field": {"cell_m"?, "min"?, "max"?, "max_distance_m"?}?}
// decoded into world-frame meshes (metres) and the distance-field options. Object meshes are
// in the object's frame and in the scene's units; the frame's point is in the scene's units too.
// The "field" values are always metres (cell_m, min, max, max_distance_m).

#include "cast/geometry/distance_field.hpp"
#include "cast/geometry/mesh_import.hpp"

#include <Eigen/Geometry>
#include <nlohmann/json_fwd.hpp>

#include <string>
#include <string_view>
#include <vector>

namespace cast::api {

struct SceneObject {
  std::string id;
  geometry::TriangleMesh mesh_W;  ///< world frame, metres
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  std::size_t degenerate_dropped = 0;
};

struct Scene {
  std::string robot;  ///< empty: robot::kDefaultRobot
  std::vector<SceneObject> objects;
  geometry::FieldOptions field;

  /// `robot`, or robot::kDefaultRobot when the scene names none.
  std::string robotId() const;

  /// The objects as distance-field input.
  std::vector<geometry::FieldObject> fieldObjects() const;
};

struct SceneLimits {
  geometry::MeshLimits per_mesh;  ///< triangle cap of one object
  std::size_t max_objects = 1000;
  std::size_t max_total_triangles = 4'000'000;
  /// Mesh files are imported in a child process when its helper is set (the server's way). Each
  /// object's import stops at isolation.termination (e.g. a server's stop flag) or
  /// import_time_limit_s after its decoding starts, whichever comes first.
  geometry::ImportIsolation isolation;
  double import_time_limit_s = 30.0;
};

/// `value` has "robot", "units", "field" and "objects", and the fields of `also_known` that the
/// caller reads itself (an assembly's steps).
/// @throws ApiError: kInvalidRequest with the JSON pointer of the field (below `path`) for a
///   malformed scene (missing, mistyped or unknown field, duplicate or empty id, an id with '/'
///   or a control character, unknown units, bad field box), kInvalidMesh for mesh content.
Scene sceneFromJson(const nlohmann::json& value, const std::string& path = "",
                    const SceneLimits& limits = {},
                    const std::vector<std::string_view>& also_known = {});

}  // namespace cast::api
