#pragma once
// The whole-factor Jacobian check every factor's test uses (GTSAM's
// EXPECT_CORRECT_FACTOR_JACOBIANS in gtsam/nonlinear/factorTesting.h, written for our factors):
// each Jacobian block of a factor at some values against central differences of its error over
// that variable's entries, with the blocks zero-filled as a solver hands them over; and the error
// evaluated with Jacobians equal to the error evaluated without.

#include "support/finite_difference.hpp"

#include "cast/graph/factor.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <sstream>
#include <vector>

namespace cast::testing {

/// Success when every entry of every block is within `tolerance` of its central difference
/// (step `step`) relative to max(1, |numeric entry|); the failure names the block and the worst
/// entry.
inline ::testing::AssertionResult factorJacobiansMatch(const graph::Factor& factor,
                                                       const graph::Values& values,
                                                       double step = 1e-6,
                                                       double tolerance = 1e-6,
                                                       const graph::EvalContext& ctx = {}) {
  const auto& keys = factor.keys();
  std::vector<Eigen::MatrixXd> H;
  for (const int key : keys) H.push_back(Eigen::MatrixXd::Zero(factor.dim(), values[key].size()));
  const Eigen::VectorXd with_jacobians = factor.error(values, &H, ctx);
  const Eigen::VectorXd without = factor.error(values, nullptr, ctx);
  if (with_jacobians != without) {
    return ::testing::AssertionFailure()
           << "the error with Jacobians differs from the error without: " << with_jacobians.transpose()
           << " vs " << without.transpose();
  }
  for (std::size_t k = 0; k < keys.size(); ++k) {
    const auto f = [&](const Eigen::VectorXd& x) {
      graph::Values moved = values;
      moved[keys[k]] = x;
      return factor.error(moved, nullptr, ctx);
    };
    const Eigen::MatrixXd numeric = centralDifferences(f, values[keys[k]], step);
    const Eigen::ArrayXXd scale = numeric.cwiseAbs().array().max(1.0);
    const Eigen::ArrayXXd relative = (H[k] - numeric).cwiseAbs().array() / scale;
    Eigen::Index row = 0, col = 0;
    const double worst = relative.maxCoeff(&row, &col);
    if (!(worst <= tolerance)) {
      std::ostringstream text;
      text << "block " << k << " (key " << keys[k] << "): entry (" << row << ", " << col
           << ") is " << H[k](row, col) << ", central differences give " << numeric(row, col)
           << " (relative difference " << worst << " > " << tolerance << ")";
      return ::testing::AssertionFailure() << text.str();
    }
  }
  return ::testing::AssertionSuccess();
}

}  // namespace cast::testing

/// EXPECT_CORRECT_FACTOR_JACOBIANS(factor, values, step, tolerance), as GTSAM's.
#define EXPECT_CORRECT_FACTOR_JACOBIANS(factor, values, step, tolerance) \
  EXPECT_TRUE(::cast::testing::factorJacobiansMatch((factor), (values), (step), (tolerance)))
