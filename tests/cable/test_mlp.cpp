// The network and its trainer: the Jacobian against central differences, batched against single
// evaluation, training that recovers a smooth function, the default schedule leaving the mean
// predictor's plateau, determinism for a seed, typed errors.

#include "cast/cable/mlp.hpp"
#include "cast/cable/mlp_training.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace cast::cable {
namespace {

Mlp randomNetwork(std::vector<int> widths, std::uint64_t seed) {
  SplitMix64 rng(seed);
  std::vector<MlpLayer> layers;
  for (std::size_t k = 1; k < widths.size(); ++k) {
    MlpLayer layer{Eigen::MatrixXd(widths[k], widths[k - 1]), Eigen::VectorXd(widths[k])};
    for (Eigen::Index i = 0; i < layer.weights.size(); ++i)
      layer.weights.data()[i] = 2.0 * rng.uniform() - 1.0;
    for (Eigen::Index i = 0; i < layer.bias.size(); ++i) layer.bias[i] = rng.uniform() - 0.5;
    layers.push_back(std::move(layer));
  }
  return Mlp(std::move(layers));
}

TEST(Mlp, JacobianMatchesCentralDifferences) {
  for (const std::vector<int>& widths : {std::vector<int>{5, 24}, {5, 16, 24}, {5, 32, 32, 24}}) {
    const Mlp network = randomNetwork(widths, widths.size());
    MlpWorkspace ws;
    SplitMix64 rng(7);
    for (int trial = 0; trial < 10; ++trial) {
      Eigen::VectorXd x(5);
      for (int i = 0; i < 5; ++i) x[i] = 2.0 * rng.uniform() - 1.0;
      Eigen::VectorXd y(network.outputs());
      Eigen::MatrixXd J;
      network.evaluate(x, y, &J, ws);
      ASSERT_EQ(J.rows(), network.outputs());
      ASSERT_EQ(J.cols(), 5);
      const double h = 1e-6;
      for (int i = 0; i < 5; ++i) {
        Eigen::VectorXd plus = x, minus = x, y_plus(network.outputs()), y_minus(network.outputs());
        plus[i] += h;
        minus[i] -= h;
        network.evaluate(plus, y_plus, nullptr, ws);
        network.evaluate(minus, y_minus, nullptr, ws);
        const Eigen::VectorXd numeric = (y_plus - y_minus) / (2.0 * h);
        EXPECT_LT((J.col(i) - numeric).cwiseAbs().maxCoeff(), 1e-7) << "input " << i;
      }
    }
  }
}

TEST(Mlp, BatchedEvaluationEqualsSingle) {
  const Mlp network = randomNetwork({5, 32, 32, 24}, 3);
  MlpWorkspace ws;
  Eigen::MatrixXd X = Eigen::MatrixXd::Random(5, 17);
  Eigen::MatrixXd Y;
  network.evaluateBatch(X, Y, ws);
  for (Eigen::Index k = 0; k < X.cols(); ++k) {
    Eigen::VectorXd y(network.outputs());
    network.evaluate(X.col(k), y, nullptr, ws);
    EXPECT_LT((Y.col(k) - y).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(Mlp, TanhInPlaceMatchesTheStandardTanh) {
  Eigen::MatrixXd x(1, 4003);
  for (Eigen::Index k = 0; k < 4001; ++k) x(0, k) = -20.0 + 0.01 * static_cast<double>(k);
  x(0, 4001) = 1e300;
  x(0, 4002) = -1e300;
  Eigen::MatrixXd y = x;
  tanhInPlace(y);
  for (Eigen::Index k = 0; k < x.cols(); ++k) {
    EXPECT_NEAR(y(0, k), std::tanh(x(0, k)), 1e-15) << "at " << x(0, k);
  }
}

TEST(Mlp, RejectsLayersThatDoNotChain) {
  std::vector<MlpLayer> layers = {{Eigen::MatrixXd::Ones(4, 5), Eigen::VectorXd::Zero(4)},
                                  {Eigen::MatrixXd::Ones(3, 6), Eigen::VectorXd::Zero(3)}};
  try {
    Mlp network(std::move(layers));
    FAIL() << "accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_STREQ(error.what(), "network layer 2 takes 6 inputs but the layer before gives 4");
  }
}

// y = (sin(2 x0) + x1^2, x0 x2 - 0.5 x1) on [-1, 1]^3.
TrainingSet smoothSet(int samples, std::uint64_t seed) {
  SplitMix64 rng(seed);
  TrainingSet set{Eigen::MatrixXd(3, samples), Eigen::MatrixXd(2, samples)};
  for (int k = 0; k < samples; ++k) {
    for (int i = 0; i < 3; ++i) set.inputs(i, k) = 2.0 * rng.uniform() - 1.0;
    const auto x = set.inputs.col(k);
    set.targets(0, k) = std::sin(2.0 * x[0]) + x[1] * x[1];
    set.targets(1, k) = x[0] * x[2] - 0.5 * x[1];
  }
  return set;
}

TEST(MlpTraining, RecoversASmoothFunction) {
  const TrainingSet train = smoothSet(2000, 1), validation = smoothSet(300, 2),
                    test = smoothSet(300, 3);
  const Eigen::MatrixXd metric = Eigen::MatrixXd::Identity(2, 2);
  TrainingOptions options;
  options.hidden = {16, 16};
  options.max_epochs = 300;
  const TrainingResult result = trainMlp(train, validation, metric, options);
  const double variance =
      metricLoss(Mlp({{Eigen::MatrixXd::Zero(2, 3), test.targets.rowwise().mean()}}), test, metric);
  const double loss = metricLoss(result.network, test, metric);
  EXPECT_LT(loss, 1e-3 * variance) << "test loss " << loss << " against the variance " << variance;
  EXPECT_GE(result.best_epoch, 1);
  EXPECT_LE(result.best_epoch, result.epochs);
}

// y = x0 x1 x2 x3 on [-1, 1]^4: zero mean and no term of lower order, so a network starts on the
// mean predictor's plateau and stays there for a few hundred epochs before it learns the product.
TrainingSet productSet(int samples, std::uint64_t seed) {
  SplitMix64 rng(seed);
  TrainingSet set{Eigen::MatrixXd(4, samples), Eigen::MatrixXd(1, samples)};
  for (int k = 0; k < samples; ++k) {
    for (int i = 0; i < 4; ++i) set.inputs(i, k) = 2.0 * rng.uniform() - 1.0;
    set.targets(0, k) = set.inputs.col(k).prod();
  }
  return set;
}

// The schedule this replaced (halve every patience / 4 epochs without a better validation loss,
// stop at patience from the same count) stopped all three on the plateau, at 1.02-1.07 times the
// variance (docs/cable.md, "The trainer's schedule").
TEST(MlpTraining, DefaultScheduleLeavesTheMeanPredictorsPlateau) {
  const TrainingSet train = productSet(512, 1), validation = productSet(128, 2),
                    test = productSet(128, 3);
  const Eigen::MatrixXd metric = Eigen::MatrixXd::Identity(1, 1);
  const double variance =
      metricLoss(Mlp({{Eigen::MatrixXd::Zero(1, 4), test.targets.rowwise().mean()}}), test, metric);
  for (std::uint64_t seed : {1, 2, 3}) {
    TrainingOptions options;
    options.hidden = {16};
    options.seed = seed;
    const TrainingResult result = trainMlp(train, validation, metric, options);
    const double loss = metricLoss(result.network, test, metric);
    EXPECT_LT(loss, 0.1 * variance)
        << "seed " << seed << ": test loss " << loss << " against the variance " << variance
        << " after " << result.epochs << " epochs (best " << result.best_epoch << ")";
  }
}

TEST(MlpTraining, RejectsAFloorAboveTheRate) {
  const TrainingSet set = smoothSet(10, 1);
  TrainingOptions options;
  options.min_learning_rate = 2.0 * options.learning_rate;
  try {
    trainMlp(set, set, Eigen::MatrixXd::Identity(2, 2), options);
    FAIL() << "accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_STREQ(error.what(),
                 "min_learning_rate must be positive and at most learning_rate, got 0.006000");
  }
}

TEST(MlpTraining, IsDeterministicForASeed) {
  const TrainingSet train = smoothSet(300, 1), validation = smoothSet(50, 2);
  TrainingOptions options;
  options.hidden = {8};
  options.max_epochs = 20;
  const Eigen::MatrixXd metric = Eigen::MatrixXd::Identity(2, 2);
  const TrainingResult a = trainMlp(train, validation, metric, options);
  const TrainingResult b = trainMlp(train, validation, metric, options);
  options.seed = 2;
  const TrainingResult c = trainMlp(train, validation, metric, options);
  EXPECT_TRUE(a.network.layers()[0].weights == b.network.layers()[0].weights);
  EXPECT_FALSE(a.network.layers()[0].weights == c.network.layers()[0].weights);
}

}  // namespace
}  // namespace cast::cable
