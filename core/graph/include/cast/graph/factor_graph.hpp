#pragma once
// A factor graph: variable sizes and the factors over them. The structure (which variables each
// factor touches) fixes the sparsity of the normal equations; the optimizer analyses it once.

#include "cast/graph/factor.hpp"

#include <functional>
#include <memory>
#include <vector>

namespace cast::graph {

class FactorGraph {
 public:
  /// Adds a variable of `size` and returns its key (0, 1, 2, ...). Keys in time order give the
  /// solver its chain structure: when every factor touches one variable or two consecutive ones,
  /// the optimizer can use its block-tridiagonal solver.
  /// @throws std::invalid_argument for size < 1.
  int addVariable(int size);
  /// @throws std::invalid_argument for a null factor or if a key is unknown.
  void add(std::shared_ptr<const Factor> factor);

  int variableCount() const { return static_cast<int>(sizes_.size()); }
  /// @pre 0 <= key < variableCount().
  int variableSize(int key) const { return sizes_[key]; }
  const std::vector<int>& variableSizes() const { return sizes_; }
  const std::vector<std::shared_ptr<const Factor>>& factors() const { return factors_; }
  /// The largest error size of the factors (0 without factors): scratch for their errors.
  int largestFactorDim() const;

  /// How a solver makes the per-thread working memory its factors evaluate with (one workspace
  /// per thread, EvalContext::workspace); none by default (factors that need no scratch).
  using WorkspaceFactory = std::function<std::unique_ptr<Workspace>()>;
  void setWorkspaceFactory(WorkspaceFactory factory) { workspace_factory_ = std::move(factory); }
  /// A new workspace from the factory; null without one.
  std::unique_ptr<Workspace> makeWorkspace() const;

  /// 0.5 sum over factors of |W e|^2, summed in factor order (deterministic; bit-identical to the
  /// optimizer's error of the same values). Evaluates factors with one workspace of its own.
  /// @throws std::invalid_argument if `values` does not match the variables ("values[3] has size
  /// 5, expected 6").
  double error(const Values& values) const;

  /// Checks that `values` matches the variables. @throws std::invalid_argument as error() does.
  void checkValues(const Values& values) const;

 private:
  std::vector<int> sizes_;
  std::vector<std::shared_ptr<const Factor>> factors_;
  WorkspaceFactory workspace_factory_;
};

}  // namespace cast::graph
