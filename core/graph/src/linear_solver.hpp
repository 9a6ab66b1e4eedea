#pragma once
// Linear solvers of the damped normal equations A x = b, A symmetric positive definite with the
// pattern of a BlockSystem (values array in its layout; only the upper triangle is read). A
// solver is made for one pattern, does its symbolic work once at construction, and then
// factorizes and solves numbers only. Two implementations:
//   - CHOLMOD (general sparse; cholmod_l_analyze once, cholmod_l_factorize + cholmod_l_solve2
//     per call), natural ordering and simplicial LL^T by default (measured fastest at trajectory
//     sizes; see docs/graph.md);
//   - a dense block-tridiagonal Cholesky for chains (every block (k, k) or (k, k+1)): the
//     factorization runs forward in time, so re-eliminating a suffix after a change at state k is
//     the same loop started at k (the incremental update of STEAP / iSAM2 on a chain).

#include "block_system.hpp"

#include <Eigen/Core>

#include <memory>
#include <vector>

namespace cast::graph::internal {

class LinearSolver {
 public:
  virtual ~LinearSolver() = default;
  /// Numeric factorization of A given by `values` (size system.nonZeros()). Returns false if A
  /// is not (numerically) positive definite; solve() is then invalid until the next success.
  /// @throws std::runtime_error on an internal solver error (e.g. out of memory).
  virtual bool factorize(const Eigen::VectorXd& values) = 0;
  /// x = A^{-1} b (both of size system.dimension()) with the last successful factorization.
  /// x and b may not alias.
  virtual void solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) = 0;
};

struct CholmodOptions {
  enum class Ordering { kNatural, kAmd };
  enum class Factorization { kSimplicial, kSupernodal };
  Ordering ordering = Ordering::kNatural;
  Factorization factorization = Factorization::kSimplicial;
  /// Simplicial only: LL^T (CHOLMOD then rejects non-positive pivots itself) instead of LDL^T
  /// (which only stops at a zero pivot, so D > 0 is checked after factorizing).
  bool simplicial_ll = true;
};

/// Runs the symbolic analysis (ordering, elimination tree, column counts) of the pattern.
/// The system must outlive the solver. @throws std::runtime_error if CHOLMOD fails.
std::unique_ptr<LinearSolver> makeCholmodSolver(const BlockSystem& system,
                                                const CholmodOptions& options = {});

/// The dense block-tridiagonal Cholesky A = R^T R, R block upper bidiagonal (R_kk upper
/// triangular, R_k,k+1 dense), eliminating forward in time:
///   R_kk^T R_kk = A_kk - R_k-1,k^T R_k-1,k,   R_k,k+1 = R_kk^{-T} A_k,k+1.
/// Blocks before `from` depend only on A's blocks before `from`, so after a change of A at or
/// after block `from` (and of b at or after `from`) factorize(values, from) and solve(b, x, from)
/// redo only the suffix: the incremental update of iSAM2 on a chain (the goal is the root).
/// Memory is allocated at construction; factorizing and solving do not allocate.
class BlockTridiagonalSolver final : public LinearSolver {
 public:
  /// The system must outlive the solver. @throws std::invalid_argument unless
  /// system.isBlockTridiagonal().
  explicit BlockTridiagonalSolver(const BlockSystem& system);

  bool factorize(const Eigen::VectorXd& values) override { return factorize(values, 0); }
  void solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override { solve(b, x, 0); }

  /// Re-eliminates blocks from..N-1; blocks before `from` keep their last factorization (which
  /// must have succeeded). Returns false if A is not positive definite; the factorization from
  /// `from` on is then invalid.
  bool factorize(const Eigen::VectorXd& values, int from);
  /// The forward substitution R^T y = b from block `from` on (y before it kept from the last
  /// solve), then the whole back substitution R x = y.
  void solve(const Eigen::VectorXd& b, Eigen::VectorXd& x, int from);

 private:
  const BlockSystem& system_;
  std::vector<Eigen::MatrixXd> diagonal_;  // R_kk in the upper triangle
  std::vector<Eigen::MatrixXd> coupling_;  // R_k,k+1
  std::vector<int> coupling_block_;        // block (k, k+1) in the system, -1 if absent
  Eigen::VectorXd forward_;                // y of the last solve
};

/// Preallocates the dense blocks. The system must outlive the solver.
/// @throws std::invalid_argument unless system.isBlockTridiagonal().
std::unique_ptr<LinearSolver> makeBlockTridiagonalSolver(const BlockSystem& system);

}  // namespace cast::graph::internal
