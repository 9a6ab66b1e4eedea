#include "cast/cable/mlp_training.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

namespace cast::cable {

std::uint64_t SplitMix64::next() {
  std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

namespace {

void checkSet(const TrainingSet& set, const char* name) {
  if (set.inputs.cols() < 1 || set.inputs.cols() != set.targets.cols()) {
    throw std::invalid_argument(std::string(name) +
                                " set must have as many target columns as input columns, >= 1");
  }
}

void checkOptions(const TrainingOptions& options) {
  if (options.batch < 1) throw std::invalid_argument("batch must be at least 1");
  if (!(options.learning_rate > 0.0)) {
    throw std::invalid_argument("learning_rate must be positive, got " +
                                std::to_string(options.learning_rate));
  }
  if (!(options.min_learning_rate > 0.0) || !(options.min_learning_rate <= options.learning_rate)) {
    throw std::invalid_argument(
        "min_learning_rate must be positive and at most learning_rate, got " +
        std::to_string(options.min_learning_rate));
  }
  if (options.warmup_epochs < 0) throw std::invalid_argument("warmup_epochs must be at least 0");
  if (options.patience < 1) throw std::invalid_argument("patience must be at least 1");
  if (options.max_epochs < 1) throw std::invalid_argument("max_epochs must be at least 1");
  for (int width : options.hidden) {
    if (width < 1) throw std::invalid_argument("hidden layer widths must be at least 1");
  }
}

MlpLayer zerosLike(const MlpLayer& layer) {
  return {Eigen::MatrixXd::Zero(layer.weights.rows(), layer.weights.cols()),
          Eigen::VectorXd::Zero(layer.bias.size())};
}

// Glorot-uniform weights, zero biases, drawn column by column from `rng`.
std::vector<MlpLayer> glorotLayers(int n_in, const std::vector<int>& widths, SplitMix64& rng) {
  std::vector<MlpLayer> layers;
  int fan_in = n_in;
  for (int width : widths) {
    const double limit = std::sqrt(6.0 / (fan_in + width));
    MlpLayer layer{Eigen::MatrixXd(width, fan_in), Eigen::VectorXd::Zero(width)};
    for (Eigen::Index c = 0; c < layer.weights.cols(); ++c) {
      for (Eigen::Index r = 0; r < layer.weights.rows(); ++r) {
        layer.weights(r, c) = limit * (2.0 * rng.uniform() - 1.0);
      }
    }
    layers.push_back(std::move(layer));
    fan_in = width;
  }
  return layers;
}

// The header's schedule: a warm-up, `patience` epochs of its own for every rate, a floor.
class RateSchedule {
 public:
  explicit RateSchedule(const TrainingOptions& options)
      : rate_(options.learning_rate),
        floor_(options.min_learning_rate),
        warmup_(options.warmup_epochs),
        patience_(options.patience) {}

  double rate() const { return rate_; }

  /// After epoch `epoch` (from 1); false when training should stop.
  bool next(int epoch, bool improved) {
    if (improved || epoch <= warmup_) {
      stalled_ = 0;
      return true;
    }
    if (++stalled_ < patience_) return true;
    if (0.5 * rate_ < floor_) return false;
    rate_ *= 0.5;
    stalled_ = 0;
    return true;
  }

 private:
  double rate_;
  double floor_;
  int warmup_;
  int patience_;
  int stalled_ = 0;  // epochs after the warm-up since the last improvement or halving
};

// Minibatch Adam on the layers: the moments and the buffers of one batch.
class AdamEpochs {
 public:
  AdamEpochs(std::vector<MlpLayer> layers, const Eigen::MatrixXd& metric)
      : layers_(std::move(layers)), metric_(metric) {
    for (const MlpLayer& layer : layers_) {
      first_.push_back(zerosLike(layer));
      second_.push_back(zerosLike(layer));
      gradient_.push_back(zerosLike(layer));
    }
    activation_.resize(layers_.size());
    delta_.resize(layers_.size());
  }

  const std::vector<MlpLayer>& layers() const { return layers_; }

  /// One pass over `set` in `order`, `batch` samples a step; returns the mean training loss.
  double epoch(const TrainingSet& set, const std::vector<Eigen::Index>& order, int batch,
               double rate) {
    const auto samples = static_cast<Eigen::Index>(order.size());
    double loss = 0.0;
    for (Eigen::Index start = 0; start < samples; start += batch) {
      const Eigen::Index count = std::min<Eigen::Index>(batch, samples - start);
      batch_in_.resize(set.inputs.rows(), count);
      batch_target_.resize(set.targets.rows(), count);
      for (Eigen::Index k = 0; k < count; ++k) {
        batch_in_.col(k) = set.inputs.col(order[static_cast<std::size_t>(start + k)]);
        batch_target_.col(k) = set.targets.col(order[static_cast<std::size_t>(start + k)]);
      }
      loss += backPropagate();
      step(rate);
    }
    return loss / static_cast<double>(samples);
  }

 private:
  // The batch's summed loss; gradient_ becomes the gradient of its mean.
  double backPropagate() {
    const std::size_t depth = layers_.size();
    for (std::size_t k = 0; k < depth; ++k) {
      activation_[k].noalias() = layers_[k].weights * (k == 0 ? batch_in_ : activation_[k - 1]);
      activation_[k].colwise() += layers_[k].bias;
      if (k + 1 < depth) tanhInPlace(activation_[k]);
    }
    error_ = activation_[depth - 1] - batch_target_;
    delta_[depth - 1].noalias() = metric_ * error_;
    const double loss = (error_.array() * delta_[depth - 1].array()).sum();
    delta_[depth - 1] *= 2.0 / static_cast<double>(batch_in_.cols());
    for (std::size_t k = depth; k-- > 0;) {
      const Eigen::MatrixXd& input = k == 0 ? batch_in_ : activation_[k - 1];
      gradient_[k].weights.noalias() = delta_[k] * input.transpose();
      gradient_[k].bias = delta_[k].rowwise().sum();
      if (k > 0) {
        delta_[k - 1].noalias() = layers_[k].weights.transpose() * delta_[k];
        delta_[k - 1].array() *= 1.0 - activation_[k - 1].array().square();
      }
    }
    return loss;
  }

  // Kingma & Ba 2015, Algorithm 1: bias-corrected first and second moments.
  void step(double rate) {
    constexpr double kBeta1 = 0.9, kBeta2 = 0.999, kEpsilon = 1e-8;
    ++steps_;
    const double correction1 = 1.0 - std::pow(kBeta1, static_cast<double>(steps_));
    const double correction2 = 1.0 - std::pow(kBeta2, static_cast<double>(steps_));
    auto update = [&](Eigen::Ref<Eigen::MatrixXd> value, Eigen::Ref<Eigen::MatrixXd> m,
                      Eigen::Ref<Eigen::MatrixXd> v, const Eigen::Ref<const Eigen::MatrixXd>& g) {
      m = kBeta1 * m + (1.0 - kBeta1) * g;
      v = kBeta2 * v + (1.0 - kBeta2) * g.cwiseAbs2();
      value.array() -=
          rate * (m.array() / correction1) / ((v.array() / correction2).sqrt() + kEpsilon);
    };
    for (std::size_t k = 0; k < layers_.size(); ++k) {
      update(layers_[k].weights, first_[k].weights, second_[k].weights, gradient_[k].weights);
      update(layers_[k].bias, first_[k].bias, second_[k].bias, gradient_[k].bias);
    }
  }

  std::vector<MlpLayer> layers_;
  const Eigen::MatrixXd& metric_;
  std::vector<MlpLayer> first_, second_, gradient_;  // per layer
  long steps_ = 0;
  std::vector<Eigen::MatrixXd> activation_, delta_;  // per layer, for the batch
  Eigen::MatrixXd batch_in_, batch_target_, error_;
};

}  // namespace

double metricLoss(const Mlp& network, const TrainingSet& set, const Eigen::MatrixXd& metric) {
  MlpWorkspace ws;
  Eigen::MatrixXd predicted;
  network.evaluateBatch(set.inputs, predicted, ws);
  const Eigen::MatrixXd error = predicted - set.targets;
  return (error.array() * (metric * error).array()).sum() / static_cast<double>(set.inputs.cols());
}

TrainingResult trainMlp(const TrainingSet& train, const TrainingSet& validation,
                        const Eigen::MatrixXd& metric, const TrainingOptions& options,
                        const std::function<void(const TrainingProgress&)>& progress) {
  checkSet(train, "training");
  checkSet(validation, "validation");
  const int n_in = static_cast<int>(train.inputs.rows());
  const int n_out = static_cast<int>(train.targets.rows());
  if (validation.inputs.rows() != n_in || validation.targets.rows() != n_out) {
    throw std::invalid_argument("validation set sizes differ from the training set's");
  }
  if (metric.rows() != n_out || metric.cols() != n_out) {
    throw std::invalid_argument("output metric must be " + std::to_string(n_out) + " x " +
                                std::to_string(n_out));
  }
  checkOptions(options);

  SplitMix64 rng(options.seed);
  std::vector<int> widths = options.hidden;
  widths.push_back(n_out);
  AdamEpochs adam(glorotLayers(n_in, widths, rng), metric);
  std::vector<Eigen::Index> order(static_cast<std::size_t>(train.inputs.cols()));
  std::iota(order.begin(), order.end(), 0);
  RateSchedule schedule(options);
  TrainingResult result{Mlp(adam.layers()), 0, 0, std::numeric_limits<double>::infinity(),
                        schedule.rate()};
  for (int epoch = 1; epoch <= options.max_epochs; ++epoch) {
    for (std::size_t i = order.size() - 1; i > 0; --i) {
      std::swap(order[i], order[rng.below(static_cast<std::uint64_t>(i) + 1)]);
    }
    const double train_loss = adam.epoch(train, order, options.batch, schedule.rate());
    Mlp current(adam.layers());
    const double validation_loss = metricLoss(current, validation, metric);
    result.epochs = epoch;
    const bool improved = validation_loss < result.best_validation_loss;
    if (improved) {
      result.best_validation_loss = validation_loss;
      result.best_epoch = epoch;
      result.network = std::move(current);
    }
    const bool go_on = schedule.next(epoch, improved);
    result.final_learning_rate = schedule.rate();
    if (progress) {
      progress({epoch, train_loss, validation_loss, result.best_validation_loss, schedule.rate()});
    }
    if (!go_on) break;
  }
  return result;
}

}  // namespace cast::cable
