#pragma once
// The grouped hinge rows of the collision costs (collision_costs.hpp): a row's residual is
// sqrt(sum h^2) over its hinges, its Jacobian row sum(h grad h) / e.

#include "cast/graph/factor.hpp"

#include <Eigen/Core>

#include <cmath>

namespace cast::costs::internal {

// Finishes a grouped residual: e = sqrt(sum h^2), J row = sum(h grad h) / e (J's row holds
// sum(h grad h) on entry; 0 when the row is inactive).
inline void finishRow(Eigen::Ref<Eigen::VectorXd> e, graph::BlockRef* J, Eigen::Index row,
                      double sum_squares) {
  const double value = std::sqrt(sum_squares);
  e[row] = value;
  if (J != nullptr) {
    if (value > 0.0) {
      J->row(row) /= value;
    } else {
      J->row(row).setZero();
    }
  }
}

}  // namespace cast::costs::internal
