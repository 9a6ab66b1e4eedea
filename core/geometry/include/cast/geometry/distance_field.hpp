#pragma once
// The signed distance field (SDF) of one workspace: placed obstacle meshes sampled on a regular
// grid, queried with trilinear interpolation and its analytic gradient, combined with analytic
// planes (the floor z = 0, optional walls). The planner's obstacle cost reads it (GPMP2's
// "signed distance field" obstacle factor).
//
// Node values. Each node holds the exact Euclidean distance from the node to the nearest
// obstacle triangle (closest point on the triangle, not a voxel centre), signed negative inside
// an obstacle, truncated to [-max_distance_m, +max_distance_m]: beyond the truncation the true
// distance is at least max_distance_m, so the clamped value never overstates clearance. The
// union of objects is the minimum of their signed distances.
//
// Inside/outside. A node is inside an object when the object's generalized winding number there
// is >= 1/2 (robust for closed meshes and for slightly open ones with small holes). The winding
// number is evaluated exactly at nodes within 1.5 cells of the surface; every other node takes
// the sign of a neighbour by flood fill, which is exact because a node farther than 1.5 cells
// from the surface cannot be separated from its neighbours (one cell away) by it, and those
// neighbours are at least half a cell from the surface, where the winding number is unambiguous.
//
// Queries. Inside the grid: trilinear interpolation of the 8 surrounding nodes; because the
// distance is 1-Lipschitz the interpolated value can overstate the true (truncated) distance by
// at most interpolationBound() = sqrt(3)/2 * cell_m (a corner is that far from the cell centre),
// so callers that must never see false clearance subtract it (the obstacle cost does). A
// non-finite query point returns -infinity (never free). Outside the grid (conservative, never
// "free" near an obstacle): the distance to the nearest object's axis-aligned bounding box (0
// inside a box), a lower bound of the true distance. Planes are combined by the minimum in both
// cases.
//
// Updates. The grid region is fixed when the field is built (automatic: the objects' bounds
// grown by margin_m, the floor clipping it one cell below z = 0; or given). withObject() updates
// only the nodes within max_distance_m of the new object's bounds and gives exactly (bit for bit)
// what a full build with the same region gives; withoutObject() rebuilds only the removed
// object's neighbourhood from the remaining objects.
//
// Values are immutable once built; every method is const and safe to call from many threads.

#include "cast/geometry/plane.hpp"
#include "cast/geometry/triangle_mesh.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace cast::geometry {

struct FieldOptions {
  double cell_m = 0.02;         ///< node spacing
  double max_distance_m = 0.5;  ///< truncation distance (>= largest sphere radius + clearance)
  double margin_m = 0.5;        ///< automatic region: object bounds grown by this
  std::optional<Eigen::AlignedBox3d> region;  ///< given region (snapped outward to the cells)
  std::vector<Plane> planes = {Plane{}};      ///< default: the floor z = 0
  int threads = 0;  ///< 0: all hardware threads; results do not depend on it
  std::size_t max_nodes = std::size_t{64} << 20;  ///< refuse larger grids
};

/// One obstacle: a validated mesh in world coordinates and its id (unique within a field).
struct FieldObject {
  std::string id;
  TriangleMesh mesh;
};

/// Bad options, a duplicate or unknown object id, a corrupt or mismatched field file.
class FieldError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class DistanceField {
 public:
  /// Builds the field of `objects`. @throws FieldError for bad options (non-positive or
  /// non-finite sizes, more than max_nodes nodes, an empty automatic region), duplicate ids, or an
  /// object that is no valid mesh or reaches beyond kWorldBound_m.
  static DistanceField build(std::vector<FieldObject> objects, const FieldOptions& options);

  /// The region build() gives a field without options.region: the objects' bounds grown by
  /// margin_m, kept one cell above the floor planes. A caller that stores a field's options
  /// stores this region with them, so that the same objects, or more added later, rebuild the
  /// same grid. @throws FieldError for empty bounds or objects below the floor.
  static Eigen::AlignedBox3d automaticRegion(const Eigen::AlignedBox3d& object_bounds,
                                             const FieldOptions& options);

  /// This field plus one object (incremental). @throws FieldError for a duplicate id or an object
  /// build() would refuse.
  DistanceField withObject(FieldObject object) const;
  /// This field without object `id` (rebuilds its neighbourhood). @throws FieldError if unknown.
  DistanceField withoutObject(std::string_view id) const;

  /// Signed distance at p (m), and its gradient d distance / d p when `gradient` is given.
  double distance(const Eigen::Vector3d& p, Eigen::Vector3d* gradient = nullptr) const;
  /// How far an interpolated value can exceed the true distance: sqrt(3)/2 * cell_m.
  double interpolationBound() const { return 0.8660254037844386 * options_.cell_m; }
  /// A radius around p within which distance(x) (the field's value, not the true distance) is
  /// at least `level`: 0 when distance(p) is not above it. Inside the grid the interpolation is
  /// within interpolationBound() of the 1-Lipschitz true distance on both sides and itself
  /// sqrt(3)-Lipschitz; outside it boxes and planes are 1-Lipschitz. A ball that reaches across
  /// the grid's edge is bounded on the far side too: entering the grid, by the true distance it
  /// bounds from below (less the interpolation bound); leaving it, by the boxes and planes
  /// evaluated at p. Conservative by design, from one query at p.
  double freeRadius(const Eigen::Vector3d& p, double level) const;

  /// Grid geometry: node (i, j, k) sits at origin() + cellSize() * (i, j, k).
  const Eigen::Vector3i& dims() const { return dims_; }
  double cellSize() const { return options_.cell_m; }
  const Eigen::Vector3d& origin() const { return origin_; }
  std::size_t nodeCount() const { return values_.size(); }
  /// Node values, x fastest: index i + nx (j + ny k).
  std::span<const float> nodes() const { return values_; }
  float node(int i, int j, int k) const { return values_[index(i, j, k)]; }
  Eigen::AlignedBox3d gridBox() const;
  const FieldOptions& options() const { return options_; }
  std::vector<std::string> objectIds() const;
  /// The id of the object that holds p (its winding number, as the inside masks; *inside set),
  /// else of the object whose surface is nearest p (exact, over its triangles), or "floor"
  /// ("plane" for another plane) when a plane is nearer, or empty without objects and planes:
  /// names the obstacle behind a distance in messages (not meant for hot loops).
  std::string nearestObject(const Eigen::Vector3d& p, bool* inside = nullptr) const;

  /// Hash of everything the node values depend on (options, region, objects by id); the key of
  /// the on-disk cache. Order of objects does not matter.
  std::uint64_t contentHash() const { return hash_; }

  /// Writes the field (nodes and per-object inside masks) atomically (temp file + rename).
  /// @throws FieldError when the file cannot be written.
  void save(const std::filesystem::path& file) const;
  /// Reads a field saved for exactly these objects and options.
  /// @throws FieldError if the file is missing, corrupt, or was saved for other content.
  static DistanceField load(const std::filesystem::path& file, std::vector<FieldObject> objects,
                            const FieldOptions& options);

  struct ObjectRecord;  // an object with its search tree and inside mask (defined in the .cpp)

 private:
  DistanceField() = default;
  /// The value outside the grid at p (anywhere): the least of the objects' bounding-box
  /// distances and the planes, max_distance_m when there are neither.
  double outsideDistance(const Eigen::Vector3d& p, Eigen::Vector3d* gradient = nullptr) const;
  /// Checks options and ids, resolves the region, allocates the grid at +max_distance_m.
  static DistanceField emptyGrid(const std::vector<FieldObject>& objects,
                                 const FieldOptions& options);
  std::size_t index(int i, int j, int k) const {
    return static_cast<std::size_t>(i) +
           static_cast<std::size_t>(dims_.x()) *
               (static_cast<std::size_t>(j) + static_cast<std::size_t>(dims_.y()) * k);
  }
  void updateHash();

  FieldOptions options_;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  Eigen::Vector3i dims_ = Eigen::Vector3i::Zero();
  std::vector<float> values_;
  std::vector<std::shared_ptr<const ObjectRecord>> objects_;
  std::uint64_t hash_ = 0;

  friend class FieldBuilder;
};

}  // namespace cast::geometry
