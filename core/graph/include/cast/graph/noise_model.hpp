#pragma once
// Gaussian noise models of factors: they whiten a factor's error and Jacobian so that the
// optimizer minimizes 0.5 * sum |W e|^2 with W^T W = Sigma^{-1} (GTSAM's noiseModel idea).
// Immutable; share them as std::shared_ptr<const NoiseModel>.

#include <Eigen/Core>

#include <memory>

namespace cast::graph {

class NoiseModel {
 public:
  /// sigma * I of size dim. @throws std::invalid_argument for dim < 1 or sigma not positive.
  static std::shared_ptr<const NoiseModel> isotropic(int dim, double sigma);
  /// diag(sigmas^2). @throws std::invalid_argument unless every sigma is positive and finite.
  static std::shared_ptr<const NoiseModel> diagonal(const Eigen::VectorXd& sigmas);
  /// A full covariance. @throws std::invalid_argument unless symmetric positive definite.
  static std::shared_ptr<const NoiseModel> covariance(const Eigen::MatrixXd& sigma);
  /// A full information matrix (inverse covariance), e.g. the GP prior's closed-form Q^{-1}.
  /// @throws std::invalid_argument unless symmetric positive definite.
  static std::shared_ptr<const NoiseModel> information(const Eigen::MatrixXd& lambda);

  int dim() const { return dim_; }

  /// e <- W e.
  void whiten(Eigen::Ref<Eigen::VectorXd> e) const;
  /// H <- W H (all columns).
  void whiten(Eigen::Ref<Eigen::MatrixXd> H) const;

 private:
  enum class Kind { kIsotropic, kDiagonal, kFull };
  NoiseModel(Kind kind, int dim) : kind_(kind), dim_(dim) {}

  Kind kind_;
  int dim_;
  double inv_sigma_ = 1.0;     // isotropic
  Eigen::VectorXd inv_sigmas_;  // diagonal
  Eigen::MatrixXd sqrt_information_;  // full: upper triangular R with R^T R = Sigma^{-1}
};

}  // namespace cast::graph
