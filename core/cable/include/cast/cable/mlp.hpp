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

/// tanh of every coefficient, in place, as 1 - 2 / (exp(2 x) + 1): Eigen 3.4 evaluates tanh of
/// doubles one coefficient at a time but exp in SIMD packets, and tanh took most of a batch's
/// time. The absolute error is below 3e-16 (the relative error near 0 is larger); it saturates to
/// +-1 where exp overflows or underflows, and NaN stays NaN. The network and its trainer use it.
void tanhInPlace(Eigen::Ref<Eigen::MatrixXd> values);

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

  /// Y = f(X) column by column, X inputs x B, Y outputs x B (resized): blocks of kBatchBlock
  /// columns go through the layers as matrix products (per column about as fast as evaluate in
  /// the portable SSE2 build, faster with AVX; docs/cable.md).
  void evaluateBatch(const Eigen::MatrixXd& X, Eigen::MatrixXd& Y, MlpWorkspace& ws) const;

  /// Columns per block of evaluateBatch: a block's activations (width x 128) stay in the cache.
  static constexpr Eigen::Index kBatchBlock = 128;

 private:
  std::vector<MlpLayer> layers_;
};

}  // namespace cast::cable
