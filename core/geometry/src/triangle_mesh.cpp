#include "cast/geometry/triangle_mesh.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numbers>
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

TriangleMesh cylinderMesh(double radius, double length, int sides) {
  TriangleMesh mesh;
  const double corner = radius / std::cos(std::numbers::pi / sides);  // apothem = radius
  const double h = 0.5 * length;
  for (int k = 0; k < sides; ++k) {
    const double a = 2.0 * std::numbers::pi * (k + 0.5) / sides;
    mesh.vertices.emplace_back(corner * std::cos(a), corner * std::sin(a), -h);
    mesh.vertices.emplace_back(corner * std::cos(a), corner * std::sin(a), h);
  }
  const int bottom = static_cast<int>(mesh.vertices.size());
  mesh.vertices.emplace_back(0.0, 0.0, -h);
  mesh.vertices.emplace_back(0.0, 0.0, h);
  for (int k = 0; k < sides; ++k) {
    const int a0 = 2 * k, a1 = 2 * k + 1;
    const int b0 = 2 * ((k + 1) % sides), b1 = b0 + 1;
    mesh.triangles.push_back({a0, b0, b1});  // outward, counter-clockwise from outside
    mesh.triangles.push_back({a0, b1, a1});
    mesh.triangles.push_back({bottom, b0, a0});
    mesh.triangles.push_back({bottom + 1, a1, b1});
  }
  return mesh;
}

TriangleMesh sphereMesh(double radius, int subdivisions) {
  // The icosahedron's 12 vertices on the unit sphere, then each triangle split in four with the
  // new vertices pushed onto the sphere.
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0},  {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t},  {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  for (Eigen::Vector3d& p : v) p.normalize();
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int level = 0; level < subdivisions; ++level) {
    std::map<std::pair<int, int>, int> middle;
    auto mid = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto [it, inserted] = middle.try_emplace(key, static_cast<int>(v.size()));
      if (inserted) v.push_back((v[a] + v[b]).normalized());
      return it->second;
    };
    std::vector<std::array<int, 3>> next;
    for (const auto& [a, b, c] : f) {
      const int ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
      next.push_back({a, ab, ca});
      next.push_back({b, bc, ab});
      next.push_back({c, ca, bc});
      next.push_back({ab, bc, ca});
    }
    f = std::move(next);
  }
  // The nearest face plane to the centre sets the scale that puts every face outside the sphere.
  double nearest = 1.0;
  for (const auto& [a, b, c] : f) {
    const Eigen::Vector3d n = (v[b] - v[a]).cross(v[c] - v[a]).normalized();
    nearest = std::min(nearest, std::abs(n.dot(v[a])));
  }
  TriangleMesh mesh;
  for (const Eigen::Vector3d& p : v) mesh.vertices.push_back(p * (radius / nearest));
  for (const auto& [a, b, c] : f) mesh.triangles.push_back({a, b, c});
  return mesh;
}

}  // namespace cast::geometry
