#pragma once
// A half-space obstacle, the one plane type of the geometry module (distance field, exact
// distances).

#include <Eigen/Core>

namespace cast::geometry {

/// The solid half-space {x : normal . x < offset}; the signed distance of a point x is
/// normal . x - offset (positive in free space).
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit, pointing into free space
  double offset = 0.0;

  /// The floor z = 0, solid below.
  static Plane floor() { return {}; }
};

}  // namespace cast::geometry
