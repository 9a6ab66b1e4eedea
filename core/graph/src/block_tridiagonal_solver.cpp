#include "linear_solver.hpp"

#include <Eigen/Cholesky>

#include <stdexcept>
#include <vector>

namespace cast::graph::internal {
namespace {

// A = R^T R with R block upper bidiagonal: R_kk upper triangular and R_k,k+1 dense.
//   R_kk^T R_kk = A_kk - R_k-1,k^T R_k-1,k          (Cholesky of the Schur complement)
//   R_k,k+1     = R_kk^{-T} A_k,k+1
// Forward substitution R^T y = b and back substitution R x = y run over the blocks. Memory is
// allocated at construction; factorize() and solve() do not allocate.
class BlockTridiagonalSolver final : public LinearSolver {
 public:
  explicit BlockTridiagonalSolver(const BlockSystem& system) : system_(system) {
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
  }

  bool factorize(const Eigen::VectorXd& values) override {
    const int count = system_.variableCount();
    for (int k = 0; k < count; ++k) {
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

  void solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    const int count = system_.variableCount();
    x = b;
    for (int k = 0; k < count; ++k) {  // R^T y = b
      auto y_k = x.segment(system_.variableOffset(k), system_.variableSize(k));
      if (k > 0) {
        y_k.noalias() -= coupling_[k - 1].transpose() *
                         x.segment(system_.variableOffset(k - 1), system_.variableSize(k - 1));
      }
      diagonal_[k].triangularView<Eigen::Upper>().transpose().solveInPlace(y_k);
    }
    for (int k = count - 1; k >= 0; --k) {  // R x = y
      auto x_k = x.segment(system_.variableOffset(k), system_.variableSize(k));
      if (k + 1 < count) {
        x_k.noalias() -=
            coupling_[k] * x.segment(system_.variableOffset(k + 1), system_.variableSize(k + 1));
      }
      diagonal_[k].triangularView<Eigen::Upper>().solveInPlace(x_k);
    }
  }

 private:
  const BlockSystem& system_;
  std::vector<Eigen::MatrixXd> diagonal_;  // R_kk in the upper triangle
  std::vector<Eigen::MatrixXd> coupling_;  // R_k,k+1
  std::vector<int> coupling_block_;        // block (k, k+1) in the system, -1 if absent
};

}  // namespace

std::unique_ptr<LinearSolver> makeBlockTridiagonalSolver(const BlockSystem& system) {
  return std::make_unique<BlockTridiagonalSolver>(system);
}

}  // namespace cast::graph::internal
