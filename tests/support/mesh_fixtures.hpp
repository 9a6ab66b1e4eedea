#pragma once
// Shared fixtures for the mesh tests: a temporary folder, mesh files built byte by byte (binary
// STL, glTF with its buffer, GLB) and base64 (support/base64.hpp), so that every test writes the
// exact input it checks at run time.

#include "support/base64.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace cast::testing {

inline std::vector<std::byte> bytesOf(std::string_view text) {
  std::vector<std::byte> out(text.size());
  if (!text.empty()) std::memcpy(out.data(), text.data(), text.size());
  return out;
}

inline std::string textOf(std::span<const std::byte> bytes) {
  return {reinterpret_cast<const char*>(bytes.data()), bytes.size()};
}

/// A fresh folder under the system temp dir, removed with everything in it at the end.
class TempDir {
 public:
  TempDir() {
    std::random_device device;
    path_ = std::filesystem::temp_directory_path() /
            ("cast-mesh-test-" + std::to_string(device()) + "-" + std::to_string(device()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }

  std::filesystem::path write(const std::string& name, std::span<const std::byte> bytes) const {
    const std::filesystem::path file = path_ / name;
    std::ofstream out(file, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
    return file;
  }
  std::filesystem::path write(const std::string& name, std::string_view text) const {
    return write(name, bytesOf(text));
  }

  /// Names of the entries in the folder (sorted), to prove an import created nothing.
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& entry : std::filesystem::directory_iterator(path_)) {
      names.push_back(entry.path().filename().string());
    }
    std::sort(names.begin(), names.end());
    return names;
  }

 private:
  std::filesystem::path path_;
};

using Triangle = std::array<Eigen::Vector3f, 3>;

inline void appendLe32(std::vector<std::byte>& out, std::uint32_t value) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::byte>((value >> (8 * i)) & 0xffu));
}

inline void appendFloat(std::vector<std::byte>& out, float value) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  appendLe32(out, bits);
}

/// A binary STL: 80-byte header, triangle count (`declared`, default the real count), then per
/// triangle a normal, three vertices and a zero attribute word.
inline std::vector<std::byte> binaryStl(const std::vector<Triangle>& triangles,
                                        std::int64_t declared = -1,
                                        std::string_view header = "cast test binary STL") {
  std::vector<std::byte> out(80, std::byte{' '});
  std::memcpy(out.data(), header.data(), std::min<std::size_t>(header.size(), 80));
  appendLe32(out, static_cast<std::uint32_t>(
                      declared < 0 ? static_cast<std::int64_t>(triangles.size()) : declared));
  for (const Triangle& t : triangles) {
    const Eigen::Vector3f n = (t[1] - t[0]).cross(t[2] - t[0]).normalized();
    for (int k = 0; k < 3; ++k) appendFloat(out, n[k]);
    for (const Eigen::Vector3f& v : t) {
      for (int k = 0; k < 3; ++k) appendFloat(out, v[k]);
    }
    out.push_back(std::byte{0});
    out.push_back(std::byte{0});
  }
  return out;
}

/// The glTF 2.0 buffer of one unit square in the z = 0 plane: 4 float positions (48 bytes),
/// then 6 uint16 indices (12 bytes), two counter-clockwise triangles seen from +z.
inline std::vector<std::byte> gltfSquareBuffer() {
  std::vector<std::byte> out;
  for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 1.f, 1.f, 0.f, 0.f, 1.f, 0.f}) appendFloat(out, v);
  for (unsigned i : {0u, 1u, 2u, 0u, 2u, 3u}) {
    out.push_back(static_cast<std::byte>(i & 0xffu));
    out.push_back(static_cast<std::byte>(i >> 8));
  }
  return out;
}

/// glTF 2.0 JSON for gltfSquareBuffer(): one mesh, instanced by one node per entry of `nodes`
/// (each the members of a glTF node besides "mesh", e.g. R"("translation": [10, 0, 0])").
/// `buffer_uri` is a JSON string literal (with quotes) or empty for a GLB's own buffer. `extra`
/// is spliced into the top-level object (e.g. images, textures, materials).
inline std::string gltfSquareJson(const std::string& buffer_uri,
                                  const std::vector<std::string>& nodes = {""},
                                  const std::string& extra = "", bool with_material = false) {
  std::string node_list;
  std::string node_indices;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    if (i > 0) {
      node_list += ", ";
      node_indices += ", ";
    }
    node_list += R"({"mesh": 0)";
    if (!nodes[i].empty()) node_list += ", " + nodes[i];
    node_list += "}";
    node_indices += std::to_string(i);
  }
  return R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [)" + node_indices +
         R"(]}], "nodes": [)" + node_list +
         R"(], "meshes": [{"primitives": [{"attributes": {"POSITION": 1}, "indices": 0)" +
         (with_material ? R"(, "material": 0)" : "") + R"(}]}], "buffers": [{"byteLength": 60)" +
         (buffer_uri.empty() ? "" : ", \"uri\": " + buffer_uri) +
         R"(}], "bufferViews": [{"buffer": 0, "byteOffset": 48, "byteLength": 12, "target": 34963},
         {"buffer": 0, "byteOffset": 0, "byteLength": 48, "target": 34962}],
         "accessors": [{"bufferView": 0, "componentType": 5123, "count": 6, "type": "SCALAR"},
         {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3",
          "min": [0, 0, 0], "max": [1, 1, 0]}])" +
         extra + "}";
}

inline std::string dataUri(std::span<const std::byte> bytes,
                           std::string_view mime = "application/octet-stream") {
  return "\"data:" + std::string(mime) + ";base64," + base64Encode(bytes) + "\"";
}

/// A GLB container: header, JSON chunk (space padded), BIN chunk (zero padded).
inline std::vector<std::byte> glb(std::string json, std::vector<std::byte> bin) {
  while (json.size() % 4 != 0) json.push_back(' ');
  while (bin.size() % 4 != 0) bin.push_back(std::byte{0});
  std::vector<std::byte> out;
  appendLe32(out, 0x46546C67u);  // "glTF"
  appendLe32(out, 2);
  appendLe32(out, static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
  appendLe32(out, static_cast<std::uint32_t>(json.size()));
  appendLe32(out, 0x4E4F534Au);  // "JSON"
  const std::vector<std::byte> json_bytes = bytesOf(json);
  out.insert(out.end(), json_bytes.begin(), json_bytes.end());
  appendLe32(out, static_cast<std::uint32_t>(bin.size()));
  appendLe32(out, 0x004E4942u);  // "BIN\0"
  out.insert(out.end(), bin.begin(), bin.end());
  return out;
}

}  // namespace cast::testing
