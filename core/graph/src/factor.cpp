#include "cast/graph/factor.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <utility>

namespace cast::graph {

Factor::Factor(std::vector<int> keys, std::shared_ptr<const NoiseModel> noise)
    : keys_(std::move(keys)), noise_(std::move(noise)) {
  if (keys_.empty()) throw std::invalid_argument("Factor: expected at least one key");
  if (!noise_) throw std::invalid_argument("Factor: expected a noise model, got null");
  for (std::size_t k = 0; k < keys_.size(); ++k) {
    if (keys_[k] < 0) {
      throw std::invalid_argument("Factor: keys[" + std::to_string(k) +
                                  "] = " + std::to_string(keys_[k]) + " is negative");
    }
    if (std::find(keys_.begin(), keys_.begin() + static_cast<std::ptrdiff_t>(k), keys_[k]) !=
        keys_.begin() + static_cast<std::ptrdiff_t>(k)) {
      throw std::invalid_argument("Factor: key " + std::to_string(keys_[k]) + " is repeated");
    }
  }
}

Eigen::VectorXd Factor::error(const Values& values, std::vector<Eigen::MatrixXd>* H,
                              const EvalContext& ctx) const {
  Eigen::VectorXd e(dim());
  evaluate(values, e, H, ctx);
  return e;
}

double Factor::weightedError(const Values& values, const EvalContext& ctx,
                             Eigen::Ref<Eigen::VectorXd> scratch) const {
  Eigen::Ref<Eigen::VectorXd> e = scratch.head(dim());
  evaluate(values, e, nullptr, ctx);
  noise_->whiten(e);
  return 0.5 * e.squaredNorm();
}

double Factor::weightedError(const Values& values, const EvalContext& ctx) const {
  Eigen::VectorXd scratch(dim());
  return weightedError(values, ctx, scratch);
}

UnaryFactor::UnaryFactor(int key, std::shared_ptr<const NoiseModel> noise)
    : Factor({key}, std::move(noise)) {}

void UnaryFactor::evaluate(const Values& values, Eigen::Ref<Eigen::VectorXd> e,
                           std::vector<Eigen::MatrixXd>* H, const EvalContext& ctx) const {
  const StateRef x = values[keys()[0]];
  if (H == nullptr) {
    evaluateError(x, e, nullptr, ctx);
    return;
  }
  BlockRef H_x = (*H)[0];
  evaluateError(x, e, &H_x, ctx);
}

bool UnaryFactor::zeroRegion(const Values& values, const EvalContext& ctx,
                             Eigen::Ref<Eigen::VectorXd> weights) const {
  return zeroRegionAt(values[keys()[0]], ctx, weights);
}

bool UnaryFactor::zeroRegionAt(const StateRef&, const EvalContext&,
                               Eigen::Ref<Eigen::VectorXd>) const {
  return false;
}

BinaryFactor::BinaryFactor(int key_1, int key_2, std::shared_ptr<const NoiseModel> noise)
    : Factor({key_1, key_2}, std::move(noise)) {}

void BinaryFactor::evaluate(const Values& values, Eigen::Ref<Eigen::VectorXd> e,
                            std::vector<Eigen::MatrixXd>* H, const EvalContext& ctx) const {
  const StateRef x_1 = values[keys()[0]];
  const StateRef x_2 = values[keys()[1]];
  if (H == nullptr) {
    evaluateError(x_1, x_2, e, nullptr, nullptr, ctx);
    return;
  }
  BlockRef H_1 = (*H)[0];
  BlockRef H_2 = (*H)[1];
  evaluateError(x_1, x_2, e, &H_1, &H_2, ctx);
}

bool BinaryFactor::zeroRegion(const Values& values, const EvalContext& ctx,
                              Eigen::Ref<Eigen::VectorXd> weights) const {
  return zeroRegionAt(values[keys()[0]], values[keys()[1]], ctx, weights);
}

bool BinaryFactor::zeroRegionAt(const StateRef&, const StateRef&, const EvalContext&,
                                Eigen::Ref<Eigen::VectorXd>) const {
  return false;
}

}  // namespace cast::graph
