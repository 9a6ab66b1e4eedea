#include "block_system.hpp"

#include <algorithm>

namespace cast::graph::internal {

BlockSystem::BlockSystem(std::vector<int> variable_sizes,
                         const std::vector<std::vector<int>>& factor_keys)
    : sizes_(std::move(variable_sizes)) {
  const int count = variableCount();
  offsets_.assign(static_cast<std::size_t>(count) + 1, 0);
  for (int k = 0; k < count; ++k) offsets_[k + 1] = offsets_[k] + sizes_[k];

  // Row keys of each block column: the diagonal plus every smaller key sharing a factor.
  std::vector<std::vector<int>> column_rows(static_cast<std::size_t>(count));
  for (int k = 0; k < count; ++k) column_rows[k].push_back(k);
  for (const auto& keys : factor_keys) {
    for (const int a : keys) {
      for (const int b : keys) {
        if (a < b) column_rows[b].push_back(a);
      }
    }
  }
  for (auto& rows : column_rows) {
    std::sort(rows.begin(), rows.end());
    rows.erase(std::unique(rows.begin(), rows.end()), rows.end());
  }

  const auto n = static_cast<std::size_t>(dimension());
  column_starts_.reserve(n + 1);
  column_strides_.resize(static_cast<std::size_t>(count));
  column_first_block_.resize(static_cast<std::size_t>(count) + 1);
  diagonal_blocks_.resize(static_cast<std::size_t>(count));
  diagonal_positions_.resize(n);
  std::int64_t position = 0;
  for (int j = 0; j < count; ++j) {
    std::int64_t stride = 0;
    for (const int i : column_rows[j]) stride += sizes_[i];
    column_strides_[j] = stride;
    column_first_block_[j] = static_cast<int>(blocks_.size());
    std::int64_t row_offset = 0;
    for (const int i : column_rows[j]) {
      if (i == j) diagonal_blocks_[j] = static_cast<int>(blocks_.size());
      if (j - i > 1) block_tridiagonal_ = false;
      blocks_.push_back({i, j, position + row_offset});
      row_offset += sizes_[i];
    }
    for (int c = 0; c < sizes_[j]; ++c) {
      column_starts_.push_back(position);
      for (const int i : column_rows[j]) {
        for (int r = 0; r < sizes_[i]; ++r) row_indices_.push_back(offsets_[i] + r);
      }
      diagonal_positions_[offsets_[j] + c] = blocks_[diagonal_blocks_[j]].offset + c * stride + c;
      position += stride;
    }
  }
  column_first_block_[count] = static_cast<int>(blocks_.size());
  column_starts_.push_back(position);
}

int BlockSystem::blockIndex(int row_key, int col_key) const {
  const auto first = blocks_.begin() + column_first_block_[col_key];
  const auto last = blocks_.begin() + column_first_block_[col_key + 1];
  const auto it = std::lower_bound(first, last, row_key,
                                   [](const Block& b, int key) { return b.row_key < key; });
  if (it == last || it->row_key != row_key) return -1;
  return static_cast<int>(it - blocks_.begin());
}

BlockSystem::BlockMap BlockSystem::block(Eigen::VectorXd& values, int b) const {
  const Block& block = blocks_[b];
  return BlockMap(values.data() + block.offset, sizes_[block.row_key], sizes_[block.col_key],
                  Eigen::OuterStride<>(column_strides_[block.col_key]));
}

BlockSystem::ConstBlockMap BlockSystem::block(const Eigen::VectorXd& values, int b) const {
  const Block& block = blocks_[b];
  return ConstBlockMap(values.data() + block.offset, sizes_[block.row_key], sizes_[block.col_key],
                       Eigen::OuterStride<>(column_strides_[block.col_key]));
}

}  // namespace cast::graph::internal
