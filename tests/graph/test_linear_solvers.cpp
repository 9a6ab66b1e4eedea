// The internal sparse block system and its two solvers (CHOLMOD in every configuration, and the
// block-tridiagonal Cholesky), against dense Eigen factorizations.

#include "block_system.hpp"
#include "linear_solver.hpp"

#include "graph_test_factors.hpp"

#include <gtest/gtest.h>
#include <Eigen/Cholesky>

#include <random>
#include <string>

namespace {

using cast::graph::internal::BlockSystem;
using cast::graph::internal::CholmodOptions;
using cast::graph::internal::LinearSolver;
using cast::graph::internal::makeBlockTridiagonalSolver;
using cast::graph::internal::makeCholmodSolver;
using cast::graph::testing::randomMatrix;

struct Structure {
  std::vector<int> sizes;
  std::vector<std::vector<int>> keys;
};

Structure chain() {
  return {{3, 1, 4, 2, 5, 3}, {{0}, {0, 1}, {1, 2}, {3, 2}, {3}, {4, 3}, {4, 5}}};
}
Structure nonChain() {
  return {{3, 1, 4, 2, 5, 3}, {{0, 1}, {1, 2}, {2, 3}, {3, 4}, {4, 5}, {5, 0}, {1, 3, 5}}};
}

// A random SPD matrix with the system's block pattern: J^T J + I for a random J whose rows
// each touch one factor's variables.
Eigen::MatrixXd randomSpdWithPattern(const BlockSystem& system, const Structure& s,
                                     std::mt19937& rng) {
  const int n = system.dimension();
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(n, n);
  for (const auto& keys : s.keys) {
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(4, n);
    for (const int key : keys) {
      J.middleCols(system.variableOffset(key), system.variableSize(key)) =
          randomMatrix(4, system.variableSize(key), rng);
    }
    A += J.transpose() * J;
  }
  return A;
}

// The system's values array holding A's upper triangle; the strictly lower triangles of the
// diagonal blocks get `lower_fill`, which the solvers must ignore.
Eigen::VectorXd toValues(const BlockSystem& system, const Eigen::MatrixXd& A, double lower_fill) {
  Eigen::VectorXd values(system.nonZeros());
  for (int b = 0; b < static_cast<int>(system.blocks().size()); ++b) {
    const auto& block = system.blocks()[b];
    auto target = system.block(values, b);
    target = A.block(system.variableOffset(block.row_key), system.variableOffset(block.col_key),
                     target.rows(), target.cols());
    if (block.row_key == block.col_key) {
      target.triangularView<Eigen::StrictlyLower>().setConstant(lower_fill);
    }
  }
  return values;
}

TEST(BlockSystem, CscLayoutMatchesTheBlocks) {
  for (const Structure& s : {chain(), nonChain()}) {
    const BlockSystem system(s.sizes, s.keys);
    const int n = system.dimension();
    EXPECT_EQ(n, 18);
    const auto& starts = system.columnStarts();
    const auto& rows = system.rowIndices();
    ASSERT_EQ(starts.size(), static_cast<std::size_t>(n) + 1);
    EXPECT_EQ(starts.back(), system.nonZeros());
    // Row indices sorted within columns, and a dense matrix rebuilt from CSC equals the one
    // written block by block.
    std::mt19937 rng(5);
    const Eigen::MatrixXd A = randomSpdWithPattern(system, s, rng);
    const Eigen::VectorXd values = toValues(system, A, 0.0);
    Eigen::MatrixXd upper = Eigen::MatrixXd::Zero(n, n);
    for (int j = 0; j < n; ++j) {
      for (auto p = starts[j]; p < starts[j + 1]; ++p) {
        if (p > starts[j]) {
          EXPECT_LT(rows[p - 1], rows[p]);
        }
        if (rows[p] <= j) upper(rows[p], j) = values[p];
      }
      EXPECT_EQ(values[system.diagonalPositions()[j]], A(j, j));
    }
    EXPECT_EQ(upper, Eigen::MatrixXd(A.triangularView<Eigen::Upper>()));
    // Every entry of A outside the pattern is zero.
    for (int i = 0; i < n; ++i) {
      for (int j = i; j < n; ++j) {
        if (upper(i, j) == 0.0) {
          EXPECT_EQ(A(i, j), 0.0) << i << "," << j;
        }
      }
    }
  }
  EXPECT_TRUE(BlockSystem(chain().sizes, chain().keys).isBlockTridiagonal());
  EXPECT_FALSE(BlockSystem(nonChain().sizes, nonChain().keys).isBlockTridiagonal());
  const BlockSystem system(nonChain().sizes, nonChain().keys);
  EXPECT_GE(system.blockIndex(0, 5), 0);
  EXPECT_GE(system.blockIndex(1, 5), 0);
  EXPECT_EQ(system.blockIndex(0, 2), -1);
}

struct SolverCase {
  std::string name;
  std::function<std::unique_ptr<LinearSolver>(const BlockSystem&)> make;
  bool chain_only = false;
};

std::vector<SolverCase> solverCases() {
  using O = CholmodOptions::Ordering;
  using F = CholmodOptions::Factorization;
  std::vector<SolverCase> cases;
  for (const O ordering : {O::kNatural, O::kAmd}) {
    for (const F factorization : {F::kSimplicial, F::kSupernodal}) {
      for (const bool ll : {false, true}) {
        if (factorization == F::kSupernodal && ll) continue;
        const CholmodOptions options{ordering, factorization, ll};
        std::string name = std::string("cholmod_") + (ordering == O::kNatural ? "natural" : "amd") +
                           (factorization == F::kSimplicial ? "_simplicial" : "_supernodal") +
                           (ll ? "_ll" : "");
        cases.push_back(
            {name, [options](const BlockSystem& s) { return makeCholmodSolver(s, options); }});
      }
    }
  }
  cases.push_back({"block_tridiagonal",
                   [](const BlockSystem& s) { return makeBlockTridiagonalSolver(s); }, true});
  return cases;
}

TEST(LinearSolvers, SolveMatchesDenseCholeskyAndIgnoreTheLowerTriangle) {
  for (const SolverCase& c : solverCases()) {
    for (const bool is_chain : {true, false}) {
      if (c.chain_only && !is_chain) continue;
      const Structure s = is_chain ? chain() : nonChain();
      const BlockSystem system(s.sizes, s.keys);
      const auto solver = c.make(system);
      std::mt19937 rng(11);
      for (int trial = 0; trial < 3; ++trial) {  // refactorization with new numbers
        const Eigen::MatrixXd A = randomSpdWithPattern(system, s, rng);
        const Eigen::VectorXd b = randomMatrix(system.dimension(), 1, rng);
        const Eigen::VectorXd expected = A.llt().solve(b);
        ASSERT_TRUE(solver->factorize(toValues(system, A, 1e3 * (trial + 1)))) << c.name;
        Eigen::VectorXd x;
        solver->solve(b, x);
        EXPECT_LT((x - expected).cwiseAbs().maxCoeff(), 1e-9 * expected.cwiseAbs().maxCoeff())
            << c.name << (is_chain ? " chain" : " non-chain");
      }
    }
  }
}

TEST(LinearSolvers, NotPositiveDefiniteIsReportedThenRecovered) {
  for (const SolverCase& c : solverCases()) {
    const Structure s = chain();
    const BlockSystem system(s.sizes, s.keys);
    const auto solver = c.make(system);
    std::mt19937 rng(12);
    Eigen::MatrixXd A = randomSpdWithPattern(system, s, rng);
    for (const int j : {0, 7, 17}) {  // indefinite: a negative pivot early, midway and last
      Eigen::MatrixXd bad = A;
      bad(j, j) = -1.0;
      EXPECT_FALSE(solver->factorize(toValues(system, bad, 0.0))) << c.name << " at " << j;
    }
    // Singular: an empty row and column.
    Eigen::MatrixXd singular = A;
    singular.row(9).setZero();
    singular.col(9).setZero();
    EXPECT_FALSE(solver->factorize(toValues(system, singular, 0.0))) << c.name;
    ASSERT_TRUE(solver->factorize(toValues(system, A, 0.0))) << c.name;
    const Eigen::VectorXd b = Eigen::VectorXd::Ones(system.dimension());
    Eigen::VectorXd x;
    solver->solve(b, x);
    EXPECT_LT((A * x - b).cwiseAbs().maxCoeff(), 1e-9) << c.name;
  }
}

TEST(LinearSolvers, BlockTridiagonalRejectsOtherPatterns) {
  const BlockSystem system(nonChain().sizes, nonChain().keys);
  try {
    makeBlockTridiagonalSolver(system);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("not consecutive"), std::string::npos) << e.what();
  }
}

TEST(LinearSolvers, ChainWithoutCouplingBlocksIsBlockDiagonal) {
  const Structure s{{2, 3, 2}, {{0}, {1}, {2}}};
  const BlockSystem system(s.sizes, s.keys);
  ASSERT_TRUE(system.isBlockTridiagonal());
  std::mt19937 rng(13);
  const Eigen::MatrixXd A = randomSpdWithPattern(system, s, rng);
  const Eigen::VectorXd b = randomMatrix(system.dimension(), 1, rng);
  for (const SolverCase& c : solverCases()) {
    const auto solver = c.make(system);
    ASSERT_TRUE(solver->factorize(toValues(system, A, 0.0)));
    Eigen::VectorXd x;
    solver->solve(b, x);
    EXPECT_LT((A * x - b).cwiseAbs().maxCoeff(), 1e-12) << c.name;
  }
}

}  // namespace
