#include "cast/graph/factor.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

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

double Factor::weightedError(const Values& values, const EvalContext& ctx) const {
  Eigen::VectorXd e = error(values, nullptr, ctx);
  if (e.size() != dim()) {
    throw std::logic_error("Factor::error returned " + std::to_string(e.size()) +
                           " values, expected dim() = " + std::to_string(dim()));
  }
  noise_->whiten(e);
  return 0.5 * e.squaredNorm();
}

}  // namespace cast::graph
