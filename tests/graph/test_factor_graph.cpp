#include "cast/graph/factor_graph.hpp"

#include "graph_test_factors.hpp"
#include "support/factor_testing.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

namespace {

using cast::graph::EvalContext;
using cast::graph::FactorGraph;
using cast::graph::NoiseModel;
using cast::graph::Values;
using cast::graph::testing::LinearFactor;
using cast::graph::testing::RosenbrockFactor;

template <typename F>
void expectThrowsWith(F&& f, const std::string& text) {
  try {
    f();
    FAIL() << "expected std::invalid_argument containing \"" << text << "\"";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
  }
}

std::shared_ptr<LinearFactor> identityFactor(std::vector<int> keys, int size) {
  std::vector<Eigen::MatrixXd> A(keys.size(), Eigen::MatrixXd::Identity(size, size));
  return std::make_shared<LinearFactor>(std::move(keys), std::move(A), Eigen::VectorXd::Ones(size),
                                        NoiseModel::isotropic(size, 2.0));
}

TEST(Factor, ConstructorRejectsBadKeysAndNullNoise) {
  expectThrowsWith([] { identityFactor({}, 2); }, "expected at least one key");
  expectThrowsWith([] { identityFactor({0, -1}, 2); }, "keys[1] = -1 is negative");
  expectThrowsWith([] { identityFactor({3, 1, 3}, 2); }, "key 3 is repeated");
  expectThrowsWith(
      [] {
        LinearFactor({0}, {Eigen::MatrixXd::Identity(1, 1)}, Eigen::VectorXd::Zero(1), nullptr);
      },
      "expected a noise model");
}

TEST(Factor, WeightedErrorIsHalfTheWhitenedSquaredNorm) {
  const auto factor = identityFactor({0}, 2);  // e = x - 1, sigma 2
  const Values values{Eigen::Vector2d(3.0, -1.0)};
  EXPECT_DOUBLE_EQ(factor->weightedError(values, EvalContext{}), 0.5 * (1.0 + 1.0));
}

TEST(FactorGraph, AddChecksKeysAndSizes) {
  FactorGraph graph;
  expectThrowsWith([&] { graph.addVariable(0); }, "expected size >= 1, got 0");
  EXPECT_EQ(graph.addVariable(2), 0);
  EXPECT_EQ(graph.addVariable(2), 1);
  expectThrowsWith([&] { graph.add(nullptr); }, "expected a factor, got null");
  expectThrowsWith([&] { graph.add(identityFactor({1, 2}, 2)); }, "unknown key 2 (2 variables)");
  graph.add(identityFactor({0, 1}, 2));
  EXPECT_EQ(graph.factors().size(), 1u);
  EXPECT_EQ(graph.variableSizes(), (std::vector<int>{2, 2}));
}

TEST(FactorGraph, ErrorSumsFactorsAndChecksValues) {
  FactorGraph graph;
  graph.addVariable(2);
  graph.addVariable(2);
  graph.add(identityFactor({0}, 2));
  graph.add(identityFactor({0, 1}, 2));
  const Values values{Eigen::Vector2d(1.0, 2.0), Eigen::Vector2d(0.0, 1.0)};
  // e0 = (0, 1) / 2, e1 = (0, 2) / 2.
  EXPECT_DOUBLE_EQ(graph.error(values), 0.5 * 0.25 + 0.5 * 1.0);
  expectThrowsWith([&] { graph.error({Eigen::Vector2d::Zero()}); },
                   "expected 2 variable values, got 1");
  expectThrowsWith(
      [&] {
        graph.error({Eigen::Vector2d::Zero(), Eigen::Vector3d::Zero()});
      },
      "values[1] has size 3, expected 2");
}

// The test factors' own Jacobians, with the whole-factor check every factor's test uses.
TEST(TestFactors, RosenbrockJacobianMatchesCentralDifferences) {
  const RosenbrockFactor factor(0, 1);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> coordinate(-2.0, 2.0);
  for (int trial = 0; trial < 10; ++trial) {
    const Values values{Eigen::VectorXd::Constant(1, coordinate(rng)),
                        Eigen::VectorXd::Constant(1, coordinate(rng))};
    EXPECT_CORRECT_FACTOR_JACOBIANS(factor, values, 1e-6, 1e-7);
  }
}

// The check fails where it should: a factor whose Jacobian is off by 1e-3 in one entry.
TEST(FactorTesting, AWrongJacobianFailsTheCheck) {
  class Skewed final : public cast::graph::UnaryFactor {
   public:
    Skewed() : UnaryFactor(0, NoiseModel::isotropic(2, 1.0)) {}

   private:
    void evaluateError(const cast::graph::StateRef& x, Eigen::Ref<Eigen::VectorXd> e,
                       cast::graph::BlockRef* H, const EvalContext&) const override {
      e << x[0] * x[1], std::sin(x[1]);
      if (H == nullptr) return;
      (*H) << x[1], x[0], 0.0, std::cos(x[1]) + 1e-3;
    }
  };
  const Skewed factor;
  const Values values{Eigen::Vector2d(0.3, -0.7)};
  const ::testing::AssertionResult result = cast::testing::factorJacobiansMatch(factor, values);
  EXPECT_FALSE(result);
  EXPECT_NE(std::string(result.message()).find("entry (1, 1)"), std::string::npos)
      << result.message();
}

}  // namespace
