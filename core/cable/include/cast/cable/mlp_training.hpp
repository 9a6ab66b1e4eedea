#pragma once
// Training of an Mlp by minibatch Adam (Kingma & Ba 2015, Algorithm 1) on a quadratic loss with
// an output metric M (SPD, outputs x outputs):
//   loss = mean over samples of (f(x) - y)^T M (f(x) - y).
// With M = G (x) I_3, G = W^T W / n for the Chebyshev weights W at the chain's n points, the loss
// is the mean squared distance of points along the cable, the figure the ablation reports.
// Early stopping on a validation set keeps the best weights; the learning rate halves when the
// validation loss has not improved for `patience / 4` epochs.
// Deterministic for a seed: weight initialization (Glorot uniform) and shuffling use our own
// generator arithmetic, not the standard distributions, so results agree across libraries.

#include "cast/cable/mlp.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <vector>

namespace cast::cable {

struct TrainingOptions {
  std::vector<int> hidden = {64, 64};
  int batch = 64;
  double learning_rate = 3e-3;
  int max_epochs = 1500;
  int patience = 120;  ///< epochs without a better validation loss before stopping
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
};

struct TrainingResult {
  Mlp network;
  int epochs = 0;      ///< epochs run
  int best_epoch = 0;  ///< the epoch whose weights were kept
  double best_validation_loss = 0.0;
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
