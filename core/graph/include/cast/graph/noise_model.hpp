#pragma once
// Gaussian noise models of factors: they whiten a factor's error and Jacobian so that the
// optimizer minimizes 0.5 * sum |W e|^2 with W^T W = Sigma^{-1} (GTSAM's noiseModel idea).
// Immutable; share them as std::shared_ptr<const NoiseModel>.
//
// Units: sigma has the units of the factor's error (metres for a distance hinge, radians for a
// joint prior, ...); W e is dimensionless.

#include <Eigen/Core>

#include <memory>

namespace cast::graph {

class NoiseModel {
 public:
  /// sigma * I of size dim. @throws std::invalid_argument for dim < 1 or sigma not positive and
  /// finite.
  static std::shared_ptr<const NoiseModel> isotropic(int dim, double sigma);
  /// diag(sigmas^2). @throws std::invalid_argument for an empty vector or unless every sigma is
  /// positive and finite (the message names the first bad index).
  static std::shared_ptr<const NoiseModel> diagonal(const Eigen::VectorXd& sigmas);
  /// A full covariance Sigma (dim x dim). W is upper triangular with W^T W = Sigma^{-1}, computed
  /// from a Cholesky factorization of Sigma without forming its inverse.
  /// @throws std::invalid_argument unless square, non-empty, finite, symmetric (to 1e-9 of its
  /// largest entry; the mean of Sigma and Sigma^T is used) and positive definite.
  static std::shared_ptr<const NoiseModel> covariance(const Eigen::MatrixXd& sigma);
  /// A full information matrix Lambda = Sigma^{-1}, e.g. the GP prior's closed-form Q^{-1}
  /// (GPMP2, Mukadam et al. 2018, eq. 9). W = R with R^T R = Lambda (upper Cholesky factor).
  /// @throws std::invalid_argument under the same conditions as covariance().
  static std::shared_ptr<const NoiseModel> information(const Eigen::MatrixXd& lambda);

  int dim() const { return dim_; }

  /// H <- W H for all columns, in place and without allocation. A vector is a one-column matrix:
  /// whiten(e) whitens an error (size dim()); whiten(H) a Jacobian block (dim() x n).
  /// (One overload: separate Ref<VectorXd> and Ref<MatrixXd> overloads would make every call
  /// with a VectorXd or MatrixXd ambiguous.)
  /// @throws std::invalid_argument if H does not have dim() rows.
  void whiten(Eigen::Ref<Eigen::MatrixXd> H) const;
  /// WH <- W H without touching H (the optimizer's hot path: for a full model this is one
  /// blocked triangular product, faster than the in-place version). No allocation.
  /// @pre WH has the shape of H and does not alias it.
  /// @throws std::invalid_argument if H does not have dim() rows or WH another shape.
  void whitenInto(const Eigen::Ref<const Eigen::MatrixXd>& H, Eigen::Ref<Eigen::MatrixXd> WH) const;

  /// The whitening matrix W (dim x dim, upper triangular; diagonal for isotropic and diagonal
  /// models), e.g. for tests: W^T W = Sigma^{-1}.
  Eigen::MatrixXd sqrtInformation() const;

 private:
  enum class Kind { kIsotropic, kDiagonal, kFull };
  NoiseModel(Kind kind, int dim) : kind_(kind), dim_(dim) {}

  Kind kind_;
  int dim_;
  double inv_sigma_ = 1.0;            // isotropic
  Eigen::VectorXd inv_sigmas_;        // diagonal
  Eigen::MatrixXd sqrt_information_;  // full: upper triangular R with R^T R = Sigma^{-1}
};

}  // namespace cast::graph
