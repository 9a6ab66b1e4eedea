#pragma once
// The binary forms the store keeps (little-endian, versioned by a magic word; meshes and cached
// fields are named by common::sha256Hex of them):
//  - a mesh: "CASTMSH1", vertex count, triangle count (u64), vertices (3 f64 each), triangles
//    (3 i32 each);
//  - a timed trajectory: "CASTTRJ1", sample count, dof (u64), duration, velocity and acceleration
//    usage (f64), then per sample t, q, qd, qdd (f64);
//  - a configuration: "CASTVEC1", its size (u64), its values (f64);
//  - a whole plan result (planning::PlanResult, what another server planned for an assembly's
//    maneuver): "CASTPLN1", then its fields in declaration order (strings and lists as a u64
//    count then their items, the trajectory as its own blob, the sigmas by term name).
// Decoding checks sizes and index ranges, so a damaged row is an error, never a wrong mesh.

#include "cast/geometry/triangle_mesh.hpp"
#include "cast/planning/pipeline.hpp"
#include "cast/planning/time_parameterization.hpp"

#include <stdexcept>
#include <string>
#include <string_view>

namespace cast::server {

/// A blob that does not decode.
class BlobError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

std::string encodeMesh(const geometry::TriangleMesh& mesh);
/// @throws BlobError for a wrong magic word, a size that does not match, or an index out of range.
geometry::TriangleMesh decodeMesh(std::string_view blob);

std::string encodeTrajectory(const planning::TimedTrajectory& trajectory);
/// @throws BlobError as decodeMesh.
planning::TimedTrajectory decodeTrajectory(std::string_view blob);

std::string encodeVector(const Eigen::VectorXd& q);
/// @throws BlobError as decodeMesh.
Eigen::VectorXd decodeVector(std::string_view blob);

/// Bit for bit: decodePlanResult(encodePlanResult(r)) has r's every value.
std::string encodePlanResult(const planning::PlanResult& result);
/// @throws BlobError as decodeMesh, also for an unknown status or cost term.
planning::PlanResult decodePlanResult(std::string_view blob);

}  // namespace cast::server
