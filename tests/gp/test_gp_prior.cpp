// The constant-velocity GP prior and interpolation.

#include "cast/gp/gp_prior.hpp"
#include "support/factor_testing.hpp"

#include <gtest/gtest.h>

#include <random>

namespace cast::gp {
namespace {

Eigen::VectorXd randomState(int dof, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  Eigen::VectorXd x(2 * dof);
  for (Eigen::Index i = 0; i < x.size(); ++i) x[i] = u(rng);
  return x;
}

TEST(GpPrior, InformationIsTheInverseOfTheCovariance) {
  const Eigen::VectorXd qc = (Eigen::VectorXd(3) << 0.5, 1.0, 2.0).finished();
  for (double dt : {0.05, 0.25, 1.0}) {
    const Eigen::MatrixXd product = processCovariance(qc, dt) * processInformation(qc, dt);
    EXPECT_LT((product - Eigen::MatrixXd::Identity(6, 6)).cwiseAbs().maxCoeff(), 1e-9) << dt;
  }
  EXPECT_THROW(processInformation(qc, 0.0), std::invalid_argument);
  EXPECT_THROW(processInformation(-qc, 0.1), std::invalid_argument);
}

TEST(GpPrior, ZeroErrorForConstantVelocityAndJacobiansMatchFiniteDifferences) {
  const int dof = 4;
  const double dt = 0.3;
  const GpPriorFactor factor(0, 1, Eigen::VectorXd::Constant(dof, 1.0), dt);
  std::mt19937 rng(2);
  const Eigen::VectorXd x0 = randomState(dof, rng);
  const graph::Values constant_velocity = {x0, transition(dof, dt) * x0};
  EXPECT_LT(factor.error(constant_velocity, nullptr, {}).norm(), 1e-12);

  const graph::Values values = {randomState(dof, rng), randomState(dof, rng)};
  EXPECT_CORRECT_FACTOR_JACOBIANS(factor, values, 1e-6, 1e-8);
  std::vector<Eigen::MatrixXd> H = {Eigen::MatrixXd::Constant(2 * dof, 2 * dof, 7.0),
                                    Eigen::MatrixXd::Constant(2 * dof, 2 * dof, 7.0)};
  factor.error(values, &H);  // every entry written: Phi(dt) and -I
  EXPECT_EQ(H[0], transition(dof, dt));
  EXPECT_EQ(H[1], -Eigen::MatrixXd::Identity(2 * dof, 2 * dof));
}

TEST(GpInterpolation, ReproducesEndStatesAndConstantVelocityMotionExactly) {
  const int dof = 3;
  const double dt = 0.4;
  std::mt19937 rng(4);
  const Eigen::VectorXd x_i = randomState(dof, rng);
  const Eigen::VectorXd x_j = randomState(dof, rng);
  EXPECT_EQ(GpInterpolation::at(0.0, dt).state(x_i, x_j), x_i);
  EXPECT_EQ(GpInterpolation::at(dt, dt).state(x_i, x_j), x_j);
  // Nearly at the ends too (continuity), and exact on a constant-velocity motion.
  // The general formula (not the tau = 0 / dt shortcuts) meets the end states too.
  EXPECT_LT((GpInterpolation::at(1e-9, dt).state(x_i, x_j) - x_i).norm(), 1e-6);
  EXPECT_LT((GpInterpolation::at(dt - 1e-9, dt).state(x_i, x_j) - x_j).norm(), 1e-6);
  const Eigen::VectorXd x_cv = transition(dof, dt) * x_i;
  for (double tau : {0.05, 0.1, 0.2, 0.33}) {
    const GpInterpolation g = GpInterpolation::at(tau, dt);
    const Eigen::VectorXd expected = transition(dof, tau) * x_i;
    EXPECT_LT((g.state(x_i, x_cv) - expected).cwiseAbs().maxCoeff(), 1e-12) << tau;
    EXPECT_LT((g.configuration(x_i, x_cv) - expected.head(dof)).cwiseAbs().maxCoeff(), 1e-12);
  }
  EXPECT_THROW(GpInterpolation::at(0.5, dt), std::invalid_argument);
}

TEST(StatePrior, JacobianMatchesFiniteDifferences) {
  const StatePriorFactor prior(0, Eigen::VectorXd::Constant(6, 0.5),
                               graph::NoiseModel::isotropic(6, 0.1));
  std::mt19937 rng(6);
  const graph::Values values = {randomState(3, rng)};
  EXPECT_CORRECT_FACTOR_JACOBIANS(prior, values, 1e-6, 1e-8);
}

TEST(StatePrior, ErrorAndJacobian) {
  const Eigen::VectorXd target = Eigen::VectorXd::LinSpaced(4, 0.0, 3.0);
  const StatePriorFactor prior(0, target, graph::NoiseModel::isotropic(4, 0.1));
  const graph::Values values = {Eigen::VectorXd::Ones(4)};
  std::vector<Eigen::MatrixXd> H = {Eigen::MatrixXd(4, 4)};
  EXPECT_EQ(prior.error(values, &H, {}), Eigen::VectorXd::Ones(4) - target);
  EXPECT_EQ(H[0], Eigen::MatrixXd::Identity(4, 4));
  EXPECT_NEAR(prior.weightedError(values, {}),
              0.5 * (Eigen::VectorXd::Ones(4) - target).squaredNorm() / 0.01, 1e-9);
}

}  // namespace
}  // namespace cast::gp
