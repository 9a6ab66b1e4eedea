#include "cast/graph/noise_model.hpp"

#include <Eigen/Cholesky>

#include <cmath>
#include <stdexcept>
#include <string>

namespace cast::graph {
namespace {

std::string shape(const Eigen::MatrixXd& m) {
  return std::to_string(m.rows()) + " x " + std::to_string(m.cols());
}

// Square, non-empty, finite and symmetric to 1e-9 of its largest entry; returns the symmetric
// part (the mean of m and m^T).
Eigen::MatrixXd checkedSymmetric(const Eigen::MatrixXd& m, const char* who) {
  const std::string prefix = std::string("NoiseModel::") + who + ": ";
  if (m.rows() < 1 || m.rows() != m.cols()) {
    throw std::invalid_argument(prefix + "expected a non-empty square matrix, got " + shape(m));
  }
  if (!m.allFinite()) throw std::invalid_argument(prefix + "expected finite entries");
  const double scale = std::max(1.0, m.cwiseAbs().maxCoeff());
  const double asymmetry = (m - m.transpose()).cwiseAbs().maxCoeff();
  if (asymmetry > 1e-9 * scale) {
    throw std::invalid_argument(
        prefix + "expected a symmetric matrix, max |M - M^T| = " + std::to_string(asymmetry));
  }
  return 0.5 * (m + m.transpose());
}

[[noreturn]] void notPositiveDefinite(const char* who) {
  throw std::invalid_argument(std::string("NoiseModel::") + who +
                              ": expected a positive definite matrix");
}

}  // namespace

std::shared_ptr<const NoiseModel> NoiseModel::isotropic(int dim, double sigma) {
  if (dim < 1) {
    throw std::invalid_argument("NoiseModel::isotropic: expected dim >= 1, got " +
                                std::to_string(dim));
  }
  if (!(sigma > 0.0) || !std::isfinite(sigma)) {
    throw std::invalid_argument("NoiseModel::isotropic: expected a positive finite sigma, got " +
                                std::to_string(sigma));
  }
  std::shared_ptr<NoiseModel> model(new NoiseModel(Kind::kIsotropic, dim));
  model->inv_sigma_ = 1.0 / sigma;
  return model;
}

std::shared_ptr<const NoiseModel> NoiseModel::diagonal(const Eigen::VectorXd& sigmas) {
  if (sigmas.size() < 1) {
    throw std::invalid_argument("NoiseModel::diagonal: expected at least one sigma");
  }
  for (Eigen::Index i = 0; i < sigmas.size(); ++i) {
    if (!(sigmas[i] > 0.0) || !std::isfinite(sigmas[i])) {
      throw std::invalid_argument("NoiseModel::diagonal: expected positive finite sigmas, sigmas[" +
                                  std::to_string(i) + "] = " + std::to_string(sigmas[i]));
    }
  }
  std::shared_ptr<NoiseModel> model(
      new NoiseModel(Kind::kDiagonal, static_cast<int>(sigmas.size())));
  model->inv_sigmas_ = sigmas.cwiseInverse();
  return model;
}

std::shared_ptr<const NoiseModel> NoiseModel::covariance(const Eigen::MatrixXd& sigma) {
  const Eigen::MatrixXd symmetric = checkedSymmetric(sigma, "covariance");
  // With the exchange matrix P, P Sigma P = L L^T gives Sigma = U U^T for the upper triangular
  // U = P L P, and W = U^{-1} is upper triangular with W^T W = Sigma^{-1}.
  const Eigen::LLT<Eigen::MatrixXd> llt(symmetric.reverse());
  if (llt.info() != Eigen::Success) notPositiveDefinite("covariance");
  const Eigen::MatrixXd U = Eigen::MatrixXd(llt.matrixL()).reverse();
  const auto n = symmetric.rows();
  std::shared_ptr<NoiseModel> model(new NoiseModel(Kind::kFull, static_cast<int>(n)));
  model->sqrt_information_ =
      U.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(n, n));
  model->sqrt_information_.triangularView<Eigen::StrictlyLower>().setZero();
  if (!model->sqrt_information_.allFinite()) notPositiveDefinite("covariance");
  return model;
}

std::shared_ptr<const NoiseModel> NoiseModel::information(const Eigen::MatrixXd& lambda) {
  const Eigen::MatrixXd symmetric = checkedSymmetric(lambda, "information");
  const Eigen::LLT<Eigen::MatrixXd> llt(symmetric);
  if (llt.info() != Eigen::Success) notPositiveDefinite("information");
  std::shared_ptr<NoiseModel> model(
      new NoiseModel(Kind::kFull, static_cast<int>(symmetric.rows())));
  model->sqrt_information_ = llt.matrixU();
  return model;
}

void NoiseModel::whiten(Eigen::Ref<Eigen::MatrixXd> H) const {
  if (H.rows() != dim_) {
    throw std::invalid_argument("NoiseModel::whiten: expected " + std::to_string(dim_) +
                                " rows, got " + std::to_string(H.rows()));
  }
  switch (kind_) {
    case Kind::kIsotropic: H *= inv_sigma_; return;
    case Kind::kDiagonal: H.array().colwise() *= inv_sigmas_.array(); return;
    case Kind::kFull:
      // In place, without a temporary (no allocation in the linearization loop): row i of R H is
      // sum_{j >= i} R_ij H_j. Going down j, row j first lends R_0..j-1,j H_j to the rows above
      // (it is still unchanged: only rows above it have been written), then is scaled by R_jj.
      for (int j = 0; j < dim_; ++j) {
        if (j > 0) H.topRows(j).noalias() += sqrt_information_.col(j).head(j) * H.row(j);
        H.row(j) *= sqrt_information_(j, j);
      }
      return;
  }
}

void NoiseModel::whitenInto(const Eigen::Ref<const Eigen::MatrixXd>& H,
                            Eigen::Ref<Eigen::MatrixXd> WH) const {
  if (H.rows() != dim_ || WH.rows() != dim_ || WH.cols() != H.cols()) {
    throw std::invalid_argument("NoiseModel::whitenInto: expected " + std::to_string(dim_) +
                                " x n matrices of one shape, got " + std::to_string(H.rows()) +
                                " x " + std::to_string(H.cols()) + " and " +
                                std::to_string(WH.rows()) + " x " + std::to_string(WH.cols()));
  }
  switch (kind_) {
    case Kind::kIsotropic: WH = inv_sigma_ * H; return;
    case Kind::kDiagonal: WH = inv_sigmas_.asDiagonal() * H; return;
    case Kind::kFull: WH.noalias() = sqrt_information_.triangularView<Eigen::Upper>() * H; return;
  }
}

Eigen::MatrixXd NoiseModel::sqrtInformation() const {
  switch (kind_) {
    case Kind::kIsotropic: return Eigen::MatrixXd::Identity(dim_, dim_) * inv_sigma_;
    case Kind::kDiagonal: return inv_sigmas_.asDiagonal();
    case Kind::kFull: return sqrt_information_;
  }
  return {};
}

}  // namespace cast::graph
