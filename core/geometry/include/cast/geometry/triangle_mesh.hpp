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
  };

  MeshError(Kind kind, std::string object, const std::string& message);

  Kind kind() const { return kind_; }
  const std::string& object() const { return object_; }

 private:
  Kind kind_;
  std::string object_;
};

struct MeshLimits {
  std::size_t max_triangles = 2'000'000;
};

/// What validateMesh changed.
struct MeshCleanup {
  std::size_t degenerate_dropped = 0;  ///< zero-area triangles (repeated or collinear vertices)
};

/// Checks a freshly imported mesh: every coordinate finite, every index in range, the triangle
/// cap; drops degenerate triangles. @throws MeshError naming `object`.
MeshCleanup validateMesh(TriangleMesh& mesh, std::string_view object, const MeshLimits& limits);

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

}  // namespace cast::geometry
