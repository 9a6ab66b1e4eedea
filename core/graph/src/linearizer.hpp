#pragma once
// Parallel, deterministic linearization of a factor graph into the normal equations of a
// BlockSystem. One Linearizer serves one optimize() call or one incremental solver: every buffer
// is allocated by the constructor (or by addFactor), so that an iteration allocates nothing
// (the factors write into its buffers; each thread evaluates with its own workspace from the
// graph's factory, EvalContext::workspace).
//
// linearize(x) evaluates each factor (threads take contiguous ranges of factors of about equal
// cost, measured at the previous linearization) into zero-filled per-thread Jacobian scratch, whitens e and H with the noise model, drops the rows that are
// exactly zero in both (inactive hinges), and stores the factor's upper-triangular J_f^T J_f and
// J_f^T r_f in its own buffer. assemble() adds those buffers into the values array: threads own
// contiguous ranges of blocks and sum each block's contributions in factor order, so every entry is
// the same sum of the same terms in the same order for any thread count (bit-identical results).
//
// The incremental solver also linearizes a subset of the factors and re-assembles only the blocks
// and gradient segments they touch (each again summed over all of its factors in factor order, so
// an incremental assembly is bit-identical to a full one at the same linearizations).

#include "block_system.hpp"
#include "worker_team.hpp"

#include "cast/graph/factor_graph.hpp"

#include <Eigen/Core>

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <vector>

namespace cast::graph::internal {

class Linearizer {
  using Clock = std::chrono::steady_clock;

 public:
  /// @pre graph and system describe the same variables and factors; both outlive this object.
  /// @param threads >= 1.
  Linearizer(const FactorGraph& graph, const BlockSystem& system, int threads);

  int threads() const { return team_.size(); }

  /// 0.5 sum |W e|^2 over factors, each from Factor::weightedError, summed in factor order: the
  /// same number as FactorGraph::error(values).
  double error(const Values& values);

  struct Linearization {
    bool finite = true;   ///< every whitened residual and Jacobian entry is finite (and not huge)
    int active_rows = 0;  ///< rows kept over all factors
  };
  /// Linearizes every factor at `values` into the per-factor buffers.
  /// @throws std::logic_error if a factor returns an error of the wrong size or resizes H.
  Linearization linearize(const Values& values);

  /// hessian (system.nonZeros()) <- J^T J and gradient (system.dimension()) <- J^T r from the
  /// last linearize(). Both must already have their sizes.
  void assemble(Eigen::VectorXd& hessian, Eigen::VectorXd& gradient);

  /// Registers factor graph.factors()[f] added after construction; factors are added in graph
  /// order. @throws std::invalid_argument if it couples two variables the pattern does not.
  void addFactor(int f);
  /// Linearizes the listed factors only (distinct indices), in parallel.
  Linearization linearize(const Values& values, const std::vector<int>& factors);
  /// Evaluates the listed factors' errors 0.5 |W e|^2 at `values`, in parallel; factorError(f)
  /// then holds each. With `zero_regions`, a nonlinear factor whose error is zero also gets its
  /// Factor::zeroRegion there, in the same pass (its costs' kinematics are still cached):
  /// zeroRegion(f) then holds its weights, or null when it gave none; the other factors keep
  /// theirs.
  void evaluate(const Values& values, const std::vector<int>& factors, bool zero_regions = false);
  double factorError(int f) const { return factor_errors_[f]; }
  /// The zero region of factor f from the last evaluate() that computed one (null: none).
  const Eigen::VectorXd* zeroRegion(int f) const {
    return has_region_[f] ? &region_weights_[f] : nullptr;
  }
  /// Rows of factor f kept at its last linearization (0: it contributed nothing).
  int activeRows(int f) const { return plans_[f].active_rows; }
  /// Re-assembles the listed blocks (indices into system.blocks()) and gradient segments (keys).
  void assemble(Eigen::VectorXd& hessian, Eigen::VectorXd& gradient,
                const std::vector<int>& blocks, const std::vector<int>& keys);

 private:
  struct FactorPlan {
    int dim = 0;
    int cols = 0;                     // sum of the sizes of its variables
    int shape = 0;                    // index of its Jacobian scratch set
    std::vector<int> column_offsets;  // per key (factor order): first column in J_f
    Eigen::MatrixXd hessian;          // cols x cols, upper triangle: J_f^T J_f
    Eigen::VectorXd gradient;         // cols: J_f^T r_f
    int active_rows = 0;
    bool finite = true;
  };
  // Contribution of factor `factor`'s buffer at (row, col) to a block or gradient segment.
  struct Contribution {
    int factor = 0;
    int row = 0;
    int col = 0;
  };
  struct Scratch {
    std::vector<std::vector<Eigen::MatrixXd>> jacobians;  // per shape, one matrix per key
    Eigen::MatrixXd J;         // max dim x max cols: kept rows of the whitened Jacobian
    Eigen::VectorXd e;         // max dim: a factor's error
    Eigen::VectorXd r;         // kept rows of the whitened error
    std::vector<int> rows;     // indices of kept rows
    Eigen::VectorXd row_sums;  // sum of the absolute values of each whitened row
    std::unique_ptr<Workspace> workspace;  // the factors' (FactorGraph::makeWorkspace)
  };

  void linearizeFactor(int f, const Values& values, Scratch& scratch);
  void planFactor(int f);  // the plan, shape, scratch sizes and contributions of factor f
  void assembleBlock(Eigen::VectorXd& hessian, int b) const;
  void assembleGradient(Eigen::VectorXd& gradient, int k) const;
  // Splits `factors` by their measured costs into subset_ranges_; returns the parts used.
  int splitSubset(const std::vector<int>& factors);

  const FactorGraph& graph_;
  const BlockSystem& system_;
  WorkerTeam team_;
  std::vector<FactorPlan> plans_;
  std::vector<Scratch> scratch_;                           // per thread
  std::vector<int> factor_ranges_;                         // threads + 1
  std::vector<std::vector<Contribution>> block_terms_;     // per block, in factor order
  std::vector<std::vector<Contribution>> gradient_terms_;  // per key, in factor order
  std::vector<int> block_ranges_;                          // threads + 1
  std::vector<int> key_ranges_;                            // threads + 1
  std::vector<double> factor_errors_;
  std::vector<Eigen::VectorXd> region_weights_;  // per factor, valid where has_region_
  std::vector<char> has_region_;
  std::vector<double> factor_seconds_;  // measured linearization time, for the next split
  std::map<std::vector<int>, int> shape_ids_;  // (dim, sizes in key order) -> shape
  std::vector<std::vector<int>> shapes_;
  std::vector<double> subset_costs_;  // linearize(values, factors): the split of a subset
  std::vector<int> subset_ranges_;
};

}  // namespace cast::graph::internal
