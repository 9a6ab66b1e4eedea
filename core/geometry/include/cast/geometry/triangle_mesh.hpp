#pragma once
// The one triangle-mesh type of CAST, its validation and the typed error every mesh problem
// raises. Coordinates in metres after import (importers apply the unit scale).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace cast::geometry {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> triangles;  ///< vertex indices, counter-clockwise = outward

  std::size_t triangleCount() const { return triangles.size(); }
  bool empty() const { return triangles.empty(); }
};

/// Every way a mesh is rejected. The message names the object ("mesh 'column_left': ...").
class MeshError : public std::runtime_error {
 public:
  enum class Kind {
    kEmpty,              ///< no triangles (after dropping degenerate ones)
    kNonFinite,          ///< a NaN or infinite coordinate
    kIndexOutOfRange,    ///< a face refers to a vertex that does not exist
    kTooLarge,           ///< more triangles (or bytes) than the configured cap
    kUnknownFormat,      ///< a format name CAST does not import
    kParseFailed,        ///< the bytes are not a valid file of the given format
    kExternalReference,  ///< the file refers to a second file (OBJ mtllib, glTF uri)
    kInvalidStructure,   ///< malformed COMPAS data, a face with < 3 vertices, bad box size, ...
    kOutOfBounds,        ///< a vertex beyond kWorldBound_m
  };

  MeshError(Kind kind, std::string object, const std::string& message);

  Kind kind() const { return kind_; }
  const std::string& object() const { return object_; }

 private:
  Kind kind_;
  std::string object_;
};

/// How far from the origin (m, per coordinate) a vertex may lie, in its own frame and placed in
/// the cell. Distances between meshes lose precision with the size of their coordinates (FCL fits
/// its bounding volumes to the vertices' covariance, about coordinate^2; the exact distances work
/// with products of edge lengths): within 1 km they stay well below 0.1 mm, while an object 1e12 m
/// long went unseen by the field and the certificate. A cell is tens of metres; nothing in it needs
/// more.
inline constexpr double kWorldBound_m = 1000.0;

struct MeshLimits {
  std::size_t max_triangles = 2'000'000;
};

/// What validateMesh changed.
struct MeshCleanup {
  std::size_t degenerate_dropped = 0;  ///< zero-area triangles (repeated or collinear vertices)
};

/// Checks a freshly imported mesh: every coordinate finite and within kWorldBound_m, every index
/// in range, the triangle cap; drops degenerate triangles. @throws MeshError naming `object`.
MeshCleanup validateMesh(TriangleMesh& mesh, std::string_view object, const MeshLimits& limits);

/// Every vertex within kWorldBound_m of the origin (e.g. after placing a mesh by its frame).
/// @throws MeshError (kOutOfBounds) naming `object` and the vertex.
void checkWithinWorld(const TriangleMesh& mesh, std::string_view object);

/// The mesh with every vertex mapped through X (e.g. an object's frame, a scale).
TriangleMesh transformed(const TriangleMesh& mesh, const Eigen::Isometry3d& X);

/// The mesh with every coordinate multiplied by `scale` (units: mm -> m is 0.001).
TriangleMesh scaled(const TriangleMesh& mesh, double scale);

/// Axis-aligned bounds of the vertices (empty box for an empty mesh).
Eigen::AlignedBox3d bounds(const TriangleMesh& mesh);

/// Total surface area.
double surfaceArea(const TriangleMesh& mesh);

/// An axis-aligned box mesh centred at the origin (12 outward triangles).
TriangleMesh boxMesh(const Eigen::Vector3d& size);

/// A cylinder about z centred at the origin as a prism of `sides` (>= 3) faces whose side faces
/// touch the cylinder (apothem = radius) and whose caps are its caps: the mesh contains the
/// cylinder and lies at most radius (1 / cos(pi / sides) - 1) outside it.
TriangleMesh cylinderMesh(double radius, double length, int sides = 32);

/// A sphere centred at the origin as a subdivided icosahedron (`subdivisions` >= 0) scaled so that
/// every face plane is at least `radius` from the centre: the mesh contains the sphere.
TriangleMesh sphereMesh(double radius, int subdivisions = 2);

}  // namespace cast::geometry
