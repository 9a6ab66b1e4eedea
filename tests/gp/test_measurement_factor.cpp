// The joint measurement factor: zero error on the trajectory it measures (at a support state and
// between two, where it must agree with the GP interpolation), Jacobians against central
// differences, and typed errors for inconsistent measurements.

#include "cast/gp/measurement_factor.hpp"

#include "support/factor_testing.hpp"

#include <gtest/gtest.h>

#include <random>

namespace {

using namespace cast;
using gp::GpInterpolation;
using gp::InterpolatedJointMeasurementFactor;
using gp::JointMeasurementFactor;

Eigen::VectorXd randomState(int dof, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd x(2 * dof);
  for (auto& v : x) v = u(rng);
  return x;
}

// The whole-factor check, and the same blocks when they arrive filled with garbage (the factor
// writes every entry, so it works outside a solver too).
void expectJacobiansMatch(const graph::Factor& factor, const graph::Values& values) {
  EXPECT_CORRECT_FACTOR_JACOBIANS(factor, values, 1e-6, 1e-8);
  std::vector<Eigen::MatrixXd> zeroed, filled;
  for (const int key : factor.keys()) {
    zeroed.push_back(Eigen::MatrixXd::Zero(factor.dim(), values[key].size()));
    filled.push_back(Eigen::MatrixXd::Constant(factor.dim(), values[key].size(), 7.0));
  }
  factor.error(values, &zeroed);
  factor.error(values, &filled);
  for (std::size_t k = 0; k < zeroed.size(); ++k) EXPECT_EQ(zeroed[k], filled[k]) << k;
}

TEST(JointMeasurementFactor, AtASupportStateItMeasuresThatState) {
  const int dof = 5;
  std::mt19937 rng(3);
  const graph::Values values = {randomState(dof, rng)};
  const std::vector<int> joints = {3, 0};
  Eigen::VectorXd z(4);
  z << values[0][3], values[0][0], values[0][dof + 3], values[0][dof + 0];
  const JointMeasurementFactor factor(0, dof, joints, z, true,
                                      graph::NoiseModel::isotropic(4, 0.01));
  EXPECT_LT(factor.error(values, nullptr, {}).norm(), 1e-15);
  graph::Values off = values;
  off[0][3] += 0.05;
  EXPECT_NEAR(factor.error(off, nullptr, {})[0], 0.05, 1e-15);
  expectJacobiansMatch(factor, off);
}

TEST(JointMeasurementFactor, BetweenStatesItMeasuresTheGpInterpolation) {
  const int dof = 4;
  const double dt = 0.5;
  std::mt19937 rng(8);
  const graph::Values values = {randomState(dof, rng), randomState(dof, rng)};
  const GpInterpolation at = GpInterpolation::at(0.2, dt);
  const Eigen::VectorXd x = at.state(values[0], values[1]);
  const std::vector<int> joints = {1, 2};
  const Eigen::VectorXd positions = (Eigen::VectorXd(2) << x[1], x[2]).finished();
  const InterpolatedJointMeasurementFactor only_q(0, at, dof, joints, positions, false,
                                      graph::NoiseModel::diagonal(Eigen::Vector2d(0.01, 0.02)));
  EXPECT_LT(only_q.error(values, nullptr, {}).norm(), 1e-14);
  EXPECT_EQ(only_q.keys(), (std::vector<int>{0, 1}));
  const Eigen::VectorXd both =
      (Eigen::VectorXd(4) << x[1], x[2], x[dof + 1], x[dof + 2]).finished();
  const InterpolatedJointMeasurementFactor with_qd(0, at, dof, joints, both, true,
                                       graph::NoiseModel::isotropic(4, 0.01));
  EXPECT_LT(with_qd.error(values, nullptr, {}).norm(), 1e-14);
  graph::Values moved = values;
  moved[1] += randomState(dof, rng);
  expectJacobiansMatch(only_q, moved);
  expectJacobiansMatch(with_qd, moved);
}

TEST(JointMeasurementFactor, InconsistentMeasurementsAreRefused) {
  const auto noise2 = graph::NoiseModel::isotropic(2, 0.01);
  EXPECT_THROW(JointMeasurementFactor(0, 3, {}, Eigen::VectorXd(0), false,
                                      graph::NoiseModel::isotropic(1, 1.0)),
               std::invalid_argument);
  EXPECT_THROW(JointMeasurementFactor(0, 3, {0, 3}, Eigen::Vector2d::Zero(), false, noise2),
               std::invalid_argument);  // joint 3 of 3
  EXPECT_THROW(JointMeasurementFactor(0, 3, {1, 1}, Eigen::Vector2d::Zero(), false, noise2),
               std::invalid_argument);
  EXPECT_THROW(JointMeasurementFactor(0, 3, {0, 1}, Eigen::Vector2d::Zero(), true, noise2),
               std::invalid_argument);  // velocities need 4 values
  EXPECT_THROW(JointMeasurementFactor(0, 3, {0, 1}, Eigen::Vector2d(0.0, NAN), false, noise2),
               std::invalid_argument);
}

}  // namespace
