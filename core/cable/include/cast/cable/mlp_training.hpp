#pragma once
// Training of an Mlp by minibatch Adam (Kingma & Ba 2015, Algorithm 1) on a quadratic loss with
// an output metric M (SPD, outputs x outputs):
//   loss = mean over samples of (f(x) - y)^T M (f(x) - y).
// With M = G (x) I_3, G = W^T W / n for the Chebyshev weights W at the chain's n points, the loss
// is the mean squared distance of points along the cable, the figure the ablation reports.
//
// When to lower the rate and stop (docs/cable.md, "The trainer's schedule", has the measurements):
//  - the weights kept are those of the epoch with the lowest validation loss (strict '<');
//  - warm-up: for the first `warmup_epochs` nothing is counted. A network can sit near the mean
//    predictor for hundreds of epochs at the full rate before it leaves that plateau, and the
//    validation loss of its first epochs is often lower than the plateau's by noise alone;
//  - per-rate patience: after the warm-up, `patience` epochs in a row without a better
//    validation loss halve the rate, and the count starts again at the new rate (an improvement
//    also restarts it), so every rate gets `patience` epochs of its own;
//  - the rate never halves below `min_learning_rate`: a stall at the smallest rate stops
//    training, as does `max_epochs`.
// The rule this replaced counted halvings and stopping from one counter (halve every
// patience / 4 epochs without a better loss, stop at patience): it halved through the mean
// predictor's plateau and stopped there.
// Deterministic for a seed: weight initialization (Glorot uniform) and shuffling use our own
// generator arithmetic, not the standard distributions, so results agree across libraries.

#include "cast/cable/mlp.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <vector>

namespace cast::cable {

struct TrainingOptions {
  std::vector<int> hidden = {32, 32};  ///< the ablation's choice (docs/cable.md)
  int batch = 64;
  double learning_rate = 3e-3;      ///< Adam's step size at the start
  double min_learning_rate = 1e-4;  ///< the rate halves while it stays at or above this
  int warmup_epochs = 500;          ///< epochs before the patience counts
  int patience = 250;  ///< epochs at one rate without a better validation loss before it halves
  int max_epochs = 6000;
  std::uint64_t seed = 1;
};

struct TrainingSet {
  Eigen::MatrixXd inputs;   ///< inputs x samples (already scaled)
  Eigen::MatrixXd targets;  ///< outputs x samples
};

struct TrainingProgress {
  int epoch = 0;
  double train_loss = 0.0;
  double validation_loss = 0.0;
  double best_validation_loss = 0.0;
  double learning_rate = 0.0;  ///< the rate the next epoch uses
};

struct TrainingResult {
  Mlp network;
  int epochs = 0;      ///< epochs run
  int best_epoch = 0;  ///< the epoch whose weights were kept
  double best_validation_loss = 0.0;
  double final_learning_rate = 0.0;
};

/// Trains a network of `options.hidden` widths from train.inputs to train.targets.
/// `progress` (may be empty) is called after every epoch.
/// @throws std::invalid_argument when the sets are empty or disagree in sizes, the metric is not
/// outputs x outputs, or an option is out of range (names it).
TrainingResult trainMlp(const TrainingSet& train, const TrainingSet& validation,
                        const Eigen::MatrixXd& metric, const TrainingOptions& options,
                        const std::function<void(const TrainingProgress&)>& progress = {});

/// The loss above of `network` on `set`.
double metricLoss(const Mlp& network, const TrainingSet& set, const Eigen::MatrixXd& metric);

/// A splitmix64 generator: the same stream on every platform.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next();
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Uniform in [0, n).
  std::uint64_t below(std::uint64_t n) { return next() % n; }

 private:
  std::uint64_t state_;
};

}  // namespace cast::cable
