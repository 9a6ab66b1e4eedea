#include "cast/cable/mlp.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace cast::cable {

void tanhInPlace(Eigen::Ref<Eigen::MatrixXd> values) {
  values = 1.0 - 2.0 / ((2.0 * values.array()).exp() + 1.0);
}

namespace {

// out = W * J for a J of few columns (the inputs), one matrix-vector product per column: for
// these sizes (up to 64 x 64 times 64 x 5) that took 0.6-0.7 of the time of Eigen's blocked
// matrix product, which packs W on every call.
void multiplyByColumns(const Eigen::MatrixXd& W, const Eigen::MatrixXd& J, Eigen::MatrixXd& out) {
  out.resize(W.rows(), J.cols());
  for (Eigen::Index c = 0; c < J.cols(); ++c) out.col(c).noalias() = W * J.col(c);
}

}  // namespace

Mlp::Mlp(std::vector<MlpLayer> layers) : layers_(std::move(layers)) {
  if (layers_.empty()) throw std::invalid_argument("a network needs at least one layer");
  for (std::size_t k = 0; k < layers_.size(); ++k) {
    const MlpLayer& layer = layers_[k];
    const std::string name = "network layer " + std::to_string(k + 1);
    if (layer.weights.rows() < 1 || layer.weights.cols() < 1 ||
        layer.bias.size() != layer.weights.rows()) {
      throw std::invalid_argument(name + " has inconsistent weight and bias sizes");
    }
    if (k > 0 && layer.weights.cols() != layers_[k - 1].weights.rows()) {
      throw std::invalid_argument(name + " takes " + std::to_string(layer.weights.cols()) +
                                  " inputs but the layer before gives " +
                                  std::to_string(layers_[k - 1].weights.rows()));
    }
    if (!layer.weights.allFinite() || !layer.bias.allFinite()) {
      throw std::invalid_argument(name + " holds a non-finite value");
    }
  }
}

std::vector<int> Mlp::hiddenWidths() const {
  std::vector<int> widths;
  for (std::size_t k = 0; k + 1 < layers_.size(); ++k) {
    widths.push_back(static_cast<int>(layers_[k].weights.rows()));
  }
  return widths;
}

void Mlp::evaluate(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> y,
                   Eigen::MatrixXd* jacobian, MlpWorkspace& ws) const {
  const std::size_t hidden = layers_.size() - 1;
  ws.activations.resize(hidden);
  if (jacobian != nullptr) ws.jacobians.resize(hidden);
  const Eigen::VectorXd* input = nullptr;
  for (std::size_t k = 0; k < hidden; ++k) {
    const MlpLayer& layer = layers_[k];
    Eigen::VectorXd& h = ws.activations[k];
    if (k == 0) {
      h.noalias() = layer.weights * x;
    } else {
      h.noalias() = layer.weights * *input;
    }
    h += layer.bias;
    tanhInPlace(h);
    if (jacobian != nullptr) {
      // d h_k / d x = diag(1 - h_k^2) W_k d h_k-1 / d x
      Eigen::MatrixXd& J = ws.jacobians[k];
      if (k == 0) {
        J = layer.weights;
      } else {
        multiplyByColumns(layer.weights, ws.jacobians[k - 1], J);
      }
      J.array().colwise() *= (1.0 - h.array().square());
    }
    input = &h;
  }
  const MlpLayer& last = layers_.back();
  if (hidden == 0) {
    y.noalias() = last.weights * x;
  } else {
    y.noalias() = last.weights * *input;
  }
  y += last.bias;
  if (jacobian != nullptr) {
    if (hidden == 0) {
      *jacobian = last.weights;
    } else {
      multiplyByColumns(last.weights, ws.jacobians[hidden - 1], *jacobian);
    }
  }
}

void Mlp::evaluateBatch(const Eigen::MatrixXd& X, Eigen::MatrixXd& Y, MlpWorkspace& ws) const {
  const std::size_t hidden = layers_.size() - 1;
  ws.batch.resize(hidden);
  Y.resize(outputs(), X.cols());
  for (Eigen::Index start = 0; start < X.cols(); start += kBatchBlock) {
    const Eigen::Index count = std::min(kBatchBlock, X.cols() - start);
    const auto block = X.middleCols(start, count);
    for (std::size_t k = 0; k < hidden; ++k) {
      Eigen::MatrixXd& H = ws.batch[k];
      H.resize(layers_[k].weights.rows(), count);
      if (k == 0) {
        H.noalias() = layers_[k].weights * block;
      } else {
        H.noalias() = layers_[k].weights * ws.batch[k - 1];
      }
      H.colwise() += layers_[k].bias;
      tanhInPlace(H);
    }
    auto out = Y.middleCols(start, count);
    if (hidden == 0) {
      out.noalias() = layers_.back().weights * block;
    } else {
      out.noalias() = layers_.back().weights * ws.batch[hidden - 1];
    }
    out.colwise() += layers_.back().bias;
  }
}

}  // namespace cast::cable
