#include "cast/geometry/triangle_mesh.hpp"

#include <sstream>
#include <utility>

namespace cast::geometry {

MeshError::MeshError(Kind kind, std::string object, const std::string& message)
    : std::runtime_error("mesh '" + object + "': " + message),
      kind_(kind),
      object_(std::move(object)) {}

void checkWithinWorld(const TriangleMesh& mesh, std::string_view object) {
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const double farthest = mesh.vertices[i].cwiseAbs().maxCoeff();
    if (!(farthest <= kWorldBound_m)) {
      std::ostringstream text;
      text << "vertex " << i << " lies " << farthest << " m from the origin along an axis; every "
           << "vertex must be within " << kWorldBound_m << " m (the world bound)";
      throw MeshError(MeshError::Kind::kOutOfBounds, std::string(object), text.str());
    }
  }
}

MeshCleanup validateMesh(TriangleMesh& mesh, std::string_view object, const MeshLimits& limits) {
  const std::string name(object);
  if (mesh.triangles.size() > limits.max_triangles) {
    throw MeshError(MeshError::Kind::kTooLarge, name,
                    std::to_string(mesh.triangles.size()) + " triangles exceed the limit of " +
                        std::to_string(limits.max_triangles));
  }
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (!mesh.vertices[i].allFinite()) {
      throw MeshError(MeshError::Kind::kNonFinite, name,
                      "vertex " + std::to_string(i) + " has a non-finite coordinate");
    }
  }
  checkWithinWorld(mesh, object);
  const auto vertex_count = static_cast<long long>(mesh.vertices.size());
  MeshCleanup cleanup;
  std::vector<std::array<int, 3>> kept;
  kept.reserve(mesh.triangles.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    for (int index : tri) {
      if (index < 0 || index >= vertex_count) {
        throw MeshError(MeshError::Kind::kIndexOutOfRange, name,
                        "face " + std::to_string(t) + " refers to vertex " + std::to_string(index) +
                            " but there are " + std::to_string(vertex_count) + " vertices");
      }
    }
    const Eigen::Vector3d& a = mesh.vertices[tri[0]];
    const Eigen::Vector3d& b = mesh.vertices[tri[1]];
    const Eigen::Vector3d& c = mesh.vertices[tri[2]];
    // Zero area relative to the triangle's own size: repeated or collinear vertices.
    const double scale = std::max({(b - a).squaredNorm(), (c - a).squaredNorm(), 1e-300});
    if ((b - a).cross(c - a).squaredNorm() <= 1e-24 * scale * scale) {
      ++cleanup.degenerate_dropped;
      continue;
    }
    kept.push_back(tri);
  }
  mesh.triangles = std::move(kept);
  if (mesh.triangles.empty()) {
    throw MeshError(MeshError::Kind::kEmpty, name,
                    cleanup.degenerate_dropped > 0
                        ? "has no triangles with non-zero area (" +
                              std::to_string(cleanup.degenerate_dropped) + " degenerate dropped)"
                        : "has no triangles");
  }
  return cleanup;
}

TriangleMesh transformed(const TriangleMesh& mesh, const Eigen::Isometry3d& X) {
  TriangleMesh out = mesh;
  for (Eigen::Vector3d& v : out.vertices) v = X * v;
  return out;
}

TriangleMesh scaled(const TriangleMesh& mesh, double scale) {
  TriangleMesh out = mesh;
  for (Eigen::Vector3d& v : out.vertices) v *= scale;
  return out;
}

Eigen::AlignedBox3d bounds(const TriangleMesh& mesh) {
  Eigen::AlignedBox3d box;  // empty
  for (const auto& tri : mesh.triangles) {
    for (int index : tri) box.extend(mesh.vertices[index]);
  }
  return box;
}

double surfaceArea(const TriangleMesh& mesh) {
  double area = 0.0;
  for (const auto& tri : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices[tri[0]];
    area += 0.5 * (mesh.vertices[tri[1]] - a).cross(mesh.vertices[tri[2]] - a).norm();
  }
  return area;
}

TriangleMesh boxMesh(const Eigen::Vector3d& size) {
  TriangleMesh mesh;
  const Eigen::Vector3d h = 0.5 * size;
  for (int i = 0; i < 8; ++i) {
    mesh.vertices.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                               (i & 4) ? h.z() : -h.z());
  }
  // Two triangles per face, counter-clockwise seen from outside.
  mesh.triangles = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                    {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  return mesh;
}

}  // namespace cast::geometry
