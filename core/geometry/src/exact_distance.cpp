#include "cast/geometry/exact_distance.hpp"

#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/math/bv/OBBRSS.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <numbers>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

namespace cast::geometry {

struct MeshBvh::Impl {
  std::string name;
  TriangleMesh mesh;  ///< validated; triangle i is FCL primitive i
  fcl::BVHModel<fcl::OBBRSSd> bvh;
  std::vector<Eigen::Vector3d> normals;           ///< unit normal of each triangle, in M
  std::vector<Eigen::Vector3d> unique_vertices;   ///< welded, referenced by a triangle, in M
  std::vector<Eigen::Vector3d> component_points;  ///< one vertex of each connected component
  Eigen::AlignedBox3d bounds;
  bool closed = false;
};

struct MeshBvhAccess {
  static const MeshBvh::Impl& impl(const MeshBvh& mesh) {
    if (!mesh.impl_) throw std::logic_error("MeshBvh: used after it was moved from");
    return *mesh.impl_;
  }
};

namespace {

using Impl = MeshBvh::Impl;

int findRoot(std::vector<int>& parent, int i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

// Everything about the mesh the queries need besides the tree. `input_triangles` are the
// input's, before validateMesh dropped degenerate ones: zero-area triangles add nothing to a
// winding number, but dropping a sliver can unbalance its neighbours' edges (or keeping it its
// own), so closedness accepts either list.
void analyzeTopology(Impl& impl, const std::vector<std::array<int, 3>>& input_triangles) {
  const TriangleMesh& mesh = impl.mesh;
  // Weld exactly equal coordinates (STL and many exporters repeat vertices per triangle).
  // std::map compares with <, so -0.0 and 0.0 weld too.
  std::map<std::array<double, 3>, int> welded_index;
  std::vector<Eigen::Vector3d> welded_points;
  std::vector<int> weld(mesh.vertices.size(), -1);
  for (const auto& tri : input_triangles) {
    for (int v : tri) {
      if (weld[v] >= 0) continue;
      const Eigen::Vector3d& p = mesh.vertices[v];
      const auto [it, inserted] =
          welded_index.try_emplace({p.x(), p.y(), p.z()}, static_cast<int>(welded_points.size()));
      if (inserted) welded_points.push_back(p);
      weld[v] = it->second;
    }
  }

  // Closed: every directed edge balanced by its reverse, over the input triangles or over the
  // kept ones (a dropped sliver bounds no area either way).
  auto balanced = [&weld](const std::vector<std::array<int, 3>>& triangles) {
    std::unordered_map<std::uint64_t, int> edge_balance;
    for (const auto& tri : triangles) {
      for (int k = 0; k < 3; ++k) {
        const int from = weld[tri[k]];
        const int to = weld[tri[(k + 1) % 3]];
        if (from == to) continue;
        const auto lo = static_cast<std::uint64_t>(std::min(from, to));
        const auto hi = static_cast<std::uint64_t>(std::max(from, to));
        edge_balance[(lo << 32) | hi] += from < to ? 1 : -1;
      }
    }
    return std::all_of(edge_balance.begin(), edge_balance.end(),
                       [](const auto& entry) { return entry.second == 0; });
  };
  impl.closed = balanced(input_triangles) || balanced(mesh.triangles);

  // Components and surface vertices over the kept triangles (what the tree and queries see; a
  // vertex used only by a dropped sliver can lie off the surface).
  std::vector<int> parent(welded_points.size());
  for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<int>(i);
  std::vector<char> used(welded_points.size(), 0);
  for (const auto& tri : mesh.triangles) {
    const int r0 = findRoot(parent, weld[tri[0]]);
    parent[findRoot(parent, weld[tri[1]])] = r0;
    parent[findRoot(parent, weld[tri[2]])] = r0;
    for (int v : tri) used[weld[v]] = 1;
  }
  for (std::size_t i = 0; i < welded_points.size(); ++i) {
    if (used[i]) impl.unique_vertices.push_back(welded_points[i]);
  }
  std::vector<char> seen(parent.size(), 0);
  for (const auto& tri : mesh.triangles) {
    const int root = findRoot(parent, weld[tri[0]]);
    if (!seen[root]) {
      seen[root] = 1;
      impl.component_points.push_back(mesh.vertices[tri[0]]);
    }
  }
}

void requireRigid(const Eigen::Isometry3d& X, const char* function, const char* argument) {
  const std::string where = std::string(function) + ": " + argument;
  if (!X.matrix().allFinite()) throw std::invalid_argument(where + " is not finite");
  const Eigen::Matrix3d R = X.linear();
  const double orthonormality =
      (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthonormality > 1e-9 || R.determinant() <= 0.0) {
    throw std::invalid_argument(where + " is not a rigid transform (rotation not orthonormal)");
  }
  const Eigen::RowVector4d last_row = X.matrix().row(3);
  if (last_row != Eigen::RowVector4d(0, 0, 0, 1)) {
    throw std::invalid_argument(where + " is not a rigid transform (last row not 0 0 0 1)");
  }
}

// Generalized winding number of the closed mesh around q (both in M): +-1 inside, 0 outside.
// Each triangle contributes its solid angle (Van Oosterom & Strackee 1983):
// tan(Omega/2) = a.(b x c) / (|a||b||c| + (a.b)|c| + (a.c)|b| + (b.c)|a|).
double windingNumber(const Impl& impl, const Eigen::Vector3d& q) {
  double solid_angle = 0.0;
  for (const auto& tri : impl.mesh.triangles) {
    const Eigen::Vector3d a = impl.mesh.vertices[tri[0]] - q;
    const Eigen::Vector3d b = impl.mesh.vertices[tri[1]] - q;
    const Eigen::Vector3d c = impl.mesh.vertices[tri[2]] - q;
    const double la = a.norm();
    const double lb = b.norm();
    const double lc = c.norm();
    const double numerator = a.dot(b.cross(c));
    const double denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    solid_angle += 2.0 * std::atan2(numerator, denominator);
  }
  return solid_angle / (4.0 * std::numbers::pi);
}

// Precondition: the surfaces do not meet, so each component of `inner` is wholly inside or
// wholly outside `outer`.
bool someComponentInside(const Impl& inner, const Eigen::Isometry3d& X_WI, const Impl& outer,
                         const Eigen::Isometry3d& X_WO) {
  if (!outer.closed) return false;
  const Eigen::Isometry3d X_OI = X_WO.inverse() * X_WI;
  for (const Eigen::Vector3d& p_I : inner.component_points) {
    const Eigen::Vector3d p_O = X_OI * p_I;
    if (!outer.bounds.contains(p_O)) continue;
    if (std::abs(windingNumber(outer, p_O)) > 0.5) return true;
  }
  return false;
}

struct Interval {
  double min = std::numeric_limits<double>::infinity();
  double max = -std::numeric_limits<double>::infinity();
  const Eigen::Vector3d* argmin = nullptr;  ///< vertex in M
  const Eigen::Vector3d* argmax = nullptr;
};

// The placed mesh projected onto the world direction n_W.
Interval project(const Impl& impl, const Eigen::Isometry3d& X_WM, const Eigen::Vector3d& n_W) {
  const Eigen::Vector3d n_M = X_WM.linear().transpose() * n_W;
  const double base = n_W.dot(X_WM.translation());
  Interval out;
  for (const Eigen::Vector3d& v : impl.unique_vertices) {
    const double s = n_M.dot(v);
    if (s < out.min) {
      out.min = s;
      out.argmin = &v;
    }
    if (s > out.max) {
      out.max = s;
      out.argmax = &v;
    }
  }
  out.min += base;
  out.max += base;
  return out;
}

void addDirection(std::vector<Eigen::Vector3d>& directions, const Eigen::Vector3d& n) {
  const double norm = n.norm();
  if (!(norm > 0.0)) return;
  const Eigen::Vector3d unit = n / norm;
  for (const Eigen::Vector3d& d : directions) {
    if (std::abs(d.dot(unit)) > 1.0 - 1e-12) return;  // the overlap covers +n and -n
  }
  directions.push_back(unit);
}

// Upper bound on the penetration depth: see MeshDistanceResult::penetration_depth.
void estimatePenetration(const Impl& a, const Eigen::Isometry3d& X_WA, const Impl& b,
                         const Eigen::Isometry3d& X_WB,
                         const std::vector<std::pair<std::intptr_t, std::intptr_t>>& triangle_pairs,
                         MeshDistanceResult& out) {
  std::vector<Eigen::Vector3d> directions;
  for (const auto& [ta, tb] : triangle_pairs) {
    if (ta >= 0) addDirection(directions, X_WA.linear() * a.normals[ta]);
    if (tb >= 0) addDirection(directions, X_WB.linear() * b.normals[tb]);
  }
  for (int k = 0; k < 3; ++k) {
    addDirection(directions, X_WA.linear().col(k));
    addDirection(directions, X_WB.linear().col(k));
  }
  double best = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& n : directions) {
    const Interval ia = project(a, X_WA, n);
    const Interval ib = project(b, X_WB, n);
    const double along_plus = ia.max - ib.min;   // move B by this along +n
    const double along_minus = ib.max - ia.min;  // ... or by this along -n
    if (along_plus < best) {
      best = along_plus;
      out.n_W = n;
      out.p_WA = X_WA * *ia.argmax;
      out.p_WB = X_WB * *ib.argmin;
    }
    if (along_minus < best) {
      best = along_minus;
      out.n_W = -n;
      out.p_WA = X_WA * *ia.argmin;
      out.p_WB = X_WB * *ib.argmax;
    }
  }
  out.penetration_depth = std::max(best, 0.0);
}

struct FclDistance {
  double distance;
  bool found;  ///< false: nothing closer than the seeded bound
  Eigen::Vector3d p_WA, p_WB;
  std::intptr_t triangle_a, triangle_b;  ///< FCL primitive ids, -1 when not found
};

FclDistance fclDistance(const Impl& a, const Eigen::Isometry3d& X_WA, const Impl& b,
                        const Eigen::Isometry3d& X_WB, double bound) {
  fcl::DistanceRequestd request;
  request.enable_nearest_points = true;
  fcl::DistanceResultd result;
  // FCL prunes every bounding-volume pair not closer than the current minimum, so seeding it
  // with the bound is the early out (abs_err/rel_err are ignored for mesh-mesh in FCL 0.7).
  if (std::isfinite(bound)) result.min_distance = bound;
  fcl::distance(&a.bvh, X_WA, &b.bvh, X_WB, request, result);
  if (!std::isfinite(result.min_distance) || result.min_distance < 0.0) {
    throw std::runtime_error("meshDistance('" + a.name + "', '" + b.name +
                             "'): FCL returned the invalid distance " +
                             std::to_string(result.min_distance));
  }
  const bool found = result.o1 == &a.bvh && result.o2 == &b.bvh;
  return {result.min_distance,      found,
          result.nearest_points[0], result.nearest_points[1],
          found ? result.b1 : -1,   found ? result.b2 : -1};
}

void requireOptions(const DistanceOptions& options) {
  if (!(options.distance_bound > 0.0)) {
    throw std::invalid_argument("meshDistance: options.distance_bound must be > 0, got " +
                                std::to_string(options.distance_bound));
  }
  if (options.max_contacts < 1) {
    throw std::invalid_argument("meshDistance: options.max_contacts must be >= 1, got 0");
  }
}

}  // namespace

MeshBvh::MeshBvh(const TriangleMesh& mesh, std::string_view name) {
  auto impl = std::make_unique<Impl>();
  impl->name = std::string(name);
  impl->mesh = mesh;
  validateMesh(impl->mesh, name, MeshLimits{});
  analyzeTopology(*impl, mesh.triangles);

  const TriangleMesh& kept = impl->mesh;
  std::vector<fcl::Triangle> triangles;
  triangles.reserve(kept.triangles.size());
  impl->normals.reserve(kept.triangles.size());
  for (const auto& tri : kept.triangles) {
    triangles.emplace_back(tri[0], tri[1], tri[2]);
    const Eigen::Vector3d& p0 = kept.vertices[tri[0]];
    impl->normals.push_back(
        (kept.vertices[tri[1]] - p0).cross(kept.vertices[tri[2]] - p0).normalized());
  }
  impl->bounds = bounds(kept);
  fcl::BVHModel<fcl::OBBRSSd>& bvh = impl->bvh;
  if (bvh.beginModel(static_cast<int>(triangles.size()), static_cast<int>(kept.vertices.size())) !=
          fcl::BVH_OK ||
      bvh.addSubModel(kept.vertices, triangles) != fcl::BVH_OK || bvh.endModel() != fcl::BVH_OK) {
    throw std::runtime_error("mesh '" + impl->name + "': FCL could not build its BVH");
  }
  bvh.computeLocalAABB();
  impl_ = std::move(impl);
}

MeshBvh::~MeshBvh() = default;
MeshBvh::MeshBvh(MeshBvh&&) noexcept = default;
MeshBvh& MeshBvh::operator=(MeshBvh&&) noexcept = default;

const std::string& MeshBvh::name() const {
  return MeshBvhAccess::impl(*this).name;
}
std::size_t MeshBvh::triangleCount() const {
  return MeshBvhAccess::impl(*this).mesh.triangleCount();
}
const Eigen::AlignedBox3d& MeshBvh::localBounds() const {
  return MeshBvhAccess::impl(*this).bounds;
}
bool MeshBvh::isClosed() const {
  return MeshBvhAccess::impl(*this).closed;
}
std::size_t MeshBvh::componentCount() const {
  return MeshBvhAccess::impl(*this).component_points.size();
}

MeshDistanceResult meshDistance(const MeshBvh& mesh_a, const Eigen::Isometry3d& X_WA,
                                const MeshBvh& mesh_b, const Eigen::Isometry3d& X_WB,
                                const DistanceOptions& options) {
  const Impl& a = MeshBvhAccess::impl(mesh_a);
  const Impl& b = MeshBvhAccess::impl(mesh_b);
  requireRigid(X_WA, "meshDistance", "X_WA");
  requireRigid(X_WB, "meshDistance", "X_WB");
  requireOptions(options);

  MeshDistanceResult out;
  FclDistance nearest = fclDistance(a, X_WA, b, X_WB, options.distance_bound);
  std::vector<std::pair<std::intptr_t, std::intptr_t>> triangle_pairs;

  if (nearest.found && nearest.distance == 0.0) {
    fcl::CollisionRequestd request;
    request.enable_contact = true;
    request.num_max_contacts = options.max_contacts;
    fcl::CollisionResultd contacts;
    fcl::collide(&a.bvh, X_WA, &b.bvh, X_WB, request, contacts);
    out.in_collision = true;
    out.kind = CollisionKind::kSurfacesIntersect;
    for (std::size_t i = 0; i < contacts.numContacts(); ++i) {
      const fcl::Contactd& contact = contacts.getContact(i);
      triangle_pairs.emplace_back(contact.b1, contact.b2);
    }
    // The nearest triangles too: they are the only candidates when FCL finds distance exactly 0
    // but no contact (touching within rounding), which is still a collision (fail closed).
    triangle_pairs.emplace_back(nearest.triangle_a, nearest.triangle_b);
  } else {
    if (nearest.found) {
      out.distance = nearest.distance;
      out.p_WA = nearest.p_WA;
      out.p_WB = nearest.p_WB;
    } else {
      out.distance = options.distance_bound;
      out.beyond_bound = true;
    }
    if (options.detect_containment &&
        (someComponentInside(a, X_WA, b, X_WB) || someComponentInside(b, X_WB, a, X_WA))) {
      if (!nearest.found) {
        nearest = fclDistance(a, X_WA, b, X_WB, std::numeric_limits<double>::infinity());
      }
      out.in_collision = true;
      out.kind = CollisionKind::kContainment;
      out.beyond_bound = false;
      triangle_pairs.emplace_back(nearest.triangle_a, nearest.triangle_b);
    }
  }

  if (out.in_collision) {
    out.distance = 0.0;
    estimatePenetration(a, X_WA, b, X_WB, triangle_pairs, out);
  }
  return out;
}

MeshDistanceResult sphereMeshDistance(const Eigen::Vector3d& p_WC, double radius,
                                      const MeshBvh& mesh, const Eigen::Isometry3d& X_WM,
                                      const DistanceOptions& options) {
  const Impl& m = MeshBvhAccess::impl(mesh);
  requireRigid(X_WM, "sphereMeshDistance", "X_WM");
  requireOptions(options);
  if (!p_WC.allFinite()) throw std::invalid_argument("sphereMeshDistance: p_WC is not finite");
  if (!(radius > 0.0) || !std::isfinite(radius)) {
    throw std::invalid_argument("sphereMeshDistance: radius must be positive and finite, got " +
                                std::to_string(radius));
  }
  // The centre's distance to the surface (a ball of radius 0 is FCL's point), bounded by
  // bound + radius: the ball is `radius` closer than its centre.
  const fcl::Sphered point(1e-12);
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  X_WC.translation() = p_WC;
  fcl::DistanceRequestd request;
  request.enable_nearest_points = true;
  fcl::DistanceResultd result;
  const double bound = options.distance_bound + radius;
  if (std::isfinite(bound)) result.min_distance = bound;
  fcl::distance(&m.bvh, X_WM, &point, X_WC, request, result);
  if (!std::isfinite(result.min_distance)) {
    throw std::runtime_error("sphereMeshDistance('" + m.name + "'): FCL returned the invalid " +
                             "distance " + std::to_string(result.min_distance));
  }
  const bool found = result.o1 == &m.bvh;
  const double centre_distance = std::max(result.min_distance, 0.0);
  const bool inside = options.detect_containment && m.closed &&
                      m.bounds.contains(X_WM.inverse() * p_WC) &&
                      std::abs(windingNumber(m, X_WM.inverse() * p_WC)) > 0.5;
  MeshDistanceResult out;
  if (found) out.p_WB = result.nearest_points[0];
  if (inside || (found && centre_distance <= radius)) {
    out.in_collision = true;
    out.kind = inside ? CollisionKind::kContainment : CollisionKind::kSurfacesIntersect;
    out.distance = 0.0;
    out.penetration_depth = inside ? radius + centre_distance : radius - centre_distance;
    if (found && centre_distance > 0.0) {
      out.n_W = (inside ? -1.0 : 1.0) * (out.p_WB - p_WC) / centre_distance;
    }
    out.p_WA = found ? Eigen::Vector3d(p_WC + radius * out.n_W) : p_WC;
    return out;
  }
  if (!found) {
    out.distance = options.distance_bound;
    out.beyond_bound = true;
    return out;
  }
  out.distance = centre_distance - radius;
  out.p_WA = p_WC + radius * (out.p_WB - p_WC) / centre_distance;
  return out;
}

PlaneDistanceResult planeDistance(const MeshBvh& mesh_a, const Eigen::Isometry3d& X_WA,
                                  const Plane& plane) {
  const Impl& a = MeshBvhAccess::impl(mesh_a);
  requireRigid(X_WA, "planeDistance", "X_WA");
  if (!plane.normal.allFinite() || std::abs(plane.normal.norm() - 1.0) > 1e-9) {
    throw std::invalid_argument("planeDistance: plane.normal must be a finite unit vector");
  }
  if (!std::isfinite(plane.offset)) {
    throw std::invalid_argument("planeDistance: plane.offset is not finite");
  }
  // n_W . (R v + t) - offset = (R^T n_W) . v + (n_W . t - offset): no vertex is transformed.
  const Eigen::Vector3d n_A = X_WA.linear().transpose() * plane.normal;
  double lowest = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d* lowest_vertex = &a.unique_vertices.front();
  for (const Eigen::Vector3d& v : a.unique_vertices) {
    const double height = n_A.dot(v);
    if (height < lowest) {
      lowest = height;
      lowest_vertex = &v;
    }
  }
  PlaneDistanceResult out;
  out.signed_distance = lowest + plane.normal.dot(X_WA.translation()) - plane.offset;
  out.p_WA = X_WA * *lowest_vertex;
  out.p_WP = out.p_WA - out.signed_distance * plane.normal;
  return out;
}

}  // namespace cast::geometry
