#include "cast/graph/noise_model.hpp"

#include "graph_test_factors.hpp"

#include <gtest/gtest.h>
#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <functional>
#include <limits>
#include <random>
#include <string>

namespace {

using cast::graph::NoiseModel;
using cast::graph::testing::randomMatrix;
using cast::graph::testing::randomSpd;

// max |A - B| / max(1, max |B|)
double relativeDifference(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

void expectThrowsWith(const std::function<void()>& f, const std::string& text) {
  try {
    f();
    FAIL() << "expected std::invalid_argument containing \"" << text << "\"";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
  }
}

TEST(NoiseModel, IsotropicScalesByOneOverSigma) {
  const auto model = NoiseModel::isotropic(3, 0.5);
  EXPECT_EQ(model->dim(), 3);
  Eigen::VectorXd e(3);
  e << 1.0, -2.0, 3.0;
  model->whiten(e);
  EXPECT_EQ(e, Eigen::Vector3d(2.0, -4.0, 6.0));
  Eigen::MatrixXd H = Eigen::MatrixXd::Ones(3, 2);
  model->whiten(H);
  EXPECT_EQ(H, Eigen::MatrixXd::Constant(3, 2, 2.0));
  EXPECT_EQ(model->sqrtInformation(), Eigen::MatrixXd::Identity(3, 3) * 2.0);
}

TEST(NoiseModel, DiagonalScalesEachRow) {
  const auto model = NoiseModel::diagonal(Eigen::Vector3d(1.0, 2.0, 4.0));
  Eigen::MatrixXd H = Eigen::MatrixXd::Ones(3, 2);
  model->whiten(H);
  EXPECT_EQ(H.col(1), Eigen::Vector3d(1.0, 0.5, 0.25));
  const Eigen::MatrixXd W = model->sqrtInformation();
  const Eigen::MatrixXd sigma = Eigen::Vector3d(1.0, 4.0, 16.0).asDiagonal();
  EXPECT_LT(relativeDifference(W.transpose() * W, sigma.inverse()), 1e-15);
}

TEST(NoiseModel, FullCovarianceGivesUpperTriangularInverseSquareRoot) {
  std::mt19937 rng(3);
  for (const int n : {1, 2, 6, 36}) {
    const Eigen::MatrixXd sigma = randomSpd(n, rng);
    const auto model = NoiseModel::covariance(sigma);
    const Eigen::MatrixXd W = model->sqrtInformation();
    EXPECT_LT(relativeDifference(W.transpose() * W, sigma.inverse()), 1e-9) << n;
    EXPECT_TRUE(W.triangularView<Eigen::StrictlyLower>().toDenseMatrix().isZero(0.0));
    // whiten() is W times the matrix, in place (vectors too).
    const Eigen::MatrixXd H = randomMatrix(n, 5, rng);
    Eigen::MatrixXd whitened = H;
    model->whiten(whitened);
    EXPECT_LT(relativeDifference(whitened, W * H), 1e-12);
    Eigen::VectorXd e = H.col(0);
    model->whiten(e);
    EXPECT_LT(relativeDifference(e, W * H.col(0)), 1e-12);
  }
}

TEST(NoiseModel, InformationMatrixIsWTransposeW) {
  std::mt19937 rng(4);
  for (const int n : {1, 3, 36}) {
    const Eigen::MatrixXd lambda = randomSpd(n, rng);
    const auto model = NoiseModel::information(lambda);
    const Eigen::MatrixXd W = model->sqrtInformation();
    EXPECT_LT(relativeDifference(W.transpose() * W, lambda), 1e-12) << n;
    // Same whitened norm as with the equivalent covariance.
    const auto from_covariance = NoiseModel::covariance(lambda.inverse());
    Eigen::VectorXd a = randomMatrix(n, 1, rng);
    Eigen::VectorXd b = a;
    model->whiten(a);
    from_covariance->whiten(b);
    EXPECT_NEAR(a.squaredNorm(), b.squaredNorm(), 1e-9 * b.squaredNorm());
  }
}

TEST(NoiseModel, WhitenIntoEqualsInPlaceWhitening) {
  std::mt19937 rng(5);
  const int n = 7;
  const std::vector<std::shared_ptr<const NoiseModel>> models{
      NoiseModel::isotropic(n, 0.2), NoiseModel::diagonal(Eigen::VectorXd::LinSpaced(n, 0.1, 3.0)),
      NoiseModel::covariance(randomSpd(n, rng)), NoiseModel::information(randomSpd(n, rng))};
  for (const auto& model : models) {
    const Eigen::MatrixXd H = randomMatrix(n, 4, rng);
    Eigen::MatrixXd in_place = H;
    model->whiten(in_place);
    Eigen::MatrixXd out(n, 4);
    model->whitenInto(H, out);
    EXPECT_LT(relativeDifference(out, in_place), 1e-14);
    EXPECT_LT(relativeDifference(out, model->sqrtInformation() * H), 1e-12);
    Eigen::MatrixXd wrong(n, 3);
    expectThrowsWith([&] { model->whitenInto(H, wrong); }, "of one shape");
  }
}

TEST(NoiseModel, SlightlyAsymmetricInputIsSymmetrized) {
  Eigen::Matrix2d sigma;
  sigma << 2.0, 0.5, 0.5 + 1e-13, 1.0;
  const Eigen::MatrixXd W = NoiseModel::covariance(sigma)->sqrtInformation();
  Eigen::Matrix2d symmetric;
  symmetric << 2.0, 0.5 + 0.5e-13, 0.5 + 0.5e-13, 1.0;
  EXPECT_LT(relativeDifference(W.transpose() * W, symmetric.inverse()), 1e-12);
}

TEST(NoiseModel, BadInputsThrowNamingTheProblem) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  expectThrowsWith([] { NoiseModel::isotropic(0, 1.0); }, "expected dim >= 1, got 0");
  expectThrowsWith([] { NoiseModel::isotropic(2, 0.0); }, "expected a positive finite sigma");
  expectThrowsWith([] { NoiseModel::isotropic(2, -1.0); }, "expected a positive finite sigma");
  expectThrowsWith([&] { NoiseModel::isotropic(2, nan); }, "expected a positive finite sigma");
  expectThrowsWith([&] { NoiseModel::isotropic(2, inf); }, "expected a positive finite sigma");
  expectThrowsWith([] { NoiseModel::diagonal(Eigen::VectorXd()); }, "expected at least one sigma");
  expectThrowsWith([] { NoiseModel::diagonal(Eigen::Vector3d(1.0, 2.0, 0.0)); }, "sigmas[2]");
  expectThrowsWith([&] { NoiseModel::diagonal(Eigen::Vector2d(nan, 1.0)); }, "sigmas[0]");

  for (const bool information : {false, true}) {
    auto make = [information](const Eigen::MatrixXd& m) {
      return information ? NoiseModel::information(m) : NoiseModel::covariance(m);
    };
    expectThrowsWith([&] { make(Eigen::MatrixXd(3, 2)); }, "square matrix, got 3 x 2");
    expectThrowsWith([&] { make(Eigen::MatrixXd()); }, "square matrix, got 0 x 0");
    Eigen::Matrix2d asymmetric;
    asymmetric << 2.0, 1.0, 0.0, 2.0;
    expectThrowsWith([&] { make(asymmetric); }, "expected a symmetric matrix");
    Eigen::Matrix2d indefinite;
    indefinite << 1.0, 2.0, 2.0, 1.0;
    expectThrowsWith([&] { make(indefinite); }, "expected a positive definite matrix");
    expectThrowsWith([&] { make(Eigen::Matrix2d::Zero()); }, "expected a positive definite matrix");
    Eigen::Matrix2d with_nan = Eigen::Matrix2d::Identity();
    with_nan(1, 1) = nan;
    expectThrowsWith([&] { make(with_nan); }, "expected finite entries");
  }

  const auto model = NoiseModel::isotropic(3, 1.0);
  Eigen::VectorXd e(2);
  expectThrowsWith([&] { model->whiten(e); }, "expected 3 rows, got 2");
}

}  // namespace
