#include "cast/cable/cable_training.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cast::cable {
namespace {

CurveErrors summarize(std::vector<double>& distances) {
  CurveErrors errors;
  if (distances.empty()) return errors;
  double sum = 0.0;
  for (double d : distances) sum += d * d;
  errors.rmse_m = std::sqrt(sum / static_cast<double>(distances.size()));
  std::sort(distances.begin(), distances.end());
  const auto index =
      static_cast<std::size_t>(std::ceil(0.99 * static_cast<double>(distances.size()))) - 1;
  errors.p99_m = distances[std::min(index, distances.size() - 1)];
  errors.max_m = distances.back();
  return errors;
}

// Distances of every chain point from the curve of `rho` (3 x (N-2)).
void appendDistances(const Eigen::MatrixXd& W, const Eigen::Matrix3Xd& chain,
                     const Eigen::Matrix3Xd& rho, std::vector<double>& out) {
  const Eigen::Index n = chain.cols();
  const Eigen::Matrix3Xd offsets = rho * W.transpose();
  for (Eigen::Index k = 0; k < n; ++k) {
    const double s = static_cast<double>(k) / static_cast<double>(n - 1);
    const Eigen::Vector3d predicted =
        (1.0 - s) * chain.col(0) + s * chain.col(n - 1) + offsets.col(k);
    out.push_back((predicted - chain.col(k)).norm());
  }
}

Eigen::MatrixXd gather(const Eigen::MatrixXd& columns, const std::vector<int>& samples) {
  Eigen::MatrixXd out(columns.rows(), static_cast<Eigen::Index>(samples.size()));
  for (std::size_t k = 0; k < samples.size(); ++k)
    out.col(static_cast<Eigen::Index>(k)) = columns.col(samples[k]);
  return out;
}

}  // namespace

DatasetSplit splitDataset(const CableDataset& data, std::uint64_t seed) {
  std::vector<int> order;
  for (int k = 0; k < data.samples(); ++k) {
    if (data.rested[k]) order.push_back(k);
  }
  const int samples = static_cast<int>(order.size());
  if (samples < 3) throw std::invalid_argument("training needs at least 3 rested samples");
  SplitMix64 rng(seed ^ 0x5eed5eed5eedULL);
  for (int i = samples - 1; i > 0; --i) {
    std::swap(order[i], order[rng.below(static_cast<std::uint64_t>(i) + 1)]);
  }
  const int held_out = std::max(1, samples / 10);
  DatasetSplit split;
  split.validation.assign(order.begin(), order.begin() + held_out);
  split.test.assign(order.begin() + held_out, order.begin() + 2 * held_out);
  split.train.assign(order.begin() + 2 * held_out, order.end());
  for (auto* part : {&split.train, &split.validation, &split.test})
    std::sort(part->begin(), part->end());
  return split;
}

CurveErrors curveErrors(const CableModel& model, const CableDataset& data,
                        const std::vector<int>& samples) {
  if (data.nodes != model.basis().nodes() ||
      data.inputs.rows() != static_cast<Eigen::Index>(model.inputNames().size())) {
    throw std::invalid_argument("the data's inputs or nodes differ from the model's");
  }
  const Eigen::MatrixXd W = model.basis().interiorWeightMatrix(data.particles);
  MlpWorkspace ws;
  Eigen::MatrixXd scaled(data.inputs.rows(), static_cast<Eigen::Index>(samples.size()));
  for (std::size_t k = 0; k < samples.size(); ++k) {
    scaled.col(static_cast<Eigen::Index>(k)) = model.scaled(data.inputs.col(samples[k]));
  }
  Eigen::MatrixXd predicted;
  model.network(0).evaluateBatch(scaled, predicted, ws);
  std::vector<double> distances;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const Eigen::Map<const Eigen::Matrix3Xd> rho(predicted.col(static_cast<Eigen::Index>(k)).data(),
                                                 3, model.basis().interiorNodes());
    appendDistances(W, data.chains[samples[k]], rho, distances);
  }
  return summarize(distances);
}

CurveErrors fitErrors(const CableDataset& data, const std::vector<int>& samples) {
  const Eigen::MatrixXd W = ChebyshevBasis(data.nodes).interiorWeightMatrix(data.particles);
  std::vector<double> distances;
  for (int k : samples) appendDistances(W, data.chains[k], data.residuals[k], distances);
  return summarize(distances);
}

CableModel trainCableModel(const CableDataset& data, const std::string& data_fingerprint,
                           const robot::RobotModel& robot, const TrainingOptions& options,
                           const std::function<void(const TrainingProgress&)>& progress) {
  if (data.robot != robot.name()) {
    throw std::invalid_argument("the data is of robot '" + data.robot + "', not '" + robot.name() +
                                "'");
  }
  const robot::Cable* cable = nullptr;
  for (const robot::Cable& c : robot.cables()) {
    if (c.name == data.cable) cable = &c;
  }
  if (cable == nullptr)
    throw std::invalid_argument(robot.name() + " has no cable '" + data.cable + "'");
  const auto n_in = static_cast<Eigen::Index>(cable->inputs.size());
  if (static_cast<Eigen::Index>(data.input_names.size()) != n_in) {
    throw std::invalid_argument("the data's inputs differ from cable '" + cable->name + "'");
  }
  Eigen::VectorXd lower(n_in), upper(n_in);
  for (Eigen::Index i = 0; i < n_in; ++i) {
    const robot::Joint& joint = robot.actuatedJoint(cable->inputs[i]);
    if (joint.name != data.input_names[i]) {
      throw std::invalid_argument("the data's input " + std::to_string(i + 1) + " is '" +
                                  data.input_names[i] + "', cable '" + cable->name + "' has '" +
                                  joint.name + "'");
    }
    lower[i] = joint.limits.lower;
    upper[i] = joint.limits.upper;
  }

  const DatasetSplit split = splitDataset(data, options.seed);
  const ChebyshevBasis basis(data.nodes);
  const int outputs = 3 * basis.interiorNodes();
  Eigen::MatrixXd targets(outputs, data.samples());
  for (int k = 0; k < data.samples(); ++k) {
    targets.col(k) = Eigen::Map<const Eigen::VectorXd>(data.residuals[k].data(), outputs);
  }
  const Eigen::VectorXd scale = 2.0 / (upper - lower).array();
  Eigen::MatrixXd scaled = (scale.asDiagonal() * (data.inputs.colwise() - lower)).array() - 1.0;
  const Eigen::MatrixXd W = basis.interiorWeightMatrix(data.particles);
  const Eigen::MatrixXd G = W.transpose() * W / static_cast<double>(data.particles);
  Eigen::MatrixXd metric = Eigen::MatrixXd::Zero(outputs, outputs);
  for (int a = 0; a < basis.interiorNodes(); ++a) {
    for (int b = 0; b < basis.interiorNodes(); ++b) {
      metric.block<3, 3>(3 * a, 3 * b) = G(a, b) * Eigen::Matrix3d::Identity();
    }
  }

  const TrainingSet train{gather(scaled, split.train), gather(targets, split.train)};
  const TrainingSet validation{gather(scaled, split.validation), gather(targets, split.validation)};
  const TrainingResult trained = trainMlp(train, validation, metric, options, progress);

  CableModelFigures figures;
  figures.data_fingerprint = data_fingerprint;
  figures.train_samples = static_cast<int>(split.train.size());
  figures.validation_samples = static_cast<int>(split.validation.size());
  figures.test_samples = static_cast<int>(split.test.size());
  figures.seed = options.seed;
  figures.epochs = trained.epochs;
  figures.best_epoch = trained.best_epoch;
  CableModel model(robot.name(), cable->name, data.input_names, lower, upper, data.nodes,
                   {trained.network}, figures);
  const CurveErrors on_train = curveErrors(model, data, split.train);
  const CurveErrors on_test = curveErrors(model, data, split.test);
  figures.train_rmse_m = on_train.rmse_m;
  figures.test_rmse_m = on_test.rmse_m;
  figures.test_p99_m = on_test.p99_m;
  figures.test_max_m = on_test.max_m;
  figures.fit_rmse_m = fitErrors(data, split.test).rmse_m;
  return CableModel(robot.name(), cable->name, data.input_names, lower, upper, data.nodes,
                    {trained.network}, figures);
}

CableModel combineBranches(const std::vector<CableModel>& models) {
  if (models.empty()) throw std::invalid_argument("no branch to combine");
  const CableModel& first = models.front();
  CableModelFigures figures = first.figures();
  std::vector<Mlp> networks;
  for (const CableModel& model : models) {
    if (model.robot() != first.robot() || model.cable() != first.cable() ||
        model.inputNames() != first.inputNames() ||
        model.basis().nodes() != first.basis().nodes()) {
      throw std::invalid_argument("the branches are models of different cables or inputs");
    }
    const CableModelFigures& f = model.figures();
    if (&model != &first) figures.data_fingerprint += "+" + f.data_fingerprint;
    figures.epochs = std::max(figures.epochs, f.epochs);
    figures.best_epoch = std::max(figures.best_epoch, f.best_epoch);
    figures.train_rmse_m = std::max(figures.train_rmse_m, f.train_rmse_m);
    figures.test_rmse_m = std::max(figures.test_rmse_m, f.test_rmse_m);
    figures.test_p99_m = std::max(figures.test_p99_m, f.test_p99_m);
    figures.test_max_m = std::max(figures.test_max_m, f.test_max_m);
    figures.fit_rmse_m = std::max(figures.fit_rmse_m, f.fit_rmse_m);
    for (int b = 0; b < model.branches(); ++b) networks.push_back(model.network(b));
  }
  return CableModel(first.robot(), first.cable(), first.inputNames(), first.inputLower(),
                    first.inputUpper(), first.basis().nodes(), std::move(networks), figures);
}

}  // namespace cast::cable
