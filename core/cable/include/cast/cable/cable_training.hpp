#pragma once
// Training a housing's CableModel on simulated data (cable_dataset.hpp), shared by
// `cast cable train` and the ablation benchmark:
//  - the samples are split by the seed into 80 % training, 10 % validation (early stopping)
//    and 10 % test (the figures recorded in the model);
//  - inputs are scaled to [-1, 1] by the joint limits, targets are the fitted nodal residuals;
//  - the loss is the mean squared distance of the chain's points along the predicted curve
//    (mlp_training.hpp's metric M = W^T W / n (x) I_3), so the figures are the ones optimized.

#include "cast/cable/cable_dataset.hpp"
#include "cast/cable/cable_model.hpp"
#include "cast/cable/mlp_training.hpp"
#include "cast/robot/robot_model.hpp"

#include <functional>
#include <vector>

namespace cast::cable {

/// Errors of points along the predicted curve against the simulated chain (metres).
struct CurveErrors {
  double rmse_m = 0.0;  ///< root mean square over every chain point of every sample
  double p99_m = 0.0;   ///< 99th percentile of the point distances
  double max_m = 0.0;
};

/// The split of a dataset's rested samples (indices; a sample stopped by the frame cap is no rest
/// shape and is left out), fixed by the seed.
struct DatasetSplit {
  std::vector<int> train, validation, test;
};
DatasetSplit splitDataset(const CableDataset& data, std::uint64_t seed);

/// The errors of `model` on the given samples of `data`.
/// @throws std::invalid_argument when the data's inputs or nodes differ from the model's.
CurveErrors curveErrors(const CableModel& model, const CableDataset& data,
                        const std::vector<int>& samples);

/// The Chebyshev fit's own errors (the stored residuals against the chain) on those samples.
CurveErrors fitErrors(const CableDataset& data, const std::vector<int>& samples);

/// Trains on `data` for the cable of `robot` it names; the figures use the test split.
/// @throws std::invalid_argument when the data's robot or cable is not `robot`'s, or names
/// other inputs than the cable's; from trainMlp for bad options.
CableModel trainCableModel(const CableDataset& data, const std::string& data_fingerprint,
                           const robot::RobotModel& robot, const TrainingOptions& options,
                           const std::function<void(const TrainingProgress&)>& progress = {});

/// One model of the branches of `models` (each trained on the data of one start, same cable,
/// inputs and architecture), in that order: the figures are the worst over them, the data
/// fingerprints joined by '+'. @throws std::invalid_argument for no models or ones that differ.
CableModel combineBranches(const std::vector<CableModel>& models);

}  // namespace cast::cable
