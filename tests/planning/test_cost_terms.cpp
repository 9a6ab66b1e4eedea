// The optimizer's cost terms as one list: the graph holds exactly the listed terms' factors (plus
// its structure), each term's sigma is the one its noise uses, the attempt schedule scales each
// sigma by its term's own factor, the margins grow from a close end as documented, and the
// report and the terms' factors agree with the graph's error.

#include "cast/planning/cost_terms.hpp"
#include "cast/planning/gpmp.hpp"
#include "support/cable_fixture.hpp"
#include "support/collision_fixture.hpp"
#include "support/gpmp_fixtures.hpp"
#include "support/meshes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>

namespace cast::planning {
namespace {

using testing::boxOnTheLine;

TEST(CostTerms, TheListNamesEachTermOnceWithADefaultAndABuilder) {
  std::set<std::string> names;
  for (const CostTerm& term : costTerms()) {
    EXPECT_TRUE(names.insert(std::string(term.name)).second) << term.name;
    EXPECT_GT(term.sigma, 0.0) << term.name;
    EXPECT_GT(term.attempt_scale, 0.0) << term.name;
    EXPECT_LE(term.attempt_scale, 1.0) << term.name;  // later attempts never weaken a term
    EXPECT_FALSE(term.doc.empty()) << term.name;
    EXPECT_TRUE(term.build) << term.name;
  }
  for (const char* structural : {"prior", "ends", "measurements", "plan"}) {
    EXPECT_EQ(names.count(structural), 0u) << structural << " is the graph's, not a term";
  }
}

TEST(CostTerms, TheGraphHoldsTheListedTermsWithTheirSigmas) {
  const GpmpProblem problem = boxOnTheLine();
  GpmpOptions options;
  options.sigmas.set("obstacle", 0.005);
  const GpmpGraph built = buildGpmpGraph(problem, options);
  ASSERT_EQ(built.term_of.size(), built.graph.factors().size());
  std::set<std::string> seen;
  const int n = options.support_states;
  int per_state = 0;
  for (std::size_t f = 0; f < built.term_of.size(); ++f) {
    const std::string term(built.term_of[f]);
    seen.insert(term);
    if (term == "limits" || term == "velocity") ++per_state;
    if (term == "obstacle") {
      // The noise is the term's sigma: whitening 1 gives 1 / sigma.
      Eigen::MatrixXd one = Eigen::MatrixXd::Ones(built.graph.factors()[f]->dim(), 1);
      built.graph.factors()[f]->noise().whiten(one);
      EXPECT_DOUBLE_EQ(one(0, 0), 1.0 / 0.005);
    }
  }
  EXPECT_EQ(seen, (std::set<std::string>{"ends", "prior", "obstacle", "self", "limits",
                                         "velocity"}));
  EXPECT_EQ(per_state, 2 * n);  // the limit terms: one factor each per support state
  // The report sums to the graph's error and names what the graph holds.
  const CostReport report = built.terms(built.graph, built.initial);
  EXPECT_NEAR(report.total(), built.graph.error(built.initial), 1e-9 * report.total());
  EXPECT_GT(report["obstacle"], 0.0);  // the straight line passes the box within the margin
  EXPECT_EQ(report["no_such_term"], 0.0);
}

// The cable term is in the graph only with cable models and the option on: at every support state
// and interpolated point, with its sigma, its margins grown like the obstacle term's.
TEST(CostTerms, TheCableTermNeedsModelsAndItsOption) {
  GpmpProblem problem = boxOnTheLine();
  GpmpOptions options;
  auto count = [](const GpmpGraph& built, int* interpolated) {
    int cable = 0;
    *interpolated = 0;
    for (std::size_t f = 0; f < built.term_of.size(); ++f) {
      if (built.term_of[f] != "cable") continue;
      ++cable;
      *interpolated += built.graph.factors()[f]->keys().size() == 2;
    }
    return cable;
  };
  int interpolated = 0;
  EXPECT_EQ(count(buildGpmpGraph(problem, options), &interpolated), 0);  // no models
  problem.cables = testing::barLabCableModels();
  options.sigmas.set("cable", 0.01);
  const GpmpGraph built = buildGpmpGraph(problem, options);
  const int n = options.support_states;
  EXPECT_EQ(count(built, &interpolated), n + (n - 1) * built.interpolation);
  EXPECT_EQ(interpolated, (n - 1) * built.interpolation);
  for (std::size_t f = 0; f < built.term_of.size(); ++f) {
    if (built.term_of[f] != "cable") continue;
    EXPECT_EQ(built.graph.factors()[f]->dim(), 2 * 2 * 10);  // 2 cables x 2 branches x 10 points
    Eigen::MatrixXd one = Eigen::MatrixXd::Ones(built.graph.factors()[f]->dim(), 1);
    built.graph.factors()[f]->noise().whiten(one);
    EXPECT_DOUBLE_EQ(one(0, 0), 1.0 / 0.01);
    break;
  }
  const CostReport report = built.terms(built.graph, built.initial);
  EXPECT_NEAR(report.total(), built.graph.error(built.initial), 1e-9 * report.total());
  options.cable = false;
  EXPECT_EQ(count(buildGpmpGraph(problem, options), &interpolated), 0);
}

TEST(CostTerms, AttemptsScaleEachSigmaByItsTerm) {
  TermSigmas sigmas;
  sigmas.set("self", 0.04);
  const TermSigmas next = sigmas.strengthened();
  for (const CostTerm& term : costTerms()) {
    EXPECT_DOUBLE_EQ(next[term.name], sigmas[term.name] * term.attempt_scale) << term.name;
  }
  EXPECT_DOUBLE_EQ(next["obstacle"], 0.01);  // halved: 4x the weight
  EXPECT_DOUBLE_EQ(next["self"], 0.02);
  EXPECT_DOUBLE_EQ(next["limits"], sigmas["limits"]);
  EXPECT_THROW(sigmas["no_such_term"], std::invalid_argument);
  EXPECT_THROW(sigmas.set("self", std::nan("")), std::invalid_argument);
}

TEST(CostTerms, MarginsGrowFromACloseEndAndAreQuantized) {
  const GpmpProblem problem = boxOnTheLine();
  GpmpOptions options;
  options.margin_growth = 0.5;
  const graph::Values initial;
  const std::vector<double> moved = {0.0, 0.013, 0.105, 0.3, 0.4};  // from the start; total 0.4
  const CostTermSetup setup{problem, options, initial, moved, 0.02};
  // Start 0.032 m clear, goal far: 0.032 + 0.5 x moved, at most 0.10, down to 5 mm steps.
  const std::vector<double> margins = setup.margins(0.10, 0.032, 1.0);
  ASSERT_EQ(margins.size(), moved.size());
  EXPECT_DOUBLE_EQ(margins[0], 0.03);   // 0.032
  EXPECT_DOUBLE_EQ(margins[1], 0.035);  // 0.0385
  EXPECT_DOUBLE_EQ(margins[2], 0.08);   // 0.0845
  EXPECT_DOUBLE_EQ(margins[3], 0.10);   // 0.182: the full margin
  EXPECT_DOUBLE_EQ(margins[4], 0.10);
  // A goal inside the margin limits the end the same way; a negative clearance gives 0.
  const std::vector<double> both = setup.margins(0.10, -0.01, 0.0);
  EXPECT_DOUBLE_EQ(both.front(), 0.0);
  EXPECT_DOUBLE_EQ(both.back(), 0.0);
}

}  // namespace
}  // namespace cast::planning
