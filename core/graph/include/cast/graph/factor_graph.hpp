#pragma once
// A factor graph: variable sizes and the factors over them. The structure (which variables each
// factor touches) fixes the sparsity of the normal equations; the optimizer analyses it once.

#include "cast/graph/factor.hpp"

#include <memory>
#include <vector>

namespace cast::graph {

class FactorGraph {
 public:
  /// Adds a variable of `size` and returns its key (0, 1, 2, ...). Keys in time order give the
  /// solver its chain structure.
  int addVariable(int size);
  /// @throws std::invalid_argument if a key is unknown.
  void add(std::shared_ptr<const Factor> factor);

  int variableCount() const { return static_cast<int>(sizes_.size()); }
  int variableSize(int key) const { return sizes_[key]; }
  const std::vector<int>& variableSizes() const { return sizes_; }
  const std::vector<std::shared_ptr<const Factor>>& factors() const { return factors_; }

  /// 0.5 sum over factors of |W e|^2, summed in factor order (deterministic).
  double error(const Values& values) const;

 private:
  std::vector<int> sizes_;
  std::vector<std::shared_ptr<const Factor>> factors_;
};

}  // namespace cast::graph
