#include "cast/cable/chebyshev.hpp"

#include <Eigen/Cholesky>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace cast::cable {

ChebyshevBasis::ChebyshevBasis(int nodes) {
  if (nodes < 3 || nodes > 64) {
    throw std::invalid_argument("Chebyshev nodes must be between 3 and 64, got " +
                                std::to_string(nodes));
  }
  nodes_.resize(nodes);
  barycentric_.resize(nodes);
  for (int j = 0; j < nodes; ++j) {
    nodes_[j] = 0.5 * (1.0 - std::cos(std::numbers::pi * j / (nodes - 1)));
    barycentric_[j] = (j % 2 == 0 ? 1.0 : -1.0) * ((j == 0 || j == nodes - 1) ? 0.5 : 1.0);
  }
}

void ChebyshevBasis::interiorWeights(double s, Eigen::Ref<Eigen::VectorXd> w) const {
  const int n = nodes();
  for (int j = 0; j < n; ++j) {
    if (s == nodes_[j]) {
      w.setZero();
      if (j > 0 && j < n - 1) w[j - 1] = 1.0;
      return;
    }
  }
  double denominator = 0.0;
  for (int j = 0; j < n; ++j) denominator += barycentric_[j] / (s - nodes_[j]);
  for (int j = 1; j < n - 1; ++j) w[j - 1] = barycentric_[j] / (s - nodes_[j]) / denominator;
}

Eigen::MatrixXd ChebyshevBasis::interiorWeightMatrix(int samples) const {
  Eigen::MatrixXd W(samples, interiorNodes());
  Eigen::VectorXd w(interiorNodes());
  for (int k = 0; k < samples; ++k) {
    interiorWeights(samples == 1 ? 0.0 : static_cast<double>(k) / (samples - 1), w);
    W.row(k) = w.transpose();
  }
  return W;
}

Eigen::Matrix3Xd fitNodalResiduals(const ChebyshevBasis& basis, const Eigen::Matrix3Xd& points) {
  const int n = static_cast<int>(points.cols());
  if (n < basis.nodes()) {
    throw std::invalid_argument("a chain of " + std::to_string(n) + " points cannot fit " +
                                std::to_string(basis.nodes()) + " nodes");
  }
  const Eigen::MatrixXd W = basis.interiorWeightMatrix(n);
  Eigen::MatrixXd residual(n, 3);
  for (int k = 0; k < n; ++k) {
    const double s = static_cast<double>(k) / (n - 1);
    residual.row(k) =
        (points.col(k) - ((1.0 - s) * points.col(0) + s * points.col(n - 1))).transpose();
  }
  const Eigen::MatrixXd rho = (W.transpose() * W).ldlt().solve(W.transpose() * residual);
  return rho.transpose();
}

Eigen::Matrix3Xd curvePoints(const ChebyshevBasis& basis, const Eigen::Vector3d& p_a,
                             const Eigen::Vector3d& p_b, const Eigen::Matrix3Xd& residuals,
                             int samples) {
  const Eigen::MatrixXd W = basis.interiorWeightMatrix(samples);
  Eigen::Matrix3Xd points = residuals * W.transpose();
  for (int k = 0; k < samples; ++k) {
    const double s = samples == 1 ? 0.0 : static_cast<double>(k) / (samples - 1);
    points.col(k) += (1.0 - s) * p_a + s * p_b;
  }
  return points;
}

}  // namespace cast::cable
