#pragma once
// The cable curve's shape basis: polynomial interpolation through N Chebyshev-Lobatto nodes on
// s in [0, 1] (arc-length fraction from the first attachment), evaluated with the barycentric
// formula of the second kind (Berrut & Trefethen 2004, "Barycentric Lagrange interpolation",
// eq. 5.2 with the Chebyshev weights of eq. 5.4). The seed paper writes the predicted curve as
//   x(s) = (1 - s) p_A + s p_B + R sum_j w_j(s) rho_j
// with the chord through the attachments and rho_j the nodal residuals in the prediction frame;
// the end residuals are zero, so only the N - 2 interior nodes carry values.

#include <Eigen/Core>

#include <vector>

namespace cast::cable {

class ChebyshevBasis {
 public:
  /// @throws std::invalid_argument unless 3 <= nodes <= 64.
  explicit ChebyshevBasis(int nodes);

  int nodes() const { return static_cast<int>(nodes_.size()); }
  int interiorNodes() const { return nodes() - 2; }
  /// s_j = (1 - cos(pi j / (N - 1))) / 2, j = 0..N-1 (0 and 1 included).
  double node(int j) const { return nodes_[j]; }

  /// Lagrange weights w_j(s) of the interior nodes j = 1..N-2 (written to w[0..N-3]); with the
  /// end weights they sum to 1. Exact at the nodes.
  /// @pre s in [0, 1]; w has interiorNodes() entries.
  void interiorWeights(double s, Eigen::Ref<Eigen::VectorXd> w) const;

  /// The interior weights at `samples` equally spaced s = k / (samples - 1): samples x (N - 2).
  Eigen::MatrixXd interiorWeightMatrix(int samples) const;

 private:
  std::vector<double> nodes_;
  std::vector<double> barycentric_;  // (-1)^j, halved at both ends
};

/// Least-squares nodal residuals of a chain: points (3 x n, first and last the attachments, at
/// equal arc length) minus the chord, fitted by the basis at s_k = k / (n - 1); the result is
/// 3 x (N - 2) in the frame of `points`.
/// @throws std::invalid_argument when points has fewer columns than the basis' nodes.
Eigen::Matrix3Xd fitNodalResiduals(const ChebyshevBasis& basis, const Eigen::Matrix3Xd& points);

/// The curve of `residuals` (3 x (N - 2)) between the chain's ends at `samples` equal steps of
/// s: 3 x samples.
Eigen::Matrix3Xd curvePoints(const ChebyshevBasis& basis, const Eigen::Vector3d& p_a,
                             const Eigen::Vector3d& p_b, const Eigen::Matrix3Xd& residuals,
                             int samples);

}  // namespace cast::cable
