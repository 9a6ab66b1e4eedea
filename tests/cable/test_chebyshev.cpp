// The Chebyshev-Lobatto basis: exact interpolation of polynomials up to its degree, Kronecker
// weights at the nodes, a least-squares fit that recovers a curve built from nodal residuals.

#include "cast/cable/chebyshev.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace cast::cable {
namespace {

TEST(Chebyshev, NodesAreLobattoPointsOnTheUnitInterval) {
  const ChebyshevBasis basis(5);
  EXPECT_DOUBLE_EQ(basis.node(0), 0.0);
  EXPECT_NEAR(basis.node(1), 0.5 * (1.0 - std::cos(M_PI / 4.0)), 1e-15);
  EXPECT_NEAR(basis.node(2), 0.5, 1e-15);
  EXPECT_DOUBLE_EQ(basis.node(4), 1.0);
}

TEST(Chebyshev, InterpolatesPolynomialsOfItsDegreeExactly) {
  for (int nodes : {3, 6, 10}) {
    const ChebyshevBasis basis(nodes);
    // p(s) = s^(N-1) - 0.3 s + 0.2, sampled at the nodes.
    auto p = [&](double s) { return std::pow(s, nodes - 1) - 0.3 * s + 0.2; };
    Eigen::VectorXd w(basis.interiorNodes());
    for (double s : {0.0, 0.013, 0.25, 0.5, 0.77, 0.999, 1.0}) {
      basis.interiorWeights(s, w);
      // The interior weights interpolate what vanishes at both ends: p less its chord,
      // q(s) = p(s) - (1 - s) p(0) - s p(1), a polynomial of the same degree.
      double value = 0.0;
      for (int j = 1; j < nodes - 1; ++j) {
        const double sj = basis.node(j);
        value += w[j - 1] * (p(sj) - (1.0 - sj) * p(0.0) - sj * p(1.0));
      }
      EXPECT_NEAR(value, p(s) - (1.0 - s) * p(0.0) - s * p(1.0), 1e-12) << nodes << " " << s;
    }
  }
}

TEST(Chebyshev, WeightsAreKroneckerAtTheNodes) {
  const ChebyshevBasis basis(8);
  Eigen::VectorXd w(basis.interiorNodes());
  for (int j = 1; j < 7; ++j) {
    basis.interiorWeights(basis.node(j), w);
    for (int k = 0; k < w.size(); ++k) EXPECT_DOUBLE_EQ(w[k], k == j - 1 ? 1.0 : 0.0);
  }
  basis.interiorWeights(0.0, w);
  EXPECT_TRUE(w.isZero());
}

TEST(Chebyshev, FitRecoversTheResidualsOfItsOwnCurve) {
  const ChebyshevBasis basis(10);
  Eigen::Matrix3Xd residuals(3, basis.interiorNodes());
  for (int j = 0; j < residuals.cols(); ++j) {
    residuals.col(j) << 0.1 * std::sin(j), -0.2 * j / 8.0, 0.05 * j * j / 64.0;
  }
  const Eigen::Vector3d a(0.1, 0.2, 0.3), b(0.9, -0.1, 0.5);
  const Eigen::Matrix3Xd chain = curvePoints(basis, a, b, residuals, 48);
  EXPECT_TRUE(chain.col(0).isApprox(a));
  EXPECT_TRUE(chain.col(47).isApprox(b));
  const Eigen::Matrix3Xd fitted = fitNodalResiduals(basis, chain);
  EXPECT_LT((fitted - residuals).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(Chebyshev, RejectsNodeCountsOutOfRange) {
  EXPECT_THROW(ChebyshevBasis(2), std::invalid_argument);
  EXPECT_THROW(ChebyshevBasis(65), std::invalid_argument);
  const ChebyshevBasis basis(10);
  EXPECT_THROW(fitNodalResiduals(basis, Eigen::Matrix3Xd::Zero(3, 9)), std::invalid_argument);
}

}  // namespace
}  // namespace cast::cable
