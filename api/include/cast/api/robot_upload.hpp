#pragma once
// The body of POST /v1/robots (API.md "Robots"): a cell's own files as JSON, checked and
// decoded before anything is stored.
//
//   {"id"?: "lab_ur10e", "urdf": "<robot ...>", "srdf"?: "<robot ...>",
//    "meshes": {URI: mesh}, "cast"?: {"groups", "tools", "accelerations", "spheres", "cables"}}
//
// A URI is exactly the filename the URDF writes ("package://ur_description/meshes/x.stl",
// "meshes/base.obj"); a mesh is any mesh value the scenes accept (compas_mesh.hpp), in metres,
// in the frame the file has (the URDF's origin and scale are applied by the loader). "cast" is
// the <cast> block of docs/robot-model.md as JSON:
//   "groups": {name: [joint names]},
//   "tools": [{"name", "group", "link", "tcp"?: {"xyz"?: [3], "rpy"?: [3]}}],
//   "accelerations": {joint name: limit},
//   "spheres": [{"link", "budget"?, "only_meets"?: [link names]}],
//   "cables": [{"name", "group", "model"?: "curve" | "envelope", "frame", "rest_length",
//               "radius", "mass_per_m", "bending_stiffness"?, "attach": [{"link", "xyz"}] x 2,
//               "inputs": [joint names]}].
// The names are checked by the loader (its errors say "cast block tool 'x': ...").

#include "cast/geometry/mesh_import.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace cast::api {

struct RobotUploadLimits {
  std::size_t max_urdf_bytes = std::size_t{4} << 20;
  std::size_t max_srdf_bytes = std::size_t{1} << 20;
  std::size_t max_meshes = 500;
  geometry::MeshLimits per_mesh;
  std::size_t max_total_triangles = 4'000'000;
  /// Mesh files are imported as the scenes' are (a child process when its helper is set), each
  /// within import_time_limit_s.
  geometry::ImportIsolation isolation;
  double import_time_limit_s = 30.0;
};

struct RobotUpload {
  std::optional<std::string> id;
  std::string urdf;
  std::string srdf;      ///< empty: none
  nlohmann::json cast;   ///< as given (null: none)
  std::string cast_xml;  ///< castBlockXml(cast), empty without it
  struct Mesh {
    std::string uri;
    geometry::TriangleMesh mesh;
  };
  std::vector<Mesh> meshes;  ///< in URI order, those decoded
};

/// A mesh value the caller has imported before (the server keeps what each one became), left
/// undecoded: `known(uri, value)` says so. A reference `{"sha256": "<64 hex digits>"}` (the
/// SHA-256 of a mesh value sent before) is always given to it, and must be known.
using KnownMesh = std::function<bool(const std::string& uri, const nlohmann::json& value)>;

/// Whether `value` is a reference to a mesh value sent before: {"sha256": "<64 hex digits>"}.
bool isMeshReference(const nlohmann::json& value);

/// @throws ApiError kInvalidRequest at the field's JSON pointer (a missing or mistyped field, an
///   unknown key, an id that is not [A-Za-z0-9_-]{1,64}, a document over its size cap, too many
///   meshes, an empty URI), kInvalidMesh for mesh content (as the scenes), at /meshes/<URI>.
///   Meshes `known` admits are not decoded and are not in RobotUpload::meshes (nor in the
///   triangle total: the caller adds theirs); a reference it does not know is kInvalidRequest
///   at its /meshes/<URI>.
RobotUpload robotUploadFromJson(const nlohmann::json& body, const RobotUploadLimits& limits,
                                const KnownMesh& known = {});

/// The "cast" JSON as a <cast> element for robot::UrdfOptions::cast_xml (values checked for type
/// here, names by the loader). @throws ApiError kInvalidRequest at `path`/....
std::string castBlockXml(const nlohmann::json& cast, const std::string& path);

}  // namespace cast::api
