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

/// Preallocates the dense blocks. The system must outlive the solver.
/// @throws std::invalid_argument unless system.isBlockTridiagonal().
std::unique_ptr<LinearSolver> makeBlockTridiagonalSolver(const BlockSystem& system);

}  // namespace cast::graph::internal
