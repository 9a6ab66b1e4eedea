#pragma once
// The sparsity pattern of the Gauss-Newton Hessian J^T J of a factor graph, in blocks, and its
// compressed-column storage. Derived once from the variable sizes and the factors' keys; every
// linearization then only writes numbers into a values array of nonZeros() entries.
//
// Layout. Block (i, j), i <= j, exists when some factor touches both variables i and j; every
// diagonal block exists. Column storage is "upper" (CHOLMOD stype = 1: entries below the
// diagonal are ignored by the solvers), but each diagonal block is stored in full, so that all
// columns of block column j hold the same rows: the rows of its blocks (i, j) in increasing i,
// diagonal block last. Block column j is therefore a dense column-major matrix of
// columnStride(j) rows, and every block is a dense Eigen map with that outer stride: entry (r, c)
// of block b is values[blocks()[b].offset + c * columnStride(col_key) + r]. The strictly lower
// triangles of diagonal blocks are storage only (their contents do not matter).

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace cast::graph::internal {

class BlockSystem {
 public:
  struct Block {
    int row_key = 0;  ///< <= col_key
    int col_key = 0;
    std::int64_t offset = 0;  ///< position of entry (0, 0) in the values array
  };
  using BlockMap = Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>>;
  using ConstBlockMap = Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>>;

  /// @param factor_keys the keys of each factor (any order, no repeats, all < sizes.size()).
  BlockSystem(std::vector<int> variable_sizes, const std::vector<std::vector<int>>& factor_keys);

  int variableCount() const { return static_cast<int>(sizes_.size()); }
  int variableSize(int key) const { return sizes_[key]; }
  int variableOffset(int key) const { return offsets_[key]; }
  /// n: the number of scalar unknowns.
  int dimension() const { return offsets_.back(); }
  std::int64_t nonZeros() const { return static_cast<std::int64_t>(row_indices_.size()); }

  /// CSC column starts (n + 1) and row indices (nonZeros()), sorted within each column.
  const std::vector<std::int64_t>& columnStarts() const { return column_starts_; }
  const std::vector<std::int64_t>& rowIndices() const { return row_indices_; }
  std::int64_t columnStride(int col_key) const { return column_strides_[col_key]; }

  /// Blocks ordered by column key, then row key; they tile the values array exactly.
  const std::vector<Block>& blocks() const { return blocks_; }
  /// Index into blocks() of (row_key, col_key), row_key <= col_key; -1 if not in the pattern.
  int blockIndex(int row_key, int col_key) const;
  int diagonalBlock(int key) const { return diagonal_blocks_[key]; }
  /// Positions of the diagonal entries (n) in the values array.
  const std::vector<std::int64_t>& diagonalPositions() const { return diagonal_positions_; }

  /// True when every block is (k, k) or (k, k + 1): each factor touches one variable or two
  /// consecutive ones.
  bool isBlockTridiagonal() const { return block_tridiagonal_; }

  BlockMap block(Eigen::VectorXd& values, int b) const;
  ConstBlockMap block(const Eigen::VectorXd& values, int b) const;

 private:
  std::vector<int> sizes_;
  std::vector<int> offsets_;  // first scalar index of each key, then the dimension
  std::vector<std::int64_t> column_starts_;
  std::vector<std::int64_t> row_indices_;
  std::vector<std::int64_t> column_strides_;
  std::vector<Block> blocks_;
  std::vector<int>
      column_first_block_;  // per key + 1: blocks of column j are [first[j], first[j+1])
  std::vector<int> diagonal_blocks_;
  std::vector<std::int64_t> diagonal_positions_;
  bool block_tridiagonal_ = true;
};

}  // namespace cast::graph::internal
