// The incremental solver against batch solves of the same graph: equal answers (linear and
// nonlinear chains), re-elimination of only the suffix a new factor touches, fixed variables held
// exactly, thread-count independence, and refused factors that leave the graph as it was.

#include "cast/graph/incremental_solver.hpp"

#include "graph_test_factors.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <random>

namespace {

using namespace cast::graph;
using cast::Termination;
using cast::graph::testing::LinearFactor;

constexpr int kSize = 3;

// e = |x - centre| - range: a smooth nonlinear factor (away from the centre).
class RangeFactor final : public Factor {
 public:
  RangeFactor(int key, Eigen::Vector3d centre, double range, double sigma)
      : Factor({key}, NoiseModel::isotropic(1, sigma)), centre_(centre), range_(range) {}
  void evaluate(const Values& values, Eigen::Ref<Eigen::VectorXd> e,
                std::vector<Eigen::MatrixXd>* H, const EvalContext& ctx) const override {
    e = errorOf(values, H, ctx);
  }
  Eigen::VectorXd errorOf(const Values& values, std::vector<Eigen::MatrixXd>* H,
                          const EvalContext&) const {
    const Eigen::Vector3d d = values[keys()[0]] - centre_;
    const double n = d.norm();
    if (H != nullptr) (*H)[0] = (d / n).transpose();
    return Eigen::VectorXd::Constant(1, n - range_);
  }

 private:
  Eigen::Vector3d centre_;
  double range_;
};

std::shared_ptr<const Factor> prior(int key, const Eigen::Vector3d& at, double sigma) {
  return std::make_shared<LinearFactor>(std::vector<int>{key},
                                        std::vector<Eigen::MatrixXd>{Eigen::Matrix3d::Identity()},
                                        at, NoiseModel::isotropic(kSize, sigma));
}

// x_{k+1} - x_k = step, with noise.
std::shared_ptr<const Factor> between(int key, const Eigen::Vector3d& step, double sigma) {
  return std::make_shared<LinearFactor>(
      std::vector<int>{key, key + 1},
      std::vector<Eigen::MatrixXd>{-Eigen::Matrix3d::Identity(), Eigen::Matrix3d::Identity()}, step,
      NoiseModel::isotropic(kSize, sigma));
}

// A chain of n variables: priors at both ends, odometry between neighbours, and (nonlinear) range
// factors on every third variable.
FactorGraph chain(int n, bool nonlinear, unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.05);
  FactorGraph graph;
  for (int k = 0; k < n; ++k) graph.addVariable(kSize);
  graph.add(prior(0, Eigen::Vector3d::Zero(), 0.01));
  graph.add(prior(n - 1, Eigen::Vector3d(n - 1.0, 0.0, 0.0), 0.01));
  for (int k = 0; k + 1 < n; ++k) {
    graph.add(between(k, Eigen::Vector3d(1.0 + noise(rng), noise(rng), noise(rng)), 0.1));
    if (nonlinear && k % 3 == 1) {
      graph.add(std::make_shared<RangeFactor>(k, Eigen::Vector3d(k, 2.0, 0.0), 1.5, 0.05));
    }
  }
  return graph;
}

Values initialValues(int n) {
  Values values;
  for (int k = 0; k < n; ++k) values.push_back(Eigen::Vector3d(k + 0.3, -0.2, 0.1));
  return values;
}

// The converged batch answer (LM to working precision).
Values batch(const FactorGraph& graph, const Values& initial) {
  OptimizerOptions options;
  options.termination = Termination::afterIterations(500);
  options.relative_decrease = 1e-15;
  options.absolute_decrease = 0.0;
  const OptimizerResult result = optimize(graph, initial, options);
  EXPECT_EQ(result.status, OptimizerStatus::kConverged);
  return result.values;
}

double largestDifference(const Values& a, const Values& b) {
  double worst = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    worst = std::max(worst, (a[k] - b[k]).cwiseAbs().maxCoeff());
  }
  return worst;
}

// A measurement of variable k (a strong prior pulling it off the chain's answer).
std::shared_ptr<const Factor> measurement(int k) {
  return prior(k, Eigen::Vector3d(k + 0.0, 0.4, -0.3), 0.02);
}

IncrementalOptions exact() {
  IncrementalOptions options;
  options.relinearize_threshold = 1e-10;
  options.max_passes = 100;
  return options;
}

TEST(IncrementalSolver, LinearChainMatchesTheBatchSolveAfterEachMeasurement) {
  const int n = 20;
  IncrementalSolver solver(chain(n, false), initialValues(n), exact());
  EXPECT_EQ(largestDifference(solver.estimate(), initialValues(n)), 0.0);  // no step yet
  EXPECT_EQ(solver.update().status, OptimizerStatus::kConverged);
  EXPECT_LT(largestDifference(solver.estimate(), batch(solver.graph(), initialValues(n))), 1e-9);
  for (const int k : {3, 11, 17}) {
    const IncrementalReport report = solver.update({measurement(k)});
    EXPECT_EQ(report.status, OptimizerStatus::kConverged);
    const Values reference = batch(solver.graph(), initialValues(n));
    EXPECT_LT(largestDifference(solver.estimate(), reference), 1e-9) << "measurement at " << k;
  }
  EXPECT_EQ(solver.graph().factors().size(), chain(n, false).factors().size() + 3);
}

TEST(IncrementalSolver, NonlinearChainMatchesTheConvergedBatchSolve) {
  const int n = 25;
  IncrementalSolver solver(chain(n, true), initialValues(n), exact());
  EXPECT_EQ(solver.update().status, OptimizerStatus::kConverged);
  EXPECT_LT(largestDifference(solver.estimate(), batch(solver.graph(), initialValues(n))), 1e-6);
  const double before = solver.error();
  const Values previous = solver.estimate();
  const IncrementalReport report = solver.update({measurement(12)});
  EXPECT_EQ(report.status, OptimizerStatus::kConverged);
  EXPECT_GT(report.passes, 1);  // nonlinear: relinearized at least once
  const Values reference = batch(solver.graph(), previous);
  EXPECT_LT(largestDifference(solver.estimate(), reference), 1e-6);
  // The cost of the new graph went down from where the measurement found the estimate.
  EXPECT_LT(solver.error(), solver.graph().error(previous));
  EXPECT_GT(solver.error(), before);  // the measurement disagrees with the old answer
}

TEST(IncrementalSolver, AFactorAtKReEliminatesOnlyFromK) {
  const int n = 30;
  // A linear chain needs no relinearization: with a threshold above every move, a measurement
  // is one pass that linearizes only the new factor.
  IncrementalOptions options;
  options.relinearize_threshold = 10.0;
  IncrementalSolver solver(chain(n, false), initialValues(n), options);
  solver.update();
  for (const int k : {25, 12, 4}) {
    const IncrementalReport report = solver.update({measurement(k)});
    EXPECT_EQ(report.status, OptimizerStatus::kConverged);
    EXPECT_EQ(report.first_key, k);
    EXPECT_EQ(report.passes, 1);
    EXPECT_EQ(report.relinearized, 1);  // only the new factor
  }
  EXPECT_LT(largestDifference(solver.estimate(), batch(solver.graph(), initialValues(n))), 1e-9);
}

TEST(IncrementalSolver, FixedVariablesKeepTheirEstimateAndTheRestIsTheConstrainedOptimum) {
  const int n = 20;
  const int past = 8;
  IncrementalSolver solver(chain(n, true), initialValues(n), exact());
  solver.update();
  const Values before = solver.estimate();
  solver.fix(0, past);
  EXPECT_TRUE(solver.fixed(past - 1));
  EXPECT_FALSE(solver.fixed(past));
  const IncrementalReport report = solver.update({measurement(past + 2)});
  EXPECT_EQ(report.status, OptimizerStatus::kConverged);
  for (int k = 0; k < past; ++k) {
    EXPECT_EQ(solver.estimate()[k], before[k]) << "fixed variable " << k << " moved";
  }
  EXPECT_GT((solver.estimate()[past + 2] - before[past + 2]).norm(), 0.1);
  // The batch optimum with the past pinned by very strong priors: the same answer.
  FactorGraph pinned = solver.graph();
  for (int k = 0; k < past; ++k) pinned.add(prior(k, before[k], 1e-8));
  EXPECT_LT(largestDifference(solver.estimate(), batch(pinned, before)), 1e-6);
}

TEST(IncrementalSolver, ResultsDoNotDependOnTheThreadCount) {
  const int n = 40;
  IncrementalOptions one = exact();
  one.threads = 1;
  IncrementalOptions two = exact();
  two.threads = 2;
  IncrementalSolver a(chain(n, true), initialValues(n), one);
  IncrementalSolver b(chain(n, true), initialValues(n), two);
  a.update();
  b.update();
  for (const int k : {5, 30}) {
    a.update({measurement(k)});
    b.update({measurement(k)});
    for (int v = 0; v < n; ++v) EXPECT_EQ(a.estimate()[v], b.estimate()[v]);
  }
}

TEST(IncrementalSolver, RefusesFactorsOffTheChainAndKeepsTheGraph) {
  const int n = 10;
  IncrementalSolver solver(chain(n, false), initialValues(n));
  const std::size_t factors = solver.graph().factors().size();
  const Values estimate = solver.estimate();
  auto skip = std::make_shared<LinearFactor>(
      std::vector<int>{2, 4},
      std::vector<Eigen::MatrixXd>{Eigen::Matrix3d::Identity(), Eigen::Matrix3d::Identity()},
      Eigen::Vector3d::Zero(), NoiseModel::isotropic(kSize, 1.0));
  EXPECT_THROW(solver.update({measurement(1), skip}), std::invalid_argument);
  EXPECT_THROW(solver.update({measurement(n)}), std::invalid_argument);
  EXPECT_THROW(solver.update({nullptr}), std::invalid_argument);
  EXPECT_EQ(solver.graph().factors().size(), factors);
  EXPECT_EQ(largestDifference(solver.estimate(), estimate), 0.0);
  EXPECT_THROW(solver.fix(3, n + 1), std::out_of_range);

  FactorGraph loop = chain(n, false);
  loop.add(skip);
  EXPECT_THROW(IncrementalSolver(std::move(loop), initialValues(n)), std::invalid_argument);
  IncrementalOptions bad;
  bad.max_passes = 0;
  EXPECT_THROW(IncrementalSolver(chain(n, false), initialValues(n), bad), std::invalid_argument);
}

TEST(IncrementalSolver, ACancelledUpdateKeepsItsFactorsForTheNextOne) {
  const int n = 12;
  IncrementalOptions options;
  options.relinearize_threshold = 10.0;  // linear: one pass folds a measurement in
  IncrementalSolver solver(chain(n, false), initialValues(n), options);
  solver.update();
  const Values before = solver.estimate();
  const std::atomic<bool> cancel = true;
  const Termination stop = Termination::onCancel(cancel);
  EXPECT_EQ(solver.update({measurement(6)}, stop).status, OptimizerStatus::kCancelled);
  EXPECT_EQ(largestDifference(solver.estimate(), before), 0.0);
  const Termination late = Termination::at(Termination::Clock::now());
  EXPECT_EQ(solver.update({}, late).status, OptimizerStatus::kDeadline);
  const IncrementalReport report = solver.update();
  EXPECT_EQ(report.status, OptimizerStatus::kConverged);
  EXPECT_EQ(report.first_key, 6);
  EXPECT_LT(largestDifference(solver.estimate(), batch(solver.graph(), initialValues(n))), 1e-9);
}

}  // namespace
