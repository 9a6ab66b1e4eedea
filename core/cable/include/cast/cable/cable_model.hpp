#pragma once
// The learned model of one housing's rest shape (the seed paper's cable network): per branch an
// MLP from the cable's inputs, scaled to [-1, 1] by their joint limits, to the N - 2 interior
// Chebyshev nodal residuals (3 each, prediction frame, relative to the chord; chebyshev.hpp),
// with the figures it was validated with. Where the housing has more than one rest shape for
// the same joints (it can lie on either side of the arm), each branch predicts one of them and
// the planner keeps every branch clear; one branch is the common case. The planner loads the
// committed file of each curve cable, <robots dir>/<robot>/<cable name>.cable (loadCableModels).
//
// File format (text, versioned; version 1 is read as one branch):
//   cast-cable-model 2
//   robot <id> / cable <name> / inputs <joint>... / input_lower <v>... / input_upper <v>...
//   nodes <N> / hidden <width>... / activation tanh
//   data <fingerprint> / samples <train> <validation> <test> / seed <s> / epochs <run> <kept>
//   train_rmse_m / test_rmse_m / test_p99_m / test_max_m / fit_rmse_m <metres>
//   branches <K>
//   then per branch, per layer: "layer <rows> <cols>", <rows> lines of weights, "bias <values>".
// The figures are the worst over the branches (each against the simulations of its branch).
//
// Thread-safety: immutable; evaluation takes the caller's MlpWorkspace.

#include "cast/cable/cable_models.hpp"
#include "cast/cable/chebyshev.hpp"
#include "cast/cable/mlp.hpp"
#include "cast/robot/kinematics.hpp"
#include "cast/robot/robot_model.hpp"

#include <Eigen/Core>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace cast::cable {

/// How the model was made and how well it predicts held-out simulations (metres).
struct CableModelFigures {
  std::string data_fingerprint;
  int train_samples = 0;
  int validation_samples = 0;
  int test_samples = 0;
  std::uint64_t seed = 0;
  int epochs = 0;
  int best_epoch = 0;
  double train_rmse_m = 0.0;  ///< of points along the cable against the simulated chain
  double test_rmse_m = 0.0;
  double test_p99_m = 0.0;  ///< 99th percentile of any cable point's error on the test set
  double test_max_m = 0.0;
  double fit_rmse_m = 0.0;  ///< the Chebyshev fit's own error (the floor of the above)
};

class CableModel {
 public:
  /// @throws std::invalid_argument when the sizes disagree (inputs, limits, networks, nodes) or
  /// there is no branch, or the branches have different hidden layers.
  CableModel(std::string robot, std::string cable, std::vector<std::string> input_names,
             Eigen::VectorXd input_lower, Eigen::VectorXd input_upper, int nodes,
             std::vector<Mlp> branches, CableModelFigures figures);

  const std::string& robot() const { return robot_; }
  const std::string& cable() const { return cable_; }
  const std::vector<std::string>& inputNames() const { return input_names_; }
  const Eigen::VectorXd& inputLower() const { return lower_; }
  const Eigen::VectorXd& inputUpper() const { return upper_; }
  const ChebyshevBasis& basis() const { return basis_; }
  /// The rest shapes the model predicts for one configuration (>= 1).
  int branches() const { return static_cast<int>(branches_.size()); }
  const Mlp& network(int branch) const { return branches_[static_cast<std::size_t>(branch)]; }
  const CableModelFigures& figures() const { return figures_; }
  /// A Lipschitz bound of `branch`'s residuals in its scaled inputs: |rho(u') - rho(u)| <=
  /// L |u' - u| (2-norms) for all u, u'; the product of its layers' spectral norms (tanh is
  /// 1-Lipschitz). The cable cost's zero regions use it.
  double lipschitzBound(int branch) const {
    return lipschitz_[static_cast<std::size_t>(branch)];
  }

  /// The inputs as the network sees them: 2 (v - lower) / (upper - lower) - 1.
  Eigen::VectorXd scaled(const Eigen::Ref<const Eigen::VectorXd>& inputs) const;

  /// Nodal residuals of `branch` for joint values `inputs`: rho (3(N-2), node by node, x y z)
  /// and, when `jacobian` is not null, d rho / d inputs (3(N-2) x inputs, the scaling included).
  /// Allocates nothing once `ws` and `*jacobian` have been used at these sizes.
  void residuals(int branch, const Eigen::Ref<const Eigen::VectorXd>& inputs,
                 Eigen::Ref<Eigen::VectorXd> rho, Eigen::MatrixXd* jacobian,
                 MlpWorkspace& ws) const;

 private:
  std::string robot_;
  std::string cable_;
  std::vector<std::string> input_names_;
  Eigen::VectorXd lower_;
  Eigen::VectorXd upper_;
  Eigen::VectorXd scale_;  // 2 / (upper - lower)
  ChebyshevBasis basis_;
  std::vector<Mlp> branches_;
  std::vector<double> lipschitz_;  // per branch
  CableModelFigures figures_;
};

/// The curve `branch` of `model` predicts for `cable` (its robot::Cable) at the configuration
/// q whose forward kinematics `ws` holds: `samples` (>= 2) points at equal steps of s from the
/// first attachment (s = 0) to the second (s = 1), world frame, metres (chebyshev.hpp's curve in
/// the prediction frame F, placed by X_WF). @throws std::invalid_argument for samples < 2 or a
/// branch out of range.
Eigen::Matrix3Xd predictedCurve(const CableModel& model, const robot::Cable& cable,
                                const robot::KinematicsWorkspace& ws, const Eigen::VectorXd& q,
                                int branch, int samples, MlpWorkspace& mlp);

/// @throws CableFileError (cable_dataset.hpp) when it cannot be written (written to a temporary
/// and renamed).
void writeCableModel(const std::filesystem::path& file, const CableModel& model);

/// @throws CableFileError naming the file and line for another format, version or a bad value.
CableModel readCableModel(const std::filesystem::path& file);

/// The models of the curve cables of `robot` (Cable::Model::kCurve), in RobotModel::cables()
/// order with nullptr for the others, from `dir`/<cable name>.cable, each checked against the
/// cable (robot id, input joints), and the envelopes of its envelope cables
/// (loadCableEnvelopes, cable_envelope.hpp; none when it has no envelope cable).
/// @throws CableFileError when one is missing, unreadable or does not match its cable.
CableModels loadCableModels(const robot::RobotModel& robot, const std::filesystem::path& dir);

/// What the planner uses: the models of `robot`'s curve cables from `dir` (loadCableModels), or
/// null when the robot has no curve cable or none of them has a file there (the cable term is then
/// off, and a plan that asks for it is refused). All or none: a plan never keeps one arm's cable
/// clear and silently not the other's.
/// @throws CableFileError when some curve cables have files and others not (naming a missing
///   file), or a file is unreadable or does not match its cable.
std::shared_ptr<const CableModels> findCableModels(const robot::RobotModel& robot,
                                                   const std::filesystem::path& dir);

}  // namespace cast::cable
