// No evaluation allocates: every factor of a trajectory chain (GP prior, state prior, obstacle
// and self-collision costs and the cable cost unary and interpolated, joint and velocity limits),
// evaluated with a
// solver's buffers and a workspace from the graph's factory, errors and Jacobians and zero
// regions, with the global operator new counting inside the measured region.

#include "cast/costs/cable_cost.hpp"
#include "cast/costs/collision_costs.hpp"
#include "cast/costs/cost_factors.hpp"
#include "cast/gp/gp_prior.hpp"
#include "cast/graph/factor_graph.hpp"
#include "support/cable_fixture.hpp"
#include "support/collision_fixture.hpp"
#include "support/meshes.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

namespace {

std::atomic<bool> counting{false};
std::atomic<long> allocations{0};

}  // namespace

// The binary's allocation functions: count while `counting` is set. (GCC pairs the replaced
// operator new with std::free at inlined call sites and warns; the pair is malloc/free.)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t size) {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}

namespace cast::costs {
namespace {

TEST(CostFactors, EvaluationsWithAWorkspaceAllocateNothing) {
  const auto model = testing::barLabCollision();
  geometry::FieldOptions options;
  options.cell_m = 0.02;
  options.max_distance_m = 0.5;
  options.margin_m = 0.5;
  const auto field = std::make_shared<const geometry::DistanceField>(geometry::DistanceField::build(
      {{"box", testing::placedBox({0.4, 0.4, 0.3}, {5.47, 2.0, 1.35})}}, options));
  const int dof = model->robot().dof();
  auto obstacle = std::make_shared<const ObstacleCost>(model, field, 0.10);
  auto self = std::make_shared<const SelfCollisionCost>(model, 0.05);
  auto limits = std::make_shared<const JointLimitCost>(model->robot(), 0.0);
  // Robot1's cable hangs beside its forearm over the box: a wide margin makes its hinges active.
  // With the tool loops' envelopes (two bins each): their rows are evaluated too.
  const auto cables = testing::withTestEnvelopes(testing::barLabCableModels());
  auto cable = std::make_shared<const CableCost>(model, field, cables, 1.0, 0.05);
  auto cable_free = std::make_shared<const CableCost>(model, field, cables, 0.0, 0.0);

  graph::FactorGraph graph;
  graph.setWorkspaceFactory(workspaceFactory(model, cables));
  graph.addVariable(2 * dof);
  graph.addVariable(2 * dof);
  const auto at = gp::GpInterpolation::at(0.1, 0.25);
  graph.add(std::make_shared<gp::StatePriorFactor>(0, Eigen::VectorXd::Zero(2 * dof),
                                                   graph::NoiseModel::isotropic(2 * dof, 1e-4)));
  graph.add(std::make_shared<gp::GpPriorFactor>(0, 1, Eigen::VectorXd::Ones(dof), 0.25));
  for (const std::shared_ptr<const ConfigurationCost>& cost :
       std::initializer_list<std::shared_ptr<const ConfigurationCost>>{obstacle, self, limits,
                                                                       cable, cable_free}) {
    const auto noise = graph::NoiseModel::isotropic(cost->dim(), 0.02);
    graph.add(std::make_shared<UnaryCostFactor>(cost, 0, noise));
    graph.add(std::make_shared<InterpolatedCostFactor>(cost, 0, 1, at, noise));
  }
  graph.add(std::make_shared<VelocityLimitFactor>(0, Eigen::VectorXd::Constant(dof, 1.0),
                                                  graph::NoiseModel::isotropic(dof, 0.01)));
  // Robot1 over the box (obstacle hinges active), robot2 far away (its zero regions exist).
  Eigen::VectorXd x(2 * dof);
  x << testing::reachingDown(), Eigen::VectorXd::Constant(dof, 0.1);
  const graph::Values values = {x, x + Eigen::VectorXd::Constant(2 * dof, 0.01)};

  // A solver's buffers, made before the measured region.
  const std::unique_ptr<graph::Workspace> workspace = graph.makeWorkspace();
  const graph::EvalContext ctx{workspace.get()};
  Eigen::VectorXd e(graph.largestFactorDim());
  std::vector<std::vector<Eigen::MatrixXd>> H;
  std::vector<Eigen::VectorXd> weights;
  for (const auto& factor : graph.factors()) {
    H.emplace_back();
    for (const int key : factor->keys()) H.back().emplace_back(factor->dim(), values[key].size());
    weights.emplace_back(static_cast<Eigen::Index>(2 * dof * factor->keys().size()));
  }
  int active = 0, regions = 0;
  int cable_active = 0, cable_regions = 0;   // factors 8, 9: the cable; 10, 11: cable_free
  for (int round = 0; round < 2; ++round) {  // the second from the workspace's cached kinematics
    allocations = 0;
    counting = true;
    for (std::size_t f = 0; f < graph.factors().size(); ++f) {
      const graph::Factor& factor = *graph.factors()[f];
      auto ef = e.head(factor.dim());
      factor.evaluate(values, ef, nullptr, ctx);
      factor.evaluate(values, ef, &H[f], ctx);
      active += ef.norm() > 0.0;
      if (f == 8 || f == 9) cable_active += ef.norm() > 0.0;
      const bool region = factor.zeroRegion(values, ctx, weights[f]);
      regions += region;
      if (f == 10 || f == 11) cable_regions += region;
    }
    counting = false;
    EXPECT_EQ(allocations.load(), 0) << "round " << round;
  }
  EXPECT_GT(active, 0);         // not a vacuous check: some costs are active...
  EXPECT_GT(regions, 0);        // ...and some have zero regions
  EXPECT_EQ(cable_active, 4);   // the cable's Jacobians were computed (both rounds)
  EXPECT_EQ(cable_regions, 4);  // and its zero regions
}

}  // namespace
}  // namespace cast::costs
