#include "cast/cable/mlp_training.hpp"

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

// The parameters of every layer with their Adam moments.
struct AdamState {
  std::vector<MlpLayer> first;
  std::vector<MlpLayer> second;
  long step = 0;
};

MlpLayer zerosLike(const MlpLayer& layer) {
  return {Eigen::MatrixXd::Zero(layer.weights.rows(), layer.weights.cols()),
          Eigen::VectorXd::Zero(layer.bias.size())};
}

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
  if (options.batch < 1) throw std::invalid_argument("batch must be at least 1");
  if (!(options.learning_rate > 0.0))
    throw std::invalid_argument("learning_rate must be positive, got " +
                                std::to_string(options.learning_rate));
  if (options.max_epochs < 1) throw std::invalid_argument("max_epochs must be at least 1");
  for (int width : options.hidden) {
    if (width < 1) throw std::invalid_argument("hidden layer widths must be at least 1");
  }

  // Glorot-uniform weights, zero biases.
  SplitMix64 rng(options.seed);
  std::vector<MlpLayer> layers;
  int fan_in = n_in;
  std::vector<int> widths = options.hidden;
  widths.push_back(n_out);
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
  AdamState adam;
  for (const MlpLayer& layer : layers) {
    adam.first.push_back(zerosLike(layer));
    adam.second.push_back(zerosLike(layer));
  }

  const Eigen::Index samples = train.inputs.cols();
  std::vector<Eigen::Index> order(samples);
  std::iota(order.begin(), order.end(), 0);
  const std::size_t depth = layers.size();
  std::vector<Eigen::MatrixXd> activation(depth);  // outputs of each layer for the batch
  std::vector<Eigen::MatrixXd> delta(depth);
  std::vector<MlpLayer> gradient;
  for (const MlpLayer& layer : layers) gradient.push_back(zerosLike(layer));
  Eigen::MatrixXd batch_in, batch_target;

  double rate = options.learning_rate;
  constexpr double kBeta1 = 0.9, kBeta2 = 0.999, kEpsilon = 1e-8;
  TrainingResult result{Mlp(layers), 0, 0, std::numeric_limits<double>::infinity()};
  int since_best = 0;
  const int decay_after = std::max(1, options.patience / 4);
  for (int epoch = 1; epoch <= options.max_epochs; ++epoch) {
    for (Eigen::Index i = samples - 1; i > 0; --i) {
      std::swap(order[i], order[rng.below(static_cast<std::uint64_t>(i) + 1)]);
    }
    double train_loss = 0.0;
    for (Eigen::Index start = 0; start < samples; start += options.batch) {
      const Eigen::Index count = std::min<Eigen::Index>(options.batch, samples - start);
      batch_in.resize(n_in, count);
      batch_target.resize(n_out, count);
      for (Eigen::Index k = 0; k < count; ++k) {
        batch_in.col(k) = train.inputs.col(order[start + k]);
        batch_target.col(k) = train.targets.col(order[start + k]);
      }
      for (std::size_t k = 0; k < depth; ++k) {
        activation[k].noalias() = layers[k].weights * (k == 0 ? batch_in : activation[k - 1]);
        activation[k].colwise() += layers[k].bias;
        if (k + 1 < depth) activation[k] = activation[k].array().tanh().matrix();
      }
      const Eigen::MatrixXd error = activation[depth - 1] - batch_target;
      delta[depth - 1].noalias() = metric * error;
      train_loss += (error.array() * delta[depth - 1].array()).sum();
      delta[depth - 1] *= 2.0 / static_cast<double>(count);
      for (std::size_t k = depth; k-- > 0;) {
        const Eigen::MatrixXd& input = k == 0 ? batch_in : activation[k - 1];
        gradient[k].weights.noalias() = delta[k] * input.transpose();
        gradient[k].bias = delta[k].rowwise().sum();
        if (k > 0) {
          delta[k - 1].noalias() = layers[k].weights.transpose() * delta[k];
          delta[k - 1].array() *= 1.0 - activation[k - 1].array().square();
        }
      }
      ++adam.step;
      const double correction1 = 1.0 - std::pow(kBeta1, static_cast<double>(adam.step));
      const double correction2 = 1.0 - std::pow(kBeta2, static_cast<double>(adam.step));
      auto update = [&](Eigen::Ref<Eigen::MatrixXd> value, Eigen::Ref<Eigen::MatrixXd> m,
                        Eigen::Ref<Eigen::MatrixXd> v, const Eigen::Ref<const Eigen::MatrixXd>& g) {
        m = kBeta1 * m + (1.0 - kBeta1) * g;
        v = kBeta2 * v + (1.0 - kBeta2) * g.cwiseAbs2();
        value.array() -=
            rate * (m.array() / correction1) / ((v.array() / correction2).sqrt() + kEpsilon);
      };
      for (std::size_t k = 0; k < depth; ++k) {
        update(layers[k].weights, adam.first[k].weights, adam.second[k].weights,
               gradient[k].weights);
        update(layers[k].bias, adam.first[k].bias, adam.second[k].bias, gradient[k].bias);
      }
    }
    train_loss /= static_cast<double>(samples);

    Mlp current(layers);
    const double validation_loss = metricLoss(current, validation, metric);
    result.epochs = epoch;
    if (validation_loss < result.best_validation_loss) {
      result.best_validation_loss = validation_loss;
      result.best_epoch = epoch;
      result.network = std::move(current);
      since_best = 0;
    } else {
      ++since_best;
      if (since_best % decay_after == 0) rate *= 0.5;
    }
    if (progress) progress({epoch, train_loss, validation_loss, result.best_validation_loss});
    if (since_best >= options.patience) break;
  }
  return result;
}

}  // namespace cast::cable
