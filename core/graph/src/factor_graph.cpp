#include "cast/graph/factor_graph.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace cast::graph {

int FactorGraph::addVariable(int size) {
  if (size < 1) {
    throw std::invalid_argument("FactorGraph::addVariable: expected size >= 1, got " +
                                std::to_string(size));
  }
  sizes_.push_back(size);
  return static_cast<int>(sizes_.size()) - 1;
}

void FactorGraph::add(std::shared_ptr<const Factor> factor) {
  if (!factor) throw std::invalid_argument("FactorGraph::add: expected a factor, got null");
  for (const int key : factor->keys()) {
    if (key >= variableCount()) {
      throw std::invalid_argument("FactorGraph::add: unknown key " + std::to_string(key) + " (" +
                                  std::to_string(variableCount()) + " variables)");
    }
  }
  factors_.push_back(std::move(factor));
}

void FactorGraph::checkValues(const Values& values) const {
  if (values.size() != sizes_.size()) {
    throw std::invalid_argument("expected " + std::to_string(sizes_.size()) +
                                " variable values, got " + std::to_string(values.size()));
  }
  for (std::size_t k = 0; k < sizes_.size(); ++k) {
    if (values[k].size() != sizes_[k]) {
      throw std::invalid_argument("values[" + std::to_string(k) + "] has size " +
                                  std::to_string(values[k].size()) + ", expected " +
                                  std::to_string(sizes_[k]));
    }
  }
}

int FactorGraph::largestFactorDim() const {
  int largest = 0;
  for (const auto& factor : factors_) largest = std::max(largest, factor->dim());
  return largest;
}

std::unique_ptr<Workspace> FactorGraph::makeWorkspace() const {
  return workspace_factory_ ? workspace_factory_() : nullptr;
}

double FactorGraph::error(const Values& values) const {
  checkValues(values);
  const std::unique_ptr<Workspace> workspace = makeWorkspace();
  const EvalContext ctx{workspace.get()};
  Eigen::VectorXd scratch(largestFactorDim());
  double sum = 0.0;
  for (const auto& factor : factors_) sum += factor->weightedError(values, ctx, scratch);
  return sum;
}

}  // namespace cast::graph
