#pragma once
// A small multilayer perceptron: tanh hidden layers and a linear output layer,
//   h_0 = x,  h_k = tanh(W_k h_k-1 + b_k) (k < L),  y = W_L h_L-1 + b_L.
// tanh rather than ReLU: the cable factors differentiate the prediction, and a smooth network
// gives Jacobians that change continuously with the configuration.
//
// Thread-safety: an Mlp is immutable after construction; all working memory lives in an
// MlpWorkspace, one per thread.

#include <Eigen/Core>

#include <vector>

namespace cast::cable {

struct MlpLayer {
  Eigen::MatrixXd weights;  ///< outputs x inputs
  Eigen::VectorXd bias;     ///< outputs
};

class Mlp;
class CableModel;

/// Per-thread memory of Mlp::evaluate (and CableModel::residuals); sized on first use, no
/// allocation afterwards.
class MlpWorkspace {
 private:
  friend class Mlp;
  friend class CableModel;
  Eigen::VectorXd input;  // CableModel::residuals: the scaled inputs
  std::vector<Eigen::VectorXd> activations;
  std::vector<Eigen::MatrixXd> jacobians;
  std::vector<Eigen::MatrixXd> batch;
};

class Mlp {
 public:
  /// @throws std::invalid_argument when the layers are empty, do not chain (each layer's inputs
  /// equal the previous outputs) or hold a non-finite value.
  explicit Mlp(std::vector<MlpLayer> layers);

  int inputs() const { return static_cast<int>(layers_.front().weights.cols()); }
  int outputs() const { return static_cast<int>(layers_.back().weights.rows()); }
  /// Widths of the hidden layers, input side first.
  std::vector<int> hiddenWidths() const;
  const std::vector<MlpLayer>& layers() const { return layers_; }

  /// y = f(x); and dy/dx (outputs x inputs) when `jacobian` is not null.
  /// @pre x has inputs() entries, y has outputs().
  void evaluate(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> y,
                Eigen::MatrixXd* jacobian, MlpWorkspace& ws) const;

  /// Y = f(X) column by column, X inputs x B, Y outputs x B (resized).
  void evaluateBatch(const Eigen::MatrixXd& X, Eigen::MatrixXd& Y, MlpWorkspace& ws) const;

 private:
  std::vector<MlpLayer> layers_;
};

}  // namespace cast::cable
