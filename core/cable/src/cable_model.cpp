#include "cast/cable/cable_model.hpp"

#include "cast/cable/cable_envelope.hpp"

#include "cast/cable/cable_dataset.hpp"
#include "text_file.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace cast::cable {
namespace {

constexpr const char* kMagic = "cast-cable-model";
constexpr int kVersion = 2;

using text_file::LineReader;

Eigen::VectorXd toVector(const std::vector<double>& values) {
  return Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
}

}  // namespace

CableModel::CableModel(std::string robot, std::string cable, std::vector<std::string> input_names,
                       Eigen::VectorXd input_lower, Eigen::VectorXd input_upper, int nodes,
                       std::vector<Mlp> branches, CableModelFigures figures)
    : robot_(std::move(robot)),
      cable_(std::move(cable)),
      input_names_(std::move(input_names)),
      lower_(std::move(input_lower)),
      upper_(std::move(input_upper)),
      basis_(nodes),
      branches_(std::move(branches)),
      figures_(std::move(figures)) {
  if (branches_.empty()) throw std::invalid_argument("cable model '" + cable_ + "': no branch");
  const auto inputs = static_cast<Eigen::Index>(input_names_.size());
  if (lower_.size() != inputs || upper_.size() != inputs) {
    throw std::invalid_argument("cable model '" + cable_ + "': " + std::to_string(inputs) +
                                " inputs, but the limits disagree");
  }
  if (!((upper_ - lower_).array() > 0.0).all()) {
    throw std::invalid_argument("cable model '" + cable_ +
                                "': every input_upper must exceed its input_lower");
  }
  for (const Mlp& network : branches_) {
    if (network.inputs() != inputs) {
      throw std::invalid_argument("cable model '" + cable_ + "': " + std::to_string(inputs) +
                                  " inputs, but a network takes " +
                                  std::to_string(network.inputs()));
    }
    if (network.outputs() != 3 * basis_.interiorNodes()) {
      throw std::invalid_argument("cable model '" + cable_ + "': the network gives " +
                                  std::to_string(network.outputs()) + " outputs, " +
                                  std::to_string(basis_.nodes()) + " nodes need " +
                                  std::to_string(3 * basis_.interiorNodes()));
    }
    if (network.hiddenWidths() != branches_.front().hiddenWidths()) {
      throw std::invalid_argument("cable model '" + cable_ +
                                  "': the branches have different hidden layers");
    }
  }
  scale_ = 2.0 / (upper_ - lower_).array();
  for (const Mlp& network : branches_) {
    double bound = 1.0;
    for (const MlpLayer& layer : network.layers()) {
      const Eigen::MatrixXd& W = layer.weights;
      const Eigen::MatrixXd gram = W.rows() < W.cols() ? Eigen::MatrixXd(W * W.transpose())
                                                       : Eigen::MatrixXd(W.transpose() * W);
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(gram, Eigen::EigenvaluesOnly);
      // The largest singular value, rounded up past the solver's round-off.
      bound *= std::sqrt(std::max(eigen.eigenvalues().maxCoeff(), 0.0)) * (1.0 + 1e-9) + 1e-12;
    }
    lipschitz_.push_back(bound);
  }
}

Eigen::VectorXd CableModel::scaled(const Eigen::Ref<const Eigen::VectorXd>& inputs) const {
  return (scale_.array() * (inputs - lower_).array() - 1.0).matrix();
}

void CableModel::residuals(int branch, const Eigen::Ref<const Eigen::VectorXd>& inputs,
                           Eigen::Ref<Eigen::VectorXd> rho, Eigen::MatrixXd* jacobian,
                           MlpWorkspace& ws) const {
  ws.input = (scale_.array() * (inputs - lower_).array() - 1.0).matrix();  // as scaled()
  network(branch).evaluate(ws.input, rho, jacobian, ws);
  if (jacobian != nullptr) *jacobian = *jacobian * scale_.asDiagonal();
}

Eigen::Matrix3Xd predictedCurve(const CableModel& model, const robot::Cable& cable,
                                const robot::KinematicsWorkspace& ws, const Eigen::VectorXd& q,
                                int branch, int samples, MlpWorkspace& mlp) {
  if (samples < 2) {
    throw std::invalid_argument("predictedCurve: samples must be >= 2, got " +
                                std::to_string(samples));
  }
  if (branch < 0 || branch >= model.branches()) {
    throw std::invalid_argument("predictedCurve: branch " + std::to_string(branch) +
                                " out of range: '" + model.cable() + "' has " +
                                std::to_string(model.branches()));
  }
  Eigen::VectorXd inputs(static_cast<Eigen::Index>(cable.inputs.size()));
  for (std::size_t k = 0; k < cable.inputs.size(); ++k) {
    inputs[static_cast<Eigen::Index>(k)] = q[cable.inputs[k]];
  }
  const int interior = model.basis().interiorNodes();
  Eigen::VectorXd rho(3 * interior);
  model.residuals(branch, inputs, rho, nullptr, mlp);
  const Eigen::Matrix3Xd residuals = Eigen::Map<const Eigen::Matrix3Xd>(rho.data(), 3, interior);
  const Eigen::Isometry3d& X_WF = ws.X_WL(cable.frame_link);
  const Eigen::Isometry3d X_FW = X_WF.inverse();
  const Eigen::Vector3d p_a = X_FW * (ws.X_WL(cable.link_a) * cable.p_a);
  const Eigen::Vector3d p_b = X_FW * (ws.X_WL(cable.link_b) * cable.p_b);
  return X_WF * curvePoints(model.basis(), p_a, p_b, residuals, samples);
}

void writeCableModel(const std::filesystem::path& file, const CableModel& model) {
  text_file::writeAtomically(file, [&](std::ostream& out) {
    const CableModelFigures& f = model.figures();
    out << kMagic << " " << kVersion << "\nrobot " << model.robot() << "\ncable " << model.cable()
        << "\ninputs";
    for (const std::string& name : model.inputNames()) out << " " << name;
    out << std::setprecision(17) << "\ninput_lower";
    for (double v : model.inputLower()) out << " " << v;
    out << "\ninput_upper";
    for (double v : model.inputUpper()) out << " " << v;
    out << "\nnodes " << model.basis().nodes() << "\nhidden";
    for (int width : model.network(0).hiddenWidths()) out << " " << width;
    out << "\nactivation tanh\ndata " << f.data_fingerprint << "\nsamples " << f.train_samples
        << " " << f.validation_samples << " " << f.test_samples << "\nseed " << f.seed
        << "\nepochs " << f.epochs << " " << f.best_epoch << "\ntrain_rmse_m " << f.train_rmse_m
        << "\ntest_rmse_m " << f.test_rmse_m << "\ntest_p99_m " << f.test_p99_m << "\ntest_max_m "
        << f.test_max_m << "\nfit_rmse_m " << f.fit_rmse_m << "\nbranches " << model.branches()
        << "\n";
    for (int branch = 0; branch < model.branches(); ++branch) {
      for (const MlpLayer& layer : model.network(branch).layers()) {
        out << "layer " << layer.weights.rows() << " " << layer.weights.cols() << "\n";
        for (Eigen::Index r = 0; r < layer.weights.rows(); ++r) {
          for (Eigen::Index c = 0; c < layer.weights.cols(); ++c) {
            out << (c == 0 ? "" : " ") << layer.weights(r, c);
          }
          out << "\n";
        }
        out << "bias";
        for (double v : layer.bias) out << " " << v;
        out << "\n";
      }
    }
  });
}

CableModel readCableModel(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw CableFileError("cannot read cable model " + file.string());
  LineReader reader(in, file);
  const int version = reader.value<int>(kMagic);
  if (version != 1 && version != kVersion) {
    reader.fail("unsupported cable model version (this build reads versions 1 and 2)");
  }
  const std::string robot = reader.value<std::string>("robot");
  const std::string cable = reader.value<std::string>("cable");
  std::vector<std::string> inputs;
  {
    std::istringstream fields = reader.next("inputs");
    for (std::string name; fields >> name;) inputs.push_back(name);
    if (inputs.empty()) reader.fail("'inputs' names no joint");
  }
  std::istringstream lower_fields = reader.next("input_lower");
  const Eigen::VectorXd lower =
      toVector(reader.values<double>(lower_fields, inputs.size(), "input_lower"));
  std::istringstream upper_fields = reader.next("input_upper");
  const Eigen::VectorXd upper =
      toVector(reader.values<double>(upper_fields, inputs.size(), "input_upper"));
  const int nodes = reader.value<int>("nodes");
  if (nodes < 3 || nodes > 64) reader.fail("nodes must be between 3 and 64");
  std::vector<int> hidden;
  {
    std::istringstream fields = reader.next("hidden");
    for (int width; fields >> width;) {
      if (width < 1 || width > 4096) reader.fail("hidden widths must be between 1 and 4096");
      hidden.push_back(width);
    }
  }
  if (reader.value<std::string>("activation") != "tanh") reader.fail("activation must be tanh");
  CableModelFigures figures;
  figures.data_fingerprint = reader.value<std::string>("data");
  {
    std::istringstream fields = reader.next("samples");
    const std::vector<int> counts = reader.values<int>(fields, 3, "samples");
    figures.train_samples = counts[0];
    figures.validation_samples = counts[1];
    figures.test_samples = counts[2];
  }
  figures.seed = reader.value<std::uint64_t>("seed");
  {
    std::istringstream fields = reader.next("epochs");
    const std::vector<int> epochs = reader.values<int>(fields, 2, "epochs");
    figures.epochs = epochs[0];
    figures.best_epoch = epochs[1];
  }
  figures.train_rmse_m = reader.value<double>("train_rmse_m");
  figures.test_rmse_m = reader.value<double>("test_rmse_m");
  figures.test_p99_m = reader.value<double>("test_p99_m");
  figures.test_max_m = reader.value<double>("test_max_m");
  figures.fit_rmse_m = reader.value<double>("fit_rmse_m");
  for (double v : {figures.test_rmse_m, figures.test_p99_m, figures.test_max_m}) {
    if (!std::isfinite(v) || v < 0.0) reader.fail("validation errors must be finite and >= 0");
  }

  const int branches = version == 1 ? 1 : reader.value<int>("branches");
  if (branches < 1 || branches > 8) reader.fail("branches must be between 1 and 8");
  std::vector<Mlp> networks;
  for (int branch = 0; branch < branches; ++branch) {
    std::vector<MlpLayer> layers;
    Eigen::Index fan_in = static_cast<Eigen::Index>(inputs.size());
    std::vector<int> widths = hidden;
    widths.push_back(3 * (nodes - 2));
    for (int width : widths) {
      std::istringstream fields = reader.next("layer");
      const std::vector<Eigen::Index> shape = reader.values<Eigen::Index>(fields, 2, "layer");
      if (shape[0] != width || shape[1] != fan_in) {
        reader.fail("layer must be " + std::to_string(width) + " x " + std::to_string(fan_in));
      }
      MlpLayer layer{Eigen::MatrixXd(width, fan_in), Eigen::VectorXd(width)};
      for (Eigen::Index r = 0; r < width; ++r) {
        std::istringstream row = reader.plain();
        const std::vector<double> values =
            reader.values<double>(row, static_cast<std::size_t>(fan_in), "weights");
        layer.weights.row(r) = toVector(values).transpose();
      }
      std::istringstream bias = reader.next("bias");
      layer.bias = toVector(reader.values<double>(bias, static_cast<std::size_t>(width), "bias"));
      layers.push_back(std::move(layer));
      fan_in = width;
    }
    networks.emplace_back(std::move(layers));
  }
  try {
    return CableModel(robot, cable, inputs, lower, upper, nodes, std::move(networks), figures);
  } catch (const std::invalid_argument& error) {
    throw CableFileError(file.string() + ": " + error.what());
  }
}

CableModels loadCableModels(const robot::RobotModel& robot, const std::filesystem::path& dir) {
  CableModels models;
  bool enveloped = false;
  for (const robot::Cable& cable : robot.cables()) {
    if (cable.model != robot::Cable::Model::kCurve) {
      models.curves.push_back(nullptr);
      enveloped = true;
      continue;
    }
    const std::filesystem::path file = dir / (cable.name + ".cable");
    auto model = std::make_shared<const CableModel>(readCableModel(file));
    if (model->cable() != cable.name || model->robot() != robot.name()) {
      throw CableFileError(file.string() + ": a model of '" + model->robot() + "' cable '" +
                           model->cable() + "', expected '" + robot.name() + "' cable '" +
                           cable.name + "'");
    }
    bool same = model->inputNames().size() == cable.inputs.size();
    for (std::size_t k = 0; same && k < cable.inputs.size(); ++k) {
      same = model->inputNames()[k] == robot.actuatedJoint(cable.inputs[k]).name;
    }
    if (!same) {
      throw CableFileError(file.string() + ": its inputs differ from cable '" + cable.name +
                           "' of the URDF");
    }
    models.curves.push_back(std::move(model));
  }
  if (enveloped) {
    // loadCableEnvelopes keeps cables() order, leaving out the curve cables.
    std::vector<CableEnvelope> envelopes = loadCableEnvelopes(robot, dir);
    std::size_t next = 0;
    for (const robot::Cable& cable : robot.cables()) {
      models.envelopes.push_back(cable.model == robot::Cable::Model::kEnvelope
                                     ? std::make_shared<const CableEnvelope>(
                                           std::move(envelopes.at(next++)))
                                     : nullptr);
    }
  }
  return models;
}

std::shared_ptr<const CableModels> findCableModels(const robot::RobotModel& robot,
                                                   const std::filesystem::path& dir) {
  std::filesystem::path present, missing;
  for (const robot::Cable& cable : robot.cables()) {
    if (cable.model != robot::Cable::Model::kCurve) continue;
    const std::filesystem::path file = dir / (cable.name + ".cable");
    (std::filesystem::exists(file) ? present : missing) = file;
  }
  if (present.empty()) return nullptr;
  if (!missing.empty()) {
    throw CableFileError("cable model " + missing.string() + " is missing while " +
                         present.string() +
                         " exists: the planner needs every curve cable's "
                         "model or none");
  }
  return std::make_shared<const CableModels>(loadCableModels(robot, dir));
}

}  // namespace cast::cable
