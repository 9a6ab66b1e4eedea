#include "cast/api/frame_json.hpp"

#include <nlohmann/json.hpp>

namespace cast::api {
namespace {

nlohmann::json vectorJson(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

}  // namespace

nlohmann::json frameJson(const Eigen::Isometry3d& X) {
  return {{"point", vectorJson(X.translation())},
          {"xaxis", vectorJson(X.linear().col(0))},
          {"yaxis", vectorJson(X.linear().col(1))}};
}

nlohmann::json matrixJson(const Eigen::Isometry3d& X) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    rows.push_back({X(r, 0), X(r, 1), X(r, 2), X(r, 3)});
  }
  return rows;
}

}  // namespace cast::api
