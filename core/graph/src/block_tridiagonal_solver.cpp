#include "linear_solver.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <stdexcept>

namespace cast::graph::internal {

BlockTridiagonalSolver::BlockTridiagonalSolver(const BlockSystem& system) : system_(system) {
  if (!system.isBlockTridiagonal()) {
    throw std::invalid_argument(
        "block-tridiagonal solver: a factor touches two variables that are not consecutive");
  }
  const int count = system.variableCount();
  diagonal_.resize(static_cast<std::size_t>(count));
  coupling_.resize(static_cast<std::size_t>(count));
  coupling_block_.assign(static_cast<std::size_t>(count), -1);
  for (int k = 0; k < count; ++k) {
    diagonal_[k].setZero(system.variableSize(k), system.variableSize(k));
    if (k + 1 < count) {
      coupling_[k].setZero(system.variableSize(k), system.variableSize(k + 1));
      coupling_block_[k] = system.blockIndex(k, k + 1);
    }
  }
  forward_.setZero(system.dimension());
}

bool BlockTridiagonalSolver::factorize(const Eigen::VectorXd& values, int from) {
  const int count = system_.variableCount();
  for (int k = std::max(from, 0); k < count; ++k) {
    Eigen::MatrixXd& D = diagonal_[k];
    D.triangularView<Eigen::Upper>() = system_.block(values, system_.diagonalBlock(k));
    if (k > 0) {
      D.selfadjointView<Eigen::Upper>().rankUpdate(coupling_[k - 1].transpose(), -1.0);
    }
    const Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Upper> llt(D);  // in place
    if (llt.info() != Eigen::Success || !D.diagonal().allFinite()) return false;
    if (k + 1 < count) {
      Eigen::MatrixXd& C = coupling_[k];
      if (coupling_block_[k] >= 0) {
        C = system_.block(values, coupling_block_[k]);
        D.triangularView<Eigen::Upper>().transpose().solveInPlace(C);
      } else {
        C.setZero();
      }
    }
  }
  return true;
}

void BlockTridiagonalSolver::solve(const Eigen::VectorXd& b, Eigen::VectorXd& x, int from) {
  const int count = system_.variableCount();
  for (int k = std::max(from, 0); k < count; ++k) {  // R^T y = b
    auto y_k = forward_.segment(system_.variableOffset(k), system_.variableSize(k));
    y_k = b.segment(system_.variableOffset(k), system_.variableSize(k));
    if (k > 0) {
      y_k.noalias() -= coupling_[k - 1].transpose() *
                       forward_.segment(system_.variableOffset(k - 1), system_.variableSize(k - 1));
    }
    diagonal_[k].triangularView<Eigen::Upper>().transpose().solveInPlace(y_k);
  }
  x = forward_;
  for (int k = count - 1; k >= 0; --k) {  // R x = y
    auto x_k = x.segment(system_.variableOffset(k), system_.variableSize(k));
    if (k + 1 < count) {
      x_k.noalias() -=
          coupling_[k] * x.segment(system_.variableOffset(k + 1), system_.variableSize(k + 1));
    }
    diagonal_[k].triangularView<Eigen::Upper>().solveInPlace(x_k);
  }
}

std::unique_ptr<LinearSolver> makeBlockTridiagonalSolver(const BlockSystem& system) {
  return std::make_unique<BlockTridiagonalSolver>(system);
}

}  // namespace cast::graph::internal
