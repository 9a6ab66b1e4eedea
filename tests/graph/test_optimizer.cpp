#include "cast/graph/optimizer.hpp"

#include "graph_test_factors.hpp"

#include <gtest/gtest.h>
#include <Eigen/Cholesky>

#include <atomic>
#include <cmath>
#include <cstring>
#include <random>
#include <string>

namespace {

using cast::Termination;
using cast::graph::FactorGraph;
using cast::graph::NoiseModel;
using cast::graph::optimize;
using cast::graph::OptimizerOptions;
using cast::graph::OptimizerResult;
using cast::graph::OptimizerStatus;
using cast::graph::Values;
using cast::graph::testing::HingeFactor;
using cast::graph::testing::LinearFactor;
using cast::graph::testing::NonFiniteFactor;
using cast::graph::testing::PaddedFactor;
using cast::graph::testing::randomMatrix;
using cast::graph::testing::randomSpd;
using cast::graph::testing::RosenbrockFactor;
using Method = OptimizerOptions::Method;
using Solver = OptimizerOptions::Solver;

std::shared_ptr<const NoiseModel> someNoise(int dim, int which, std::mt19937& rng) {
  switch (which % 4) {
    case 0: return NoiseModel::isotropic(dim, 0.3);
    case 1: return NoiseModel::diagonal(Eigen::VectorXd::LinSpaced(dim, 0.5, 2.0));
    case 2: return NoiseModel::covariance(randomSpd(dim, rng));
    default: return NoiseModel::information(randomSpd(dim, rng));
  }
}

// A random linear least-squares problem over variables of different sizes, with its exact
// solution from the dense normal equations. b = A x_true + residual_scale * noise: with a small
// residual at the optimum, the error decrease still resolves steps of 1e-10, which LM needs to
// get as close as Gauss-Newton's exact step.
struct LinearProblem {
  FactorGraph graph;
  Values initial;
  Values solution;
};

LinearProblem linearProblem(bool chain, unsigned seed, double residual_scale = 1.0) {
  std::mt19937 rng(seed);
  LinearProblem p;
  const std::vector<int> sizes{3, 1, 4, 2, 5, 3, 2};
  for (const int size : sizes) p.graph.addVariable(size);
  std::vector<std::vector<int>> factor_keys;
  for (int k = 0; k < static_cast<int>(sizes.size()); ++k) factor_keys.push_back({k});
  for (int k = 0; k + 1 < static_cast<int>(sizes.size()); ++k) factor_keys.push_back({k + 1, k});
  if (!chain) {
    factor_keys.push_back({0, 4});
    factor_keys.push_back({6, 2, 1});
  }
  Values truth;
  for (const int size : sizes) truth.push_back(randomMatrix(size, 1, rng));
  int which = 0;
  for (const auto& keys : factor_keys) {
    int cols = 0;
    for (const int key : keys) cols += sizes[key];
    const int dim = std::max(2, cols - 1);
    std::vector<Eigen::MatrixXd> A;
    Eigen::VectorXd b = residual_scale * randomMatrix(dim, 1, rng);
    for (const int key : keys) {
      A.push_back(randomMatrix(dim, sizes[key], rng));
      b += A.back() * truth[key];
    }
    p.graph.add(std::make_shared<LinearFactor>(keys, A, b, someNoise(dim, which++, rng)));
  }
  for (const int size : sizes) p.initial.push_back(randomMatrix(size, 1, rng));

  // Dense whitened J and r at 0: minimize |W (J x - b)|^2.
  int n = 0;
  std::vector<int> offsets;
  for (const int size : sizes) {
    offsets.push_back(n);
    n += size;
  }
  Eigen::MatrixXd JtJ = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd Jtb = Eigen::VectorXd::Zero(n);
  for (const auto& factor : p.graph.factors()) {
    const auto& linear = static_cast<const LinearFactor&>(*factor);
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(linear.dim(), n);
    for (std::size_t k = 0; k < linear.keys().size(); ++k) {
      J.middleCols(offsets[linear.keys()[k]], sizes[linear.keys()[k]]) = linear.A()[k];
    }
    Eigen::VectorXd b = linear.b();
    linear.noise().whiten(J);
    linear.noise().whiten(b);
    JtJ += J.transpose() * J;
    Jtb += J.transpose() * b;
  }
  const Eigen::VectorXd x = JtJ.llt().solve(Jtb);
  for (std::size_t k = 0; k < sizes.size(); ++k)
    p.solution.push_back(x.segment(offsets[k], sizes[k]));
  return p;
}

double maxDifference(const Values& a, const Values& b) {
  double d = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) d = std::max(d, (a[k] - b[k]).cwiseAbs().maxCoeff());
  return d;
}

bool bitIdentical(const Values& a, const Values& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (a[k].size() != b[k].size()) return false;
    for (Eigen::Index i = 0; i < a[k].size(); ++i) {
      // Bits, not values: 0.0 and -0.0 differ, identical NaNs match.
      // NOLINTNEXTLINE(bugprone-suspicious-memory-comparison)
      if (std::memcmp(&a[k][i], &b[k][i], sizeof(double)) != 0) {
        return false;
      }
    }
  }
  return true;
}

TEST(Optimizer, LinearProblemIsSolvedInOneGaussNewtonStep) {
  for (const bool chain : {true, false}) {
    for (const Solver solver : {Solver::kAuto, Solver::kCholmod, Solver::kBlockTridiagonal}) {
      if (!chain && solver == Solver::kBlockTridiagonal) continue;
      const LinearProblem p = linearProblem(chain, chain ? 21 : 22);
      OptimizerOptions options;
      options.method = Method::kGaussNewton;
      options.termination = Termination::afterIterations(1);
      options.solver = solver;
      const OptimizerResult result = optimize(p.graph, p.initial, options);
      EXPECT_EQ(result.status, OptimizerStatus::kMaxIterations);
      ASSERT_EQ(result.iterations.size(), 1u);
      EXPECT_TRUE(result.iterations[0].accepted);
      EXPECT_EQ(result.iterations[0].lambda, 0.0);
      EXPECT_LT(maxDifference(result.values, p.solution), 1e-9);
      EXPECT_LT(result.final_error, result.initial_error);
      EXPECT_EQ(result.final_error, p.graph.error(result.values));
      const Solver expected = solver != Solver::kAuto ? solver
                              : chain                 ? Solver::kBlockTridiagonal
                                                      : Solver::kCholmod;
      EXPECT_EQ(result.solver, expected);

      // A second step finds nothing more: converged.
      options.termination = Termination::afterIterations(10);
      const OptimizerResult again = optimize(p.graph, p.initial, options);
      EXPECT_EQ(again.status, OptimizerStatus::kConverged);
      EXPECT_EQ(again.iterations.size(), 2u);
      EXPECT_LT(maxDifference(again.values, p.solution), 1e-9);
    }
  }
}

TEST(Optimizer, LevenbergMarquardtReachesTheLinearSolution) {
  for (const bool chain : {true, false}) {
    for (const Solver solver : {Solver::kCholmod, Solver::kAuto}) {
      const LinearProblem p = linearProblem(chain, chain ? 23 : 24, 1e-3);
      OptimizerOptions options;
      options.solver = solver;
      options.relative_decrease = 1e-15;
      options.absolute_decrease = 0.0;
      const OptimizerResult result = optimize(p.graph, p.initial, options);
      EXPECT_EQ(result.status, OptimizerStatus::kConverged);
      EXPECT_LT(maxDifference(result.values, p.solution), 1e-9);
      for (std::size_t i = 1; i < result.iterations.size(); ++i) {
        EXPECT_LE(result.iterations[i].error, result.iterations[i - 1].error);
      }
    }
  }
}

FactorGraph rosenbrockChain(int n) {
  FactorGraph graph;
  for (int k = 0; k < n; ++k) graph.addVariable(1);
  for (int k = 0; k + 1 < n; ++k) graph.add(std::make_shared<RosenbrockFactor>(k, k + 1));
  return graph;
}

Values constantValues(int n, double value) {
  return Values(static_cast<std::size_t>(n), Eigen::VectorXd::Constant(1, value));
}

TEST(Optimizer, RosenbrockConvergesToItsMinimum) {
  // Classic start (-1.2, 1); minimum (1, 1) with error 0.
  for (const Method method : {Method::kLevenbergMarquardt, Method::kGaussNewton}) {
    const FactorGraph graph = rosenbrockChain(2);
    const Values initial{Eigen::VectorXd::Constant(1, -1.2), Eigen::VectorXd::Constant(1, 1.0)};
    OptimizerOptions options;
    options.method = method;
    options.absolute_error = 1e-20;
    const OptimizerResult result = optimize(graph, initial, options);
    EXPECT_EQ(result.status, OptimizerStatus::kConverged);
    EXPECT_NEAR(result.values[0][0], 1.0, 1e-8);
    EXPECT_NEAR(result.values[1][0], 1.0, 1e-8);
    EXPECT_LT(result.final_error, 1e-16);
    EXPECT_NEAR(result.initial_error, 0.5 * (2.2 * 2.2 + 100.0 * 0.44 * 0.44), 1e-12);
  }
}

TEST(Optimizer, ExtendedRosenbrockConvergesWithBothSolvers) {
  for (const Solver solver : {Solver::kCholmod, Solver::kBlockTridiagonal}) {
    const int n = 12;
    const FactorGraph graph = rosenbrockChain(n);
    Values initial = constantValues(n, -1.2);
    for (int k = 1; k < n; k += 2) initial[k][0] = 1.0;
    OptimizerOptions options;
    options.solver = solver;
    options.absolute_error = 1e-20;
    options.termination = Termination::afterIterations(200);
    const OptimizerResult result = optimize(graph, initial, options);
    EXPECT_EQ(result.status, OptimizerStatus::kConverged);
    EXPECT_EQ(result.solver, solver);
    // The last variable is only fitted through the y-residual, so all reach 1.
    for (int k = 0; k < n; ++k) EXPECT_NEAR(result.values[k][0], 1.0, 1e-7) << k;
  }
}

TEST(Optimizer, StopsAtTheIterationCap) {
  const FactorGraph graph = rosenbrockChain(2);
  const Values initial{Eigen::VectorXd::Constant(1, -1.2), Eigen::VectorXd::Constant(1, 1.0)};
  OptimizerOptions options;
  options.termination = Termination::afterIterations(2);
  const OptimizerResult result = optimize(graph, initial, options);
  EXPECT_EQ(result.status, OptimizerStatus::kMaxIterations);
  ASSERT_EQ(result.iterations.size(), 2u);
  for (const auto& report : result.iterations) {
    EXPECT_GE(report.solves, 1);
    EXPECT_GE(report.total_ms, report.linearize_ms);
    EXPECT_GE(report.linearize_ms, 0.0);
    EXPECT_GE(report.solve_ms, 0.0);
    EXPECT_EQ(report.active_rows, 2);
  }
  EXPECT_EQ(result.iterations[0].iteration, 1);
  EXPECT_EQ(result.iterations[1].iteration, 2);
  EXPECT_EQ(result.final_error, result.iterations.back().error);

  options.termination = Termination::afterIterations(0);
  const OptimizerResult none = optimize(graph, initial, options);
  EXPECT_EQ(none.status, OptimizerStatus::kMaxIterations);
  EXPECT_TRUE(none.iterations.empty());
  EXPECT_TRUE(bitIdentical(none.values, initial));
}

// The cap is the termination's: combining keeps the smaller one and adds the other conditions.
TEST(Optimizer, CombinedTerminationsKeepTheSmallerIterationCap) {
  const FactorGraph graph = rosenbrockChain(2);
  const Values initial{Eigen::VectorXd::Constant(1, -1.2), Eigen::VectorXd::Constant(1, 1.0)};
  OptimizerOptions options;
  ASSERT_EQ(options.termination.maxIterations().value_or(-1), 100);
  const std::atomic<bool> cancel{false};
  options.termination |= Termination::onCancel(cancel) || Termination::afterIterations(3);
  EXPECT_EQ(options.termination.maxIterations().value_or(-1), 3);
  const OptimizerResult capped = optimize(graph, initial, options);
  EXPECT_EQ(capped.status, OptimizerStatus::kMaxIterations);
  EXPECT_EQ(capped.iterations.size(), 3u);

  options.termination |= Termination::afterIterations(50);  // a larger cap changes nothing
  const OptimizerResult again = optimize(graph, initial, options);
  EXPECT_EQ(again.iterations.size(), 3u);
  EXPECT_TRUE(bitIdentical(again.values, capped.values));
}

TEST(Optimizer, DeadlineInThePastStopsBeforeTheFirstIteration) {
  const FactorGraph graph = rosenbrockChain(2);
  const Values initial{Eigen::VectorXd::Constant(1, -1.2), Eigen::VectorXd::Constant(1, 1.0)};
  OptimizerOptions options;
  options.termination = Termination::at(std::chrono::steady_clock::now() - std::chrono::seconds(1));
  const OptimizerResult result = optimize(graph, initial, options);
  EXPECT_EQ(result.status, OptimizerStatus::kDeadline);
  EXPECT_TRUE(result.iterations.empty());
  EXPECT_TRUE(bitIdentical(result.values, initial));
  EXPECT_EQ(result.final_error, result.initial_error);
}

TEST(Optimizer, DeadlinePassedDuringAnIterationStopsAfterIt) {
  const FactorGraph graph = rosenbrockChain(2);
  const Values initial{Eigen::VectorXd::Constant(1, -1.2), Eigen::VectorXd::Constant(1, 1.0)};
  OptimizerOptions options;
  options.termination = Termination::at(std::chrono::steady_clock::now() + std::chrono::hours(1));
  int calls = 0;
  OptimizerOptions* self = &options;
  options.project = [&](Values&) {
    if (++calls == 1) self->termination = Termination::at(std::chrono::steady_clock::now());
  };
  const OptimizerResult result = optimize(graph, initial, options);
  EXPECT_EQ(result.status, OptimizerStatus::kDeadline);
  EXPECT_EQ(result.iterations.size(), 1u);
}

TEST(Optimizer, CancelFlagStopsAtTheNextCheck) {
  const FactorGraph graph = rosenbrockChain(2);
  const Values initial{Eigen::VectorXd::Constant(1, -1.2), Eigen::VectorXd::Constant(1, 1.0)};
  std::atomic<bool> cancel{true};
  OptimizerOptions options;
  options.termination |= Termination::onCancel(cancel);
  const OptimizerResult before = optimize(graph, initial, options);
  EXPECT_EQ(before.status, OptimizerStatus::kCancelled);
  EXPECT_TRUE(before.iterations.empty());
  EXPECT_TRUE(bitIdentical(before.values, initial));

  // Set while the first candidate is evaluated: the next check (the next linearization or an LM
  // retry's solve) stops.
  cancel = false;
  options.project = [&](Values&) { cancel = true; };
  const OptimizerResult during = optimize(graph, initial, options);
  EXPECT_EQ(during.status, OptimizerStatus::kCancelled);
  EXPECT_EQ(during.iterations.size(), 1u);
  EXPECT_EQ(during.final_error, graph.error(during.values));
}

TEST(Optimizer, NonFiniteErrorsNeverSucceed) {
  FactorGraph graph;
  graph.addVariable(2);
  using Where = NonFiniteFactor::Where;
  for (const Method method : {Method::kLevenbergMarquardt, Method::kGaussNewton}) {
    OptimizerOptions options;
    options.method = method;
    {
      FactorGraph g = graph;
      g.add(std::make_shared<NonFiniteFactor>(0, Eigen::Vector2d(1.0, 2.0), Where::kError));
      const OptimizerResult result = optimize(g, {Eigen::Vector2d::Zero()}, options);
      EXPECT_EQ(result.status, OptimizerStatus::kFailed);
      EXPECT_TRUE(std::isnan(result.initial_error));
      EXPECT_TRUE(result.iterations.empty());
    }
    {
      FactorGraph g = graph;
      g.add(std::make_shared<NonFiniteFactor>(0, Eigen::Vector2d(1.0, 2.0), Where::kJacobian));
      const OptimizerResult result = optimize(g, {Eigen::Vector2d::Zero()}, options);
      EXPECT_EQ(result.status, OptimizerStatus::kFailed);
      ASSERT_EQ(result.iterations.size(), 1u);
      EXPECT_FALSE(result.iterations[0].accepted);
    }
  }
  // Non-finite beyond x0 > 0.5 while the minimum is at x0 = 1: LM rejects those candidates and
  // stops at the edge without ever accepting a non-finite error.
  FactorGraph g = graph;
  g.add(
      std::make_shared<NonFiniteFactor>(0, Eigen::Vector2d(1.0, 2.0), Where::kAboveThreshold, 0.5));
  const OptimizerResult lm = optimize(g, {Eigen::Vector2d::Zero()}, {});
  EXPECT_TRUE(std::isfinite(lm.final_error));
  EXPECT_LE(lm.values[0][0], 0.5);
  if (lm.status == OptimizerStatus::kConverged) {
    EXPECT_LT(lm.final_error, lm.initial_error);
  }
  OptimizerOptions gn;
  gn.method = Method::kGaussNewton;
  EXPECT_EQ(optimize(g, {Eigen::Vector2d::Zero()}, gn).status, OptimizerStatus::kFailed);
}

TEST(Optimizer, ProjectionHookIsAppliedToEveryCandidate) {
  // Minimum at x = (1, 2); the hook clamps into x <= 0.5 componentwise.
  FactorGraph graph;
  graph.addVariable(2);
  graph.add(std::make_shared<LinearFactor>(
      std::vector<int>{0}, std::vector<Eigen::MatrixXd>{Eigen::Matrix2d::Identity()},
      Eigen::Vector2d(1.0, 2.0), NoiseModel::isotropic(2, 1.0)));
  OptimizerOptions options;
  int calls = 0;
  options.project = [&](Values& v) {
    ++calls;
    v[0] = v[0].cwiseMin(0.5);
  };
  const OptimizerResult result = optimize(graph, {Eigen::Vector2d(-1.0, 0.0)}, options);
  EXPECT_EQ(result.status, OptimizerStatus::kConverged);
  EXPECT_GT(calls, 0);
  EXPECT_EQ(result.values[0], Eigen::Vector2d(0.5, 0.5));
  EXPECT_DOUBLE_EQ(result.final_error, 0.5 * (0.25 + 2.25));

  options.project = [](Values& v) { v[0].resize(3); };
  EXPECT_THROW(optimize(graph, {Eigen::Vector2d::Zero()}, options), std::logic_error);
}

// A nonlinear problem with hinge rows that switch on and off: a chain (or not) of 24 variables
// of size 6, binary sine factors and unary hinges, some rows inactive.
class SineFactor final : public cast::graph::Factor {
 public:
  SineFactor(int a, int b, std::shared_ptr<const NoiseModel> noise)
      : Factor({a, b}, std::move(noise)) {}
  void evaluate(const Values& values, Eigen::Ref<Eigen::VectorXd> e,
                std::vector<Eigen::MatrixXd>* H, const cast::graph::EvalContext& ctx) const override {
    e = errorOf(values, H, ctx);
  }
  Eigen::VectorXd errorOf(const Values& values, std::vector<Eigen::MatrixXd>* H,
                          const cast::graph::EvalContext&) const {
    const Eigen::VectorXd& x = values[keys()[0]];
    const Eigen::VectorXd& y = values[keys()[1]];
    if (H != nullptr) {
      (*H)[0] = x.array().cos().matrix().asDiagonal();
      (*H)[1] = -0.5 * Eigen::MatrixXd::Identity(y.size(), y.size());
    }
    return x.array().sin().matrix() - 0.5 * y + Eigen::VectorXd::Constant(x.size(), 0.1);
  }
};

FactorGraph hingeProblem(bool chain, bool padded, unsigned seed) {
  std::mt19937 rng(seed);
  FactorGraph graph;
  const int n = 24;
  const int size = 6;
  for (int k = 0; k < n; ++k) graph.addVariable(size);
  for (int k = 0; k + 1 < n; ++k) {
    graph.add(std::make_shared<SineFactor>(k, k + 1, NoiseModel::isotropic(size, 0.5)));
  }
  if (!chain) {
    for (int k = 0; k + 5 < n; k += 5) {
      graph.add(std::make_shared<SineFactor>(k + 5, k, NoiseModel::isotropic(size, 1.0)));
    }
  }
  for (int k = 0; k < n; ++k) {
    const int rows = 20;
    const Eigen::VectorXd sigmas = Eigen::VectorXd::LinSpaced(rows, 0.1, 0.3);
    auto hinge = std::make_shared<HingeFactor>(
        k, randomMatrix(rows, size, rng), randomMatrix(rows, 1, rng), NoiseModel::diagonal(sigmas));
    if (!padded) {
      graph.add(hinge);
      continue;
    }
    // The same hinge with 15 extra all-zero rows interleaved.
    std::vector<int> positions;
    Eigen::VectorXd padded_sigmas = Eigen::VectorXd::Constant(rows + 15, 0.7);
    for (int r = 0; r < rows; ++r) {
      positions.push_back(r + std::min(r, 15));
      padded_sigmas[positions.back()] = sigmas[r];
    }
    graph.add(
        std::make_shared<PaddedFactor>(hinge, positions, NoiseModel::diagonal(padded_sigmas)));
  }
  return graph;
}

Values randomValues(const FactorGraph& graph, unsigned seed) {
  std::mt19937 rng(seed);
  Values values;
  for (const int size : graph.variableSizes()) values.push_back(randomMatrix(size, 1, rng));
  return values;
}

TEST(Optimizer, ResultsAreBitIdenticalForAnyThreadCount) {
  for (const bool chain : {true, false}) {
    for (const Solver solver : {Solver::kCholmod, Solver::kAuto}) {
      const FactorGraph graph = hingeProblem(chain, false, 31);
      const Values initial = randomValues(graph, 32);
      OptimizerOptions options;
      options.solver = solver;
      options.threads = 1;
      const OptimizerResult one = optimize(graph, initial, options);
      EXPECT_EQ(one.status, OptimizerStatus::kConverged);
      EXPECT_GT(one.iterations.size(), 2u);
      EXPECT_LT(one.final_error, 0.5 * one.initial_error);
      // Some hinge rows were inactive at some point.
      EXPECT_LT(one.iterations.front().active_rows,
                static_cast<int>((graph.variableCount() - 1) * 6 + graph.variableCount() * 20));
      for (const int threads : {2, 3, 0}) {
        options.threads = threads;
        const OptimizerResult other = optimize(graph, initial, options);
        EXPECT_TRUE(bitIdentical(one.values, other.values)) << threads;
        EXPECT_EQ(one.final_error, other.final_error);
        ASSERT_EQ(one.iterations.size(), other.iterations.size());
        for (std::size_t i = 0; i < one.iterations.size(); ++i) {
          EXPECT_EQ(one.iterations[i].error, other.iterations[i].error);
          EXPECT_EQ(one.iterations[i].lambda, other.iterations[i].lambda);
          EXPECT_EQ(one.iterations[i].active_rows, other.iterations[i].active_rows);
        }
      }
    }
  }
}

TEST(Optimizer, AllZeroRowsChangeNothing) {
  for (const bool chain : {true, false}) {
    const FactorGraph plain = hingeProblem(chain, false, 41);
    const FactorGraph padded = hingeProblem(chain, true, 41);
    const Values initial = randomValues(plain, 42);
    EXPECT_NEAR(plain.error(initial), padded.error(initial), 1e-12 * plain.error(initial));
    const OptimizerResult a = optimize(plain, initial, {});
    const OptimizerResult b = optimize(padded, initial, {});
    EXPECT_EQ(a.status, b.status);
    ASSERT_EQ(a.iterations.size(), b.iterations.size());
    for (std::size_t i = 0; i < a.iterations.size(); ++i) {
      EXPECT_EQ(a.iterations[i].active_rows, b.iterations[i].active_rows);
    }
    EXPECT_LT(maxDifference(a.values, b.values), 1e-12);
    EXPECT_NEAR(a.final_error, b.final_error, 1e-12 * a.final_error);
  }
}

TEST(Optimizer, UnconstrainedVariableIsDampedByLevenbergMarquardtOnly) {
  FactorGraph graph;
  graph.addVariable(2);
  graph.addVariable(3);  // no factor touches it
  graph.add(std::make_shared<LinearFactor>(
      std::vector<int>{0}, std::vector<Eigen::MatrixXd>{Eigen::Matrix2d::Identity()},
      Eigen::Vector2d(1.0, 2.0), NoiseModel::isotropic(2, 1.0)));
  const Values initial{Eigen::Vector2d::Zero(), Eigen::Vector3d(4.0, 5.0, 6.0)};
  const OptimizerResult lm = optimize(graph, initial, {});
  EXPECT_EQ(lm.status, OptimizerStatus::kConverged);
  EXPECT_LT((lm.values[0] - Eigen::Vector2d(1.0, 2.0)).norm(), 1e-6);
  EXPECT_EQ(lm.values[1], initial[1]);
  OptimizerOptions gn;
  gn.method = Method::kGaussNewton;
  EXPECT_EQ(optimize(graph, initial, gn).status, OptimizerStatus::kFailed);  // singular
}

TEST(Optimizer, GaussNewtonDivergesWhereLevenbergMarquardtConverges) {
  // e = atan(x) from x = 2: every Gauss-Newton step overshoots further (x = -3.5, 13.9, ...);
  // LM's damping and step rejection converge to 0.
  class Atan final : public cast::graph::Factor {
   public:
    Atan() : Factor({0}, NoiseModel::isotropic(1, 1.0)) {}
    void evaluate(const Values& v, Eigen::Ref<Eigen::VectorXd> e, std::vector<Eigen::MatrixXd>* H,
                  const cast::graph::EvalContext&) const override {
      const double x = v[0][0];
      if (H != nullptr) (*H)[0](0, 0) = 1.0 / (1.0 + x * x);
      e[0] = std::atan(x);
    }
  };
  FactorGraph graph;
  graph.addVariable(1);
  graph.add(std::make_shared<Atan>());
  const Values initial{Eigen::VectorXd::Constant(1, 2.0)};
  OptimizerOptions gn;
  gn.method = Method::kGaussNewton;
  const OptimizerResult diverged = optimize(graph, initial, gn);
  // It ends on the flat asymptote (error pi^2 / 8 to the last bit): stationary, but above where
  // it started, so a failure.
  EXPECT_EQ(diverged.status, OptimizerStatus::kFailed);
  EXPECT_GT(diverged.iterations.at(0).error, diverged.initial_error);  // taken anyway
  OptimizerOptions lm;
  lm.absolute_error = 1e-20;
  const OptimizerResult converged = optimize(graph, initial, lm);
  EXPECT_EQ(converged.status, OptimizerStatus::kConverged);
  EXPECT_NEAR(converged.values[0][0], 0.0, 1e-9);
  bool rejected_some = false;
  for (const auto& report : converged.iterations) rejected_some |= report.solves > 1;
  EXPECT_TRUE(rejected_some);
}

TEST(Optimizer, PerfectInitialValuesConvergeWithoutIterating) {
  const FactorGraph graph = rosenbrockChain(3);
  const OptimizerResult result = optimize(graph, constantValues(3, 1.0), {});
  EXPECT_EQ(result.status, OptimizerStatus::kConverged);
  EXPECT_TRUE(result.iterations.empty());
  EXPECT_EQ(result.final_error, 0.0);
}

TEST(Optimizer, BadInputsThrow) {
  const FactorGraph graph = rosenbrockChain(3);
  auto expectThrowsWith = [](const std::function<void()>& f, const std::string& text) {
    try {
      f();
      FAIL() << "expected std::invalid_argument containing \"" << text << "\"";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    }
  };
  expectThrowsWith([&] { optimize(graph, constantValues(2, 0.0)); }, "expected 3 variable values");
  Values wrong = constantValues(3, 0.0);
  wrong[1] = Eigen::Vector2d::Zero();
  expectThrowsWith([&] { optimize(graph, wrong); }, "values[1] has size 2, expected 1");
  OptimizerOptions options;
  options.threads = -1;
  expectThrowsWith([&] { optimize(graph, constantValues(3, 0.0), options); }, "threads >= 0");
  options = {};
  options.lambda_factor = 1.0;
  expectThrowsWith([&] { optimize(graph, constantValues(3, 0.0), options); }, "lambda_factor > 1");
  options = {};
  options.solver = Solver::kBlockTridiagonal;
  const FactorGraph loop = hingeProblem(false, false, 1);
  expectThrowsWith([&] { optimize(loop, randomValues(loop, 2), options); }, "kBlockTridiagonal");
}

// Factors that break their contract, or throw.
class BrokenFactor final : public cast::graph::Factor {
 public:
  enum class How { kResizesJacobian, kThrows };
  BrokenFactor(int key, How how) : Factor({key}, NoiseModel::isotropic(2, 1.0)), how_(how) {}
  void evaluate(const Values& values, Eigen::Ref<Eigen::VectorXd> e,
                std::vector<Eigen::MatrixXd>* H, const cast::graph::EvalContext& ctx) const override {
    e = errorOf(values, H, ctx);
  }
  Eigen::VectorXd errorOf(const Values& values, std::vector<Eigen::MatrixXd>* H,
                          const cast::graph::EvalContext&) const {
    if (how_ == How::kThrows && H != nullptr) {
      throw std::runtime_error("factor at key " + std::to_string(keys()[0]) + " failed");
    }
    if (H != nullptr) {
      (*H)[0].setIdentity();
      if (how_ == How::kResizesJacobian) (*H)[0].resize(3, 2);
    }
    return values[keys()[0]] - Eigen::Vector2d(1.0, 1.0);
  }

 private:
  How how_;
};

TEST(Optimizer, BrokenFactorsThrowNamingTheFactor) {
  using How = BrokenFactor::How;
  // (An error of the wrong size cannot be written: evaluate() fills a buffer of dim() entries.)
  for (const How how : {How::kResizesJacobian}) {
    FactorGraph graph;
    graph.addVariable(2);
    graph.add(std::make_shared<BrokenFactor>(0, how));
    try {
      optimize(graph, {Eigen::Vector2d::Zero()});
      FAIL() << "expected std::logic_error";
    } catch (const std::logic_error& e) {
      const std::string text = e.what();
      EXPECT_NE(text.find("factor 0"), std::string::npos) << text;
      EXPECT_NE(text.find("resized"), std::string::npos)
          << text;
    }
  }
  // An exception thrown by a factor on a worker thread reaches the caller.
  FactorGraph graph;
  for (int k = 0; k < 8; ++k) {
    graph.addVariable(2);
    graph.add(std::make_shared<BrokenFactor>(k, BrokenFactor::How::kThrows));
  }
  OptimizerOptions options;
  options.threads = 2;
  try {
    optimize(graph, Values(8, Eigen::Vector2d::Zero()), options);
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "factor at key 0 failed");  // the lowest thread's (its factors first)
  }
}

TEST(Optimizer, StatusNames) {
  EXPECT_STREQ(cast::graph::optimizerStatusName(OptimizerStatus::kConverged), "converged");
  EXPECT_STREQ(cast::graph::optimizerStatusName(OptimizerStatus::kMaxIterations), "max_iterations");
  EXPECT_STREQ(cast::graph::optimizerStatusName(OptimizerStatus::kDeadline), "deadline");
  EXPECT_STREQ(cast::graph::optimizerStatusName(OptimizerStatus::kCancelled), "cancelled");
  EXPECT_STREQ(cast::graph::optimizerStatusName(OptimizerStatus::kFailed), "failed");
}

}  // namespace
