#pragma once
// Nearest-triangle and winding-number queries on one triangle mesh: an axis-aligned bounding
// volume hierarchy over its triangles (median split, 4 triangles per leaf), immutable after
// construction and safe to query from many threads.
//
// Point-triangle distance is exact (closest point by Voronoi regions, Ericson, "Real-Time
// Collision Detection", 5.1.5). The generalized winding number (Jacobson et al. 2013) is the
// sum of the triangles' signed solid angles over 4 pi (Van Oosterom & Strackee 1983): ~1 inside a
// closed outward mesh, ~0 outside, and still a usable inside test (>= 0.5) for slightly open
// meshes.

#include "cast/geometry/triangle_mesh.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <vector>

namespace cast::geometry {

/// The closest point on triangle (a, b, c) to p.
Eigen::Vector3d closestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c);

/// Signed solid angle of triangle (a, b, c) seen from p (positive when counter-clockwise as
/// seen from p, i.e. p behind an outward face), in steradians.
double solidAngle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                  const Eigen::Vector3d& c);

class TriangleTree {
 public:
  /// @pre mesh passed validateMesh (finite, indices in range, not empty).
  explicit TriangleTree(TriangleMesh mesh);

  const TriangleMesh& mesh() const { return mesh_; }
  const Eigen::AlignedBox3d& bounds() const { return nodes_.front().box; }

  /// Exact distance from p to the nearest triangle if it is below `bound`, else `bound`.
  double distance(const Eigen::Vector3d& p, double bound) const;

  /// Generalized winding number of the mesh at p: exact solid angles for triangles near p,
  /// the first-order (dipole) expansion for tree nodes farther than 2 node radii (Barill et al.
  /// 2018, "Fast winding numbers"); error well below the 1/2 threshold away from the surface.
  double windingNumber(const Eigen::Vector3d& p) const;

 private:
  struct Node {
    Eigen::AlignedBox3d box;
    Eigen::Vector3d area_normal = Eigen::Vector3d::Zero();  ///< sum of triangle area vectors
    Eigen::Vector3d center = Eigen::Vector3d::Zero();       ///< area-weighted centroid
    double radius = 0.0;                                    ///< of the vertices about center
    int first = 0;  ///< leaf: first index into order_; inner: left child (right = left + 1)
    int count = 0;  ///< leaf: triangle count; inner: 0
  };
  void buildNode(int index, int first, int count, std::vector<Eigen::Vector3d>& centroids);

  TriangleMesh mesh_;
  std::vector<Node> nodes_;
  std::vector<int> order_;  // triangle indices, leaves reference contiguous ranges
};

}  // namespace cast::geometry
