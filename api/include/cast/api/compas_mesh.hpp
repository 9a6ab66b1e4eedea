#pragma once
// API.md's mesh values as geometry: a COMPAS Mesh, a COMPAS Box, or an embedded mesh file
// {"format": "stl"|"obj"|"ply"|"gltf"|"glb"|"dae", "data_base64": "..."}; and the COMPAS Frame
// decoder shared with the scene code.
//
// COMPAS data comes in the compas 2.x envelope {"dtype", "data", "guid"?}, the compas 1.x
// envelope {"dtype", "value", "guid"?}, or as the bare data dict.
// - compas.datastructures/Mesh data: "vertex": {"<key>": {"x", "y", "z", ...}}, "face":
//   {"<key>": [vertex keys, >= 3]}. Keys are non-negative integers written as strings ("0",
//   "17"; sparse after deletions). A coordinate missing from a vertex falls back to
//   "default_vertex_attributes" (2.x) / "dva" (1.x), as in COMPAS. Everything else
//   (attributes, facedata, edgedata, default_* / dva / dea / dfa, max_vertex, max_face, other
//   vertex attributes) is ignored. Faces are fan-triangulated from their first vertex: exact
//   for convex (and star-shaped from that vertex) faces; for other non-convex faces the fan
//   still covers the whole polygon (plus some area outside it), which errs on the side of
//   collision but may overlap itself.
// - compas.geometry/Box data (1.x and 2.x): {"frame": Frame, "xsize", "ysize", "zsize"}, the
//   box centred on the frame's origin with its edges along the frame's axes (12 triangles).
// - compas.geometry/Frame data: {"point": [x,y,z], "xaxis": [..], "yaxis": [..]}.
//
// Units: values are in the request's units; options.scale (e.g. 0.001 for "units": "mm") is
// applied to the resulting mesh. Errors: the shape of the JSON (a missing field, a wrong type,
// a key that is not an integer, an unknown dtype or format, invalid base64) throws
// ApiError(kInvalidRequest) with the JSON pointer of the offending (or missing) field; the
// content of a well-formed mesh (a face index with no such vertex, a face of < 3 vertices, a
// non-finite coordinate, a box size <= 0, no triangles, over the triangle or byte cap, any
// geometry::MeshError of an embedded file) throws ApiError(kInvalidMesh) whose message is the
// MeshError's ("mesh 'column_left': ..."), at the most precise path known.

#include "cast/geometry/mesh_import.hpp"

#include <Eigen/Geometry>
#include <nlohmann/json_fwd.hpp>

#include <initializer_list>
#include <string>
#include <string_view>

namespace cast::api {

/// The data dict of a COMPAS value: the "data" (2.x) or "value" (1.x) of an envelope with a
/// "dtype", else the value itself. The dtype must be one of `dtypes`, or name a subclass whose
/// "inheritance" (the dtypes of its bases, nearest first, as compas 2.x writes for user
/// subclasses) contains one: the first of those is the one decoded.
/// @throws ApiError kInvalidRequest at `path` (not an object; `what` says what was expected) or
///   at "/dtype".
struct CompasData {
  const nlohmann::json* data = nullptr;
  std::string path;     ///< of *data
  std::string_view dtype;  ///< the entry of `dtypes` decoded; empty for bare data
};
CompasData compasData(const nlohmann::json& value, const std::string& path,
                      std::initializer_list<std::string_view> dtypes, const std::string& what);

/// A COMPAS Frame (bare or in either envelope, dtype "compas.geometry/Frame") as the pose of
/// the frame: translation = point, rotation columns = xaxis normalized, yaxis orthonormalized
/// against it (Gram-Schmidt), their cross product. Or a rigid COMPAS Transformation (dtype
/// "compas.geometry/Transformation", or bare {"matrix"}: 4 x 4, row-major, the translation in
/// the last column), the pose it maps the world frame to. The point or translation is in the
/// request's units (the caller scales it).
/// @throws ApiError kInvalidRequest at `path` + "/point", "/xaxis", "/yaxis" (not 3 finite
///   numbers, a zero axis, yaxis parallel to xaxis), + "/matrix" (not 4 x 4 finite numbers, a
///   last row other than 0 0 0 1, a rotation part that is not orthonormal with determinant 1
///   within 1e-6: scale, shear, reflection or projection) or "/dtype".
Eigen::Isometry3d compasFrameFromJson(const nlohmann::json& value, const std::string& path);

/// Decodes a mesh value at JSON pointer `path` for scene object `object` (named in mesh error
/// messages); options.scale and options.limits apply to every kind, options.max_bytes to the
/// decoded bytes of an embedded file (checked before decoding).
/// @throws ApiError as described above; std::invalid_argument if options.scale is not finite
///   and positive.
geometry::ImportedMesh meshFromJson(const nlohmann::json& value, const std::string& path,
                                    const std::string& object,
                                    const geometry::ImportOptions& options);

}  // namespace cast::api
