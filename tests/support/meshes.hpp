#pragma once
// Test meshes and an independent brute-force point-to-mesh distance (a different algorithm from
// the library's: projection onto the plane when inside, else the nearest of the three edges).

#include "cast/geometry/triangle_mesh.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

namespace cast::testing {

/// A UV sphere with `rings` latitude bands and `segments` longitudes, outward triangles.
inline geometry::TriangleMesh uvSphere(double radius, const Eigen::Vector3d& center, int rings = 12,
                                       int segments = 24) {
  geometry::TriangleMesh mesh;
  mesh.vertices.push_back(center + Eigen::Vector3d(0, 0, radius));
  for (int r = 1; r < rings; ++r) {
    const double polar = std::numbers::pi * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double azimuth = 2.0 * std::numbers::pi * s / segments;
      mesh.vertices.push_back(center + radius * Eigen::Vector3d(std::sin(polar) * std::cos(azimuth),
                                                                std::sin(polar) * std::sin(azimuth),
                                                                std::cos(polar)));
    }
  }
  mesh.vertices.push_back(center - Eigen::Vector3d(0, 0, radius));
  const int bottom = static_cast<int>(mesh.vertices.size()) - 1;
  auto ring = [&](int r, int s) { return 1 + (r - 1) * segments + (s % segments); };
  for (int s = 0; s < segments; ++s) mesh.triangles.push_back({0, ring(1, s), ring(1, s + 1)});
  for (int r = 1; r < rings - 1; ++r) {
    for (int s = 0; s < segments; ++s) {
      mesh.triangles.push_back({ring(r, s), ring(r + 1, s), ring(r + 1, s + 1)});
      mesh.triangles.push_back({ring(r, s), ring(r + 1, s + 1), ring(r, s + 1)});
    }
  }
  for (int s = 0; s < segments; ++s) {
    mesh.triangles.push_back({bottom, ring(rings - 1, s + 1), ring(rings - 1, s)});
  }
  return mesh;
}

/// A closed cylinder along z from z0 to z1 around (cx, cy), outward triangles.
inline geometry::TriangleMesh zCylinder(double radius, double cx, double cy, double z0, double z1,
                                        int segments = 32) {
  geometry::TriangleMesh mesh;
  for (double z : {z0, z1}) {
    for (int s = 0; s < segments; ++s) {
      const double a = 2.0 * std::numbers::pi * s / segments;
      mesh.vertices.emplace_back(cx + radius * std::cos(a), cy + radius * std::sin(a), z);
    }
  }
  mesh.vertices.emplace_back(cx, cy, z0);
  mesh.vertices.emplace_back(cx, cy, z1);
  const int n = segments;
  for (int s = 0; s < n; ++s) {
    const int t = (s + 1) % n;
    mesh.triangles.push_back({s, t, n + t});
    mesh.triangles.push_back({s, n + t, n + s});
    mesh.triangles.push_back({2 * n, t, s});
    mesh.triangles.push_back({2 * n + 1, n + s, n + t});
  }
  return mesh;
}

/// The box mesh of `size` centred at `center`.
inline geometry::TriangleMesh placedBox(const Eigen::Vector3d& size,
                                        const Eigen::Vector3d& center) {
  geometry::TriangleMesh mesh = geometry::boxMesh(size);
  for (auto& v : mesh.vertices) v += center;
  return mesh;
}

/// Exact signed distance to an axis-aligned box.
inline double boxSignedDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& size,
                                const Eigen::Vector3d& center) {
  const Eigen::Vector3d q = (p - center).cwiseAbs() - 0.5 * size;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

inline double segmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                              const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

/// Unsigned distance from p to the mesh, brute force.
inline double bruteForceDistance(const geometry::TriangleMesh& mesh, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices[t[0]];
    const Eigen::Vector3d& b = mesh.vertices[t[1]];
    const Eigen::Vector3d& c = mesh.vertices[t[2]];
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    const Eigen::Vector3d q = p - n * n.dot(p - a);  // projection onto the plane
    // Inside when q is on the inner side of all three edges.
    const bool inside = n.dot((b - a).cross(q - a)) >= 0 && n.dot((c - b).cross(q - b)) >= 0 &&
                        n.dot((a - c).cross(q - c)) >= 0;
    const double d = inside ? std::abs(n.dot(p - a))
                            : std::min({segmentDistance(p, a, b), segmentDistance(p, b, c),
                                        segmentDistance(p, c, a)});
    best = std::min(best, d);
  }
  return best;
}

/// Inside test for a convex closed mesh: behind every face plane.
inline bool insideConvex(const geometry::TriangleMesh& mesh, const Eigen::Vector3d& p) {
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices[t[0]];
    const Eigen::Vector3d n = (mesh.vertices[t[1]] - a).cross(mesh.vertices[t[2]] - a);
    if (n.dot(p - a) > 0) return false;
  }
  return true;
}

/// Uniform random points on the surface: area-weighted triangle, uniform barycentric point.
/// Independent of the library's own deterministic sampling (geometry::sampleSurface).
inline std::vector<Eigen::Vector3d> randomSurfacePoints(const geometry::TriangleMesh& mesh,
                                                        int count, std::mt19937& rng) {
  std::vector<double> areas;
  for (const auto& t : mesh.triangles) {
    areas.push_back((mesh.vertices[t[1]] - mesh.vertices[t[0]])
                        .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]])
                        .norm());
  }
  std::discrete_distribution<int> pick(areas.begin(), areas.end());
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Eigen::Vector3d> points;
  for (int n = 0; n < count; ++n) {
    const auto& t = mesh.triangles[static_cast<std::size_t>(pick(rng))];
    double u = unit(rng);
    double v = unit(rng);
    if (u + v > 1.0) {
      u = 1.0 - u;
      v = 1.0 - v;
    }
    const Eigen::Vector3d& a = mesh.vertices[t[0]];
    points.push_back(a + u * (mesh.vertices[t[1]] - a) + v * (mesh.vertices[t[2]] - a));
  }
  return points;
}

}  // namespace cast::testing
