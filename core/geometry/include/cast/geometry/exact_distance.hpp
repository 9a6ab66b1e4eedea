#pragma once
// Exact distances between placed triangle meshes (FCL 0.7, OBBRSS bounding-volume trees) and
// between a placed mesh and a plane. This is the primitive the trajectory certifier uses to
// check robot links, tools and carried objects against scene meshes and against each other on
// the real meshes (ARCHITECTURE.md: "certify against meshes, not spheres").
//
// What FCL 0.7 gives for mesh-mesh, found by experiment with small FCL programs and by reading
// its headers (tests/geometry/test_exact_distance.cpp pins the consequences through this API):
//  - fcl::distance is the minimum distance between the two triangle *surfaces*, never negative:
//    overlapping meshes give exactly 0, also with DistanceRequest::enable_signed_distance (FCL's
//    signed fallback only triggers on a negative value, which triangle distances never are).
//  - Neither fcl::distance nor fcl::collide sees containment: a box inside a bigger box has a
//    positive surface distance and no contacts. We detect it ourselves (winding number, below).
//  - fcl::collide with contacts reports touching triangles as intersecting (touching boxes are
//    "in collision"). Its per-contact penetration_depth is a triangle-pair quantity, not a depth
//    of the solids: two unit boxes overlapping by 0.1 along x report contacts of depth 1.0. Its
//    contact positions are vertices of one triangle lying behind the other triangle's plane, not
//    points of the intersection (often outside the other mesh). We return neither; see
//    MeshDistanceResult::penetration_depth for the estimate we return instead.
//  - Nearest points come back in the world frame (FCL computes them in A's frame and maps them).
//    When the surfaces intersect they are not meaningful (two different points at distance 0).
//  - DistanceRequest::abs_err / rel_err are ignored for mesh-mesh (the traversal node copies them
//    from a default request). A real early out is seeding the result with an upper bound, which
//    prunes every bounding-volume pair farther than it: DistanceOptions::distance_bound.
//
// Thread safety: MeshBvh is immutable after construction and holds no caches; any number of
// threads may query the same MeshBvh objects concurrently (FCL's oriented OBBRSS traversal reads
// the models through const pointers and keeps all traversal state on the caller's stack). Share
// one as std::shared_ptr<const MeshBvh>.

#include "cast/geometry/plane.hpp"
#include "cast/geometry/triangle_mesh.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <limits>
#include <memory>
#include <string>
#include <string_view>

namespace cast::geometry {

/// A triangle mesh prepared for exact distance queries: FCL's BVHModel<OBBRSSd> over the mesh in
/// its own frame (call it M), plus what the queries need besides FCL (unique vertices for
/// support functions, triangle normals, one vertex per connected component, whether the mesh is
/// closed). Built once; move-only because the tree is expensive to copy.
class MeshBvh {
 public:
  /// Validates a copy of `mesh` (validateMesh: finite, indices in range, degenerate triangles
  /// dropped) and builds the tree. Coordinates in metres in frame M.
  /// @throws MeshError naming `name` (kEmpty, kNonFinite, kIndexOutOfRange, ...).
  MeshBvh(const TriangleMesh& mesh, std::string_view name);
  ~MeshBvh();
  MeshBvh(MeshBvh&&) noexcept;
  MeshBvh& operator=(MeshBvh&&) noexcept;
  MeshBvh(const MeshBvh&) = delete;
  MeshBvh& operator=(const MeshBvh&) = delete;

  /// The accessors and queries @throw std::logic_error on a moved-from MeshBvh.
  const std::string& name() const;
  std::size_t triangleCount() const;
  /// Axis-aligned bounds in M.
  const Eigen::AlignedBox3d& localBounds() const;
  /// Closed = after welding vertices with identical coordinates, every edge a->b is matched by
  /// as many b->a (a watertight, consistently oriented surface; non-manifold edges allowed).
  /// Only a closed mesh encloses a volume, so only a closed mesh can contain another.
  bool isClosed() const;
  /// Connected components (triangles sharing a welded vertex).
  std::size_t componentCount() const;

  struct Impl;  ///< FCL lives here, out of this header.

 private:
  friend struct MeshBvhAccess;  // the query functions, in exact_distance.cpp
  std::unique_ptr<const Impl> impl_;
};

struct DistanceOptions {
  /// Early out: when the meshes are at least this far apart, stop and report
  /// `beyond_bound = true` with `distance = distance_bound` (a lower bound) instead of the exact
  /// value. Infinity (the default) always computes the exact distance. Measured on two
  /// 500-triangle spheres 1.03 m apart: exact 100 us; bound 0.9 m: 10 us; bound 0.5 m: 0.24 us.
  /// Must be > 0.
  double distance_bound = std::numeric_limits<double>::infinity();
  /// Test whether one mesh lies inside the other when the surfaces do not meet (needs the outer
  /// mesh closed). Costs an AABB test per component, and a winding number (linear in the outer
  /// mesh's triangles) only for a component inside the other mesh's bounds.
  bool detect_containment = true;
  /// Contacts fcl::collide collects when the surfaces intersect; each contributes candidate
  /// directions to the penetration estimate (more: tighter estimate, slower). Must be >= 1.
  std::size_t max_contacts = 64;
};

enum class CollisionKind {
  kNone,               ///< the meshes are apart
  kSurfacesIntersect,  ///< the surfaces intersect or touch (fcl::collide reported contacts)
  kContainment,        ///< the surfaces are apart but one mesh is inside the other (closed) one
};

struct MeshDistanceResult {
  /// Metres, >= 0. Separated: the exact minimum distance between the two surfaces. In collision:
  /// 0. beyond_bound: equal to DistanceOptions::distance_bound, a lower bound.
  double distance = std::numeric_limits<double>::infinity();
  bool beyond_bound = false;
  bool in_collision = false;
  CollisionKind kind = CollisionKind::kNone;
  /// In collision: an UPPER bound on the translational penetration depth (the shortest
  /// translation that separates the solids), not FCL's per-contact value (see the file comment).
  /// It is the smallest overlap of the two meshes' projections over candidate directions n: the
  /// normals of the triangles in FCL's contacts (or, for containment, of the nearest triangles)
  /// and the axes of both mesh frames. Moving B by the overlap along n separates the convex
  /// hulls, hence the meshes, so the value is never below the true depth. It is exact when the
  /// true depth is attained along one of those directions, e.g. two convex meshes overlapping
  /// face-first (boxes overlapping along an axis), and can be larger for non-convex meshes.
  /// Touching gives ~0. Not in collision: 0.
  double penetration_depth = 0.0;
  /// In collision: the unit direction n_W along which moving B by penetration_depth separates
  /// the meshes (roughly from A into B). Otherwise zero.
  Eigen::Vector3d n_W = Eigen::Vector3d::Zero();
  /// World frame. Separated: the nearest points on A and on B (|p_WB - p_WA| = distance; not
  /// unique when faces or edges are parallel). In collision: the witnesses of penetration_depth,
  /// a vertex of A farthest along n_W and a vertex of B farthest along -n_W, with
  /// (p_WA - p_WB) . n_W = penetration_depth (points of each mesh, not of the intersection).
  /// beyond_bound: NaN.
  Eigen::Vector3d p_WA = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d p_WB = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());

  /// distance when apart, -penetration_depth in collision.
  double signedDistance() const { return in_collision ? -penetration_depth : distance; }
};

/// Distance between mesh A placed at X_WA and mesh B placed at X_WB (poses of the mesh frames in
/// the world). Symmetric: swapping A and B swaps p_WA/p_WB and negates n_W.
/// @throws std::invalid_argument if a pose is not finite or not rigid (rotation part not
///   orthonormal with determinant +1, tolerance 1e-9), or the options are out of range; the
///   message names the argument ("meshDistance: X_WB is not finite").
/// @throws std::logic_error if a MeshBvh was moved from, std::runtime_error if FCL returns a
///   non-finite distance (never reported as "free").
MeshDistanceResult meshDistance(const MeshBvh& a, const Eigen::Isometry3d& X_WA, const MeshBvh& b,
                                const Eigen::Isometry3d& X_WB, const DistanceOptions& options = {});

/// Distance between the solid ball of `radius` about p_WC (world) and mesh M placed at X_WM (FCL's
/// sphere against the mesh's tree; a ball whose centre lies inside a closed mesh is in collision
/// too). The result as meshDistance's with A the ball: distance = the centre's distance to the
/// surface less the radius (exact, >= 0), p_WA on the ball, p_WB on the mesh; in collision 0,
/// penetration_depth max(0, radius - distance from the centre to the surface) for a centre
/// outside (radius + that distance inside a closed mesh), n_W from the centre towards the mesh's
/// nearest point. The ball is exact geometry, for bodies that are spheres (a cable envelope).
/// @throws std::invalid_argument for a pose that is not rigid, a non-finite centre, a radius not
///   positive and finite, or options out of range.
MeshDistanceResult sphereMeshDistance(const Eigen::Vector3d& p_WC, double radius,
                                      const MeshBvh& mesh, const Eigen::Isometry3d& X_WM,
                                      const DistanceOptions& options = {});

struct PlaneDistanceResult {
  /// Metres: min over the mesh of normal . p_W - offset; negative when the mesh reaches below the
  /// plane (then minus the depth of its lowest point).
  double signed_distance = std::numeric_limits<double>::infinity();
  Eigen::Vector3d p_WA = Eigen::Vector3d::Zero();  ///< the mesh's lowest point (a vertex), world
  Eigen::Vector3d p_WP = Eigen::Vector3d::Zero();  ///< p_WA projected onto the plane, world

  /// Touching counts as collision, as for meshDistance.
  bool in_collision() const { return signed_distance <= 0.0; }
};

/// Signed distance of mesh A placed at X_WA to a plane, without FCL. Exact: a linear function
/// on a triangle attains its minimum at a vertex, so the minimum over the vertices is the
/// minimum over the surface (and over the solid). Linear in the number of unique vertices.
/// @throws std::invalid_argument if X_WA is not finite or not rigid, or the plane's normal is
///   not finite and unit (tolerance 1e-9) or its offset not finite.
/// @throws std::logic_error if `a` was moved from.
PlaneDistanceResult planeDistance(const MeshBvh& a, const Eigen::Isometry3d& X_WA,
                                  const Plane& plane);

}  // namespace cast::geometry
