#pragma once
// Poses as JSON, in the shapes COMPAS users know: a Frame {"point", "xaxis", "yaxis"} (the
// data of compas.geometry/Frame) and a 4 x 4 row-major homogeneous matrix. Metres.

#include <Eigen/Geometry>
#include <nlohmann/json_fwd.hpp>

namespace cast::api {

/// {"point": [x,y,z], "xaxis": [..], "yaxis": [..]} of pose X (axes are unit columns of R).
nlohmann::json frameJson(const Eigen::Isometry3d& X);

/// [[r00, r01, r02, px], ..., [0, 0, 0, 1]].
nlohmann::json matrixJson(const Eigen::Isometry3d& X);

}  // namespace cast::api
