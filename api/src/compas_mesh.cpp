#include "cast/api/compas_mesh.hpp"

#include "cast/api/api_error.hpp"
#include "cast/api/base64.hpp"
#include "cast/api/json_path.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

namespace cast::api {
namespace {

using nlohmann::json;
using Kind = geometry::MeshError::Kind;

constexpr std::string_view kMeshDtype = "compas.datastructures/Mesh";
constexpr std::string_view kBoxDtype = "compas.geometry/Box";
constexpr std::string_view kFrameDtype = "compas.geometry/Frame";
constexpr std::string_view kTransformationDtype = "compas.geometry/Transformation";

constexpr std::string_view kMeshShapes =
    "a COMPAS Mesh or Box ({\"dtype\", \"data\"} or {\"dtype\", \"value\"} or the bare data), or "
    "{\"format\": \"stl\"|\"obj\"|\"ply\"|\"gltf\"|\"glb\", \"data_base64\": \"...\"}";

[[noreturn]] void invalidRequest(const std::string& path, const std::string& message) {
  throw ApiError(ErrorCode::kInvalidRequest, path, message);
}

[[noreturn]] void invalidMesh(const std::string& path, const std::string& object, Kind kind,
                              const std::string& message) {
  throw ApiError(ErrorCode::kInvalidMesh, path, geometry::MeshError(kind, object, message).what());
}

std::string got(const json& value) {
  return std::string("got ") + value.type_name();
}

/// The member `key` of object `parent` at `path`; @throws if missing.
const json& required(const json& parent, const std::string& path, const char* key,
                     const std::string& expected) {
  if (!parent.contains(key)) invalidRequest(jsonPointerChild(path, key), "required: " + expected);
  return parent.at(key);
}

double finiteNumber(const json& value, const std::string& path) {
  if (!value.is_number()) invalidRequest(path, "expected a number, " + got(value));
  const double x = value.get<double>();
  if (!std::isfinite(x)) invalidRequest(path, "expected a finite number");
  return x;
}

Eigen::Vector3d vector3(const json& parent, const std::string& path, const char* key) {
  const json& value = required(parent, path, key, "3 numbers [x, y, z]");
  const std::string key_path = jsonPointerChild(path, key);
  if (!value.is_array() || value.size() != 3) {
    invalidRequest(key_path,
                   "expected 3 numbers [x, y, z], " +
                       (value.is_array() ? "got " + std::to_string(value.size()) : got(value)));
  }
  Eigen::Vector3d v;
  for (std::size_t i = 0; i < 3; ++i) {
    v[static_cast<Eigen::Index>(i)] = finiteNumber(value.at(i), jsonPointerChild(key_path, i));
  }
  return v;
}

/// "0", "17" -> 0, 17; anything else (sign, leading zero, space, > int) -> nullopt.
std::optional<int> integerKey(std::string_view key) {
  if (key.empty() || (key.size() > 1 && key.front() == '0')) return std::nullopt;
  int value = 0;
  const auto [end, error] = std::from_chars(key.data(), key.data() + key.size(), value);
  if (error != std::errc() || end != key.data() + key.size() || value < 0) return std::nullopt;
  return value;
}

/// The members of a COMPAS key -> item dict, sorted by integer key.
std::vector<std::pair<int, const json*>> keyedItems(const json& dict, const std::string& path,
                                                    const char* what) {
  std::vector<std::pair<int, const json*>> items;
  items.reserve(dict.size());
  for (const auto& [key, item] : dict.items()) {
    const std::optional<int> k = integerKey(key);
    if (!k) {
      invalidRequest(jsonPointerChild(path, key), std::string("expected an integer ") + what +
                                                      " key (\"0\", \"1\", ...), got \"" + key +
                                                      "\"");
    }
    items.emplace_back(*k, &item);
  }
  std::sort(items.begin(), items.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  return items;
}

geometry::ImportedMesh finish(geometry::TriangleMesh mesh, const std::string& path,
                              const std::string& object, const geometry::ImportOptions& options) {
  if (!std::isfinite(options.scale) || options.scale <= 0.0) {
    throw std::invalid_argument("meshFromJson: options.scale must be finite and positive, got " +
                                json(options.scale).dump());
  }
  if (options.scale != 1.0) mesh = geometry::scaled(mesh, options.scale);
  geometry::ImportedMesh result;
  try {
    result.cleanup = geometry::validateMesh(mesh, object, options.limits);
  } catch (const geometry::MeshError& e) {
    throw ApiError(ErrorCode::kInvalidMesh, path, e.what());
  }
  result.mesh = std::move(mesh);
  return result;
}

geometry::ImportedMesh compasMesh(const json& data, const std::string& path,
                                  const std::string& object,
                                  const geometry::ImportOptions& options) {
  const json& vertex_dict =
      required(data, path, "vertex", "an object of vertex key -> {\"x\", \"y\", \"z\"}");
  const std::string vertex_path = jsonPointerChild(path, "vertex");
  if (!vertex_dict.is_object()) {
    invalidRequest(vertex_path, "expected an object of vertex key -> {\"x\", \"y\", \"z\"}, " +
                                    got(vertex_dict));
  }
  const json& face_dict = required(data, path, "face", "an object of face key -> [vertex keys]");
  const std::string face_path = jsonPointerChild(path, "face");
  if (!face_dict.is_object()) {
    invalidRequest(face_path, "expected an object of face key -> [vertex keys], " + got(face_dict));
  }
  // compas 2.x / 1.x names of the vertex defaults.
  const json* defaults = nullptr;
  for (const char* key : {"default_vertex_attributes", "dva"}) {
    if (data.contains(key) && data.at(key).is_object()) {
      defaults = &data.at(key);
      break;
    }
  }

  geometry::TriangleMesh mesh;
  std::unordered_map<int, int> index_of_key;
  for (const auto& [key, attributes] : keyedItems(vertex_dict, vertex_path, "vertex")) {
    const std::string v_path = jsonPointerChild(vertex_path, std::to_string(key));
    if (!attributes->is_object()) {
      invalidRequest(v_path, "expected an object {\"x\", \"y\", \"z\"}, " + got(*attributes));
    }
    Eigen::Vector3d p;
    for (int axis = 0; axis < 3; ++axis) {
      const std::array<const char*, 3> names = {"x", "y", "z"};
      const char* name = names[static_cast<std::size_t>(axis)];
      const std::string c_path = jsonPointerChild(v_path, name);
      const json* c = attributes->contains(name)                        ? &attributes->at(name)
                      : defaults != nullptr && defaults->contains(name) ? &defaults->at(name)
                                                                        : nullptr;
      if (c == nullptr) {
        invalidRequest(c_path, "required: a number (not in the vertex nor in its defaults)");
      }
      if (!c->is_number()) invalidRequest(c_path, "expected a number, " + got(*c));
      p[axis] = c->get<double>();
      if (!std::isfinite(p[axis])) {
        invalidMesh(c_path, object, Kind::kNonFinite,
                    "vertex " + std::to_string(key) + " has a non-finite coordinate");
      }
    }
    index_of_key.emplace(key, static_cast<int>(mesh.vertices.size()));
    mesh.vertices.push_back(p);
  }

  for (const auto& [key, face] : keyedItems(face_dict, face_path, "face")) {
    const std::string f_path = jsonPointerChild(face_path, std::to_string(key));
    if (!face->is_array())
      invalidRequest(f_path, "expected an array of vertex keys, " + got(*face));
    if (face->size() < 3) {
      invalidMesh(f_path, object, Kind::kInvalidStructure,
                  "face " + std::to_string(key) + " has " + std::to_string(face->size()) +
                      " vertices, expected at least 3");
    }
    std::vector<int> corners;
    corners.reserve(face->size());
    for (std::size_t i = 0; i < face->size(); ++i) {
      const json& corner = face->at(i);
      const std::string c_path = jsonPointerChild(f_path, i);
      if (!corner.is_number_integer()) {
        invalidRequest(c_path,
                       "expected a vertex key (an integer), " +
                           (corner.is_number() ? std::string("got a fraction") : got(corner)));
      }
      const auto vertex_key = corner.get<long long>();
      const auto it = vertex_key >= 0 && vertex_key <= std::numeric_limits<int>::max()
                          ? index_of_key.find(static_cast<int>(vertex_key))
                          : index_of_key.end();
      if (it == index_of_key.end()) {
        invalidMesh(c_path, object, Kind::kIndexOutOfRange,
                    "face " + std::to_string(key) + " refers to vertex " +
                        std::to_string(vertex_key) + ", which is not in \"vertex\"");
      }
      corners.push_back(it->second);
    }
    if (mesh.triangles.size() + corners.size() - 2 > options.limits.max_triangles) {
      invalidMesh(
          f_path, object, Kind::kTooLarge,
          "more than " + std::to_string(options.limits.max_triangles) + " triangles (the limit)");
    }
    for (std::size_t i = 1; i + 1 < corners.size(); ++i) {  // fan from the first corner
      mesh.triangles.push_back({corners[0], corners[i], corners[i + 1]});
    }
  }
  return finish(std::move(mesh), path, object, options);
}

geometry::ImportedMesh compasBox(const json& data, const std::string& path,
                                 const std::string& object,
                                 const geometry::ImportOptions& options) {
  const Eigen::Isometry3d X_frame = compasFrameFromJson(
      required(data, path, "frame", "a COMPAS Frame"), jsonPointerChild(path, "frame"));
  Eigen::Vector3d size;
  const std::array<const char*, 3> names = {"xsize", "ysize", "zsize"};
  for (std::size_t axis = 0; axis < 3; ++axis) {
    const std::string s_path = jsonPointerChild(path, names[axis]);
    const json& value = required(data, path, names[axis], "a positive number");
    if (!value.is_number()) invalidRequest(s_path, "expected a positive number, " + got(value));
    const double s = value.get<double>();
    if (!std::isfinite(s) || s <= 0.0) {
      invalidMesh(s_path, object, Kind::kInvalidStructure,
                  std::string("box ") + names[axis] + " must be finite and positive, got " +
                      json(s).dump());
    }
    size[static_cast<Eigen::Index>(axis)] = s;
  }
  return finish(geometry::transformed(geometry::boxMesh(size), X_frame), path, object, options);
}

geometry::ImportedMesh embeddedFile(const json& value, const std::string& path,
                                    const std::string& object,
                                    const geometry::ImportOptions& options) {
  constexpr const char* kFormats = "one of \"stl\", \"obj\", \"ply\", \"gltf\", \"glb\"";
  const json& format_value = required(value, path, "format", kFormats);
  const std::string format_path = jsonPointerChild(path, "format");
  if (!format_value.is_string()) {
    invalidRequest(format_path, std::string("expected ") + kFormats + ", " + got(format_value));
  }
  const auto& format_name = format_value.get_ref<const std::string&>();
  const std::optional<geometry::MeshFormat> format = geometry::meshFormatFromName(format_name);
  if (!format) {
    invalidRequest(format_path,
                   std::string("expected ") + kFormats + ", got \"" + format_name + "\"");
  }
  const json& text = required(value, path, "data_base64", "the file's bytes in base64");
  const std::string data_path = jsonPointerChild(path, "data_base64");
  if (!text.is_string()) {
    invalidRequest(data_path, "expected the file's bytes in a base64 string, " + got(text));
  }
  const auto& encoded = text.get_ref<const std::string&>();
  const std::size_t size = base64DecodedSize(encoded);
  if (size > options.max_bytes) {
    invalidMesh(data_path, object, Kind::kTooLarge,
                std::to_string(size) + " bytes exceed the limit of " +
                    std::to_string(options.max_bytes) + " bytes");
  }
  const std::vector<std::byte> bytes = decodeBase64(encoded, data_path);
  try {
    return geometry::importMesh(bytes, *format, object, options);
  } catch (const geometry::MeshError& e) {
    throw ApiError(ErrorCode::kInvalidMesh, data_path, e.what());
  }
}

// A COMPAS Transformation's 4 x 4 row-major matrix as a rigid pose.
Eigen::Isometry3d rigidTransformation(const json& data, const std::string& path) {
  const std::string matrix_path = jsonPointerChild(path, "matrix");
  const json& rows = required(data, path, "matrix", "a 4 x 4 matrix (rows)");
  if (!rows.is_array() || rows.size() != 4) {
    invalidRequest(matrix_path, "expected a 4 x 4 matrix (4 rows of 4 numbers)");
  }
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r) {
    const json& row = rows.at(static_cast<std::size_t>(r));
    const std::string row_path = jsonPointerChild(matrix_path, std::to_string(r));
    if (!row.is_array() || row.size() != 4) invalidRequest(row_path, "expected 4 numbers");
    for (int c = 0; c < 4; ++c) {
      M(r, c) = finiteNumber(row.at(static_cast<std::size_t>(c)),
                             jsonPointerChild(row_path, std::to_string(c)));
    }
  }
  constexpr double kTolerance = 1e-6;
  if ((M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > kTolerance) {
    invalidRequest(matrix_path, "expected a rigid transformation: the last row must be 0 0 0 1 "
                                "(a projection is not a pose)");
  }
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > kTolerance ||
      R.determinant() < 0.0) {
    invalidRequest(matrix_path, "expected a rigid transformation (a rotation and a translation), "
                                "got scale, shear or a reflection");
  }
  // Re-orthonormalize what passed the tolerance so the pose is exactly rigid.
  const Eigen::Matrix3d rotation = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = rotation;
  X.translation() = M.topRightCorner<3, 1>();
  return X;
}

}  // namespace

CompasData compasData(const json& value, const std::string& path,
                      std::initializer_list<std::string_view> dtypes, const std::string& what) {
  if (!value.is_object()) invalidRequest(path, "expected " + what + ", " + got(value));
  if (!value.contains("dtype")) return {&value, path, {}};
  const json& dtype = value.at("dtype");
  const std::string dtype_path = jsonPointerChild(path, "dtype");
  if (!dtype.is_string()) invalidRequest(dtype_path, "expected a string, " + got(dtype));
  const auto& name = dtype.get_ref<const std::string&>();
  auto known = [&](const std::string& candidate) -> std::string_view {
    const auto found = std::find(dtypes.begin(), dtypes.end(), candidate);
    return found == dtypes.end() ? std::string_view() : *found;
  };
  std::string_view decoded = known(name);
  if (decoded.empty() && value.contains("inheritance")) {
    const json& bases = value.at("inheritance");
    const std::string bases_path = jsonPointerChild(path, "inheritance");
    if (!bases.is_array()) invalidRequest(bases_path, "expected an array of dtypes, " + got(bases));
    for (const json& base : bases) {
      if (!base.is_string()) invalidRequest(bases_path, "expected an array of dtypes (strings)");
      decoded = known(base.get_ref<const std::string&>());
      if (!decoded.empty()) break;
    }
  }
  if (decoded.empty()) {
    std::string expected;
    for (std::string_view d : dtypes) {
      expected += (expected.empty() ? "\"" : " or \"") + std::string(d) + "\"";
    }
    invalidRequest(dtype_path, "expected " + expected + ", got \"" + name +
                                   "\" (a subclass is accepted when its \"inheritance\" names one)");
  }
  for (const char* key : {"data", "value"}) {
    if (!value.contains(key)) continue;
    const json& data = value.at(key);
    const std::string data_path = jsonPointerChild(path, key);
    if (!data.is_object()) invalidRequest(data_path, "expected an object, " + got(data));
    return {&data, data_path, decoded};
  }
  invalidRequest(path, "expected \"data\" (compas 2.x) or \"value\" (compas 1.x) with \"dtype\"");
}

Eigen::Isometry3d compasFrameFromJson(const json& value, const std::string& path) {
  const CompasData frame =
      compasData(value, path, {kFrameDtype, kTransformationDtype},
                 "a COMPAS Frame {\"point\", \"xaxis\", \"yaxis\"} or Transformation {\"matrix\"}");
  if (frame.dtype == kTransformationDtype ||
      (frame.dtype.empty() && frame.data->contains("matrix") && !frame.data->contains("point"))) {
    return rigidTransformation(*frame.data, frame.path);
  }
  const Eigen::Vector3d point = vector3(*frame.data, frame.path, "point");
  const Eigen::Vector3d xaxis = vector3(*frame.data, frame.path, "xaxis");
  const Eigen::Vector3d yaxis = vector3(*frame.data, frame.path, "yaxis");
  constexpr double kTiny = 1e-12;
  if (xaxis.norm() <= kTiny) {
    invalidRequest(jsonPointerChild(frame.path, "xaxis"), "expected a non-zero vector");
  }
  if (yaxis.norm() <= kTiny) {
    invalidRequest(jsonPointerChild(frame.path, "yaxis"), "expected a non-zero vector");
  }
  const Eigen::Vector3d x = xaxis.normalized();
  const Eigen::Vector3d y_orthogonal = yaxis - yaxis.dot(x) * x;
  if (y_orthogonal.norm() <= 1e-9 * yaxis.norm()) {
    invalidRequest(jsonPointerChild(frame.path, "yaxis"),
                   "expected a vector not parallel to xaxis");
  }
  const Eigen::Vector3d y = y_orthogonal.normalized();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear().col(0) = x;
  X.linear().col(1) = y;
  X.linear().col(2) = x.cross(y);
  X.translation() = point;
  return X;
}

geometry::ImportedMesh meshFromJson(const json& value, const std::string& path,
                                    const std::string& object,
                                    const geometry::ImportOptions& options) {
  if (!value.is_object()) {
    invalidRequest(path, "expected a mesh: " + std::string(kMeshShapes) + ", " + got(value));
  }
  if (value.contains("format") || value.contains("data_base64")) {
    return embeddedFile(value, path, object, options);
  }
  if (value.contains("dtype")) {
    const CompasData data = compasData(value, path, {kMeshDtype, kBoxDtype}, "a mesh");
    return data.dtype == kBoxDtype
               ? compasBox(*data.data, data.path, object, options)
               : compasMesh(*data.data, data.path, object, options);
  }
  if (value.contains("vertex") || value.contains("face")) {
    return compasMesh(value, path, object, options);
  }
  if (value.contains("frame") && value.contains("xsize")) {
    return compasBox(value, path, object, options);
  }
  invalidRequest(path, "expected a mesh: " + std::string(kMeshShapes));
}

}  // namespace cast::api
