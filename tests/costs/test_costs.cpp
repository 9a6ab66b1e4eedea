// Collision and limit costs and their factor adapters: every Jacobian against central finite
// differences (the project's one helper) on active and inactive hinge branches.

#include "cast/costs/collision_costs.hpp"
#include "cast/costs/cost_factors.hpp"
#include "support/collision_fixture.hpp"
#include "support/factor_testing.hpp"
#include "support/finite_difference.hpp"
#include "support/meshes.hpp"

#include <gtest/gtest.h>

#include <random>

namespace cast::costs {
namespace {

constexpr double kStep = 1e-7;  // small: fewer field-cell faces crossed by the differences
constexpr double kTolerance = 2e-5;

std::shared_ptr<const geometry::DistanceField> fieldWithBox(const Eigen::Vector3d& center) {
  geometry::FieldOptions options;
  options.cell_m = 0.02;
  options.max_distance_m = 0.5;
  options.margin_m = 0.5;
  return std::make_shared<const geometry::DistanceField>(geometry::DistanceField::build(
      {{"box", testing::placedBox({0.4, 0.4, 0.3}, center)}}, options));
}

// Max abs difference between the analytic and the numeric Jacobian of `cost` at q.
double jacobianError(const ConfigurationCost& cost, const Eigen::VectorXd& q, int* active) {
  Eigen::VectorXd e(cost.dim());
  Eigen::MatrixXd J = Eigen::MatrixXd::Constant(cost.dim(), cost.dof(), 7.0);  // overwritten
  graph::BlockRef J_ref = J;
  cost.evaluate(q, e, &J_ref, nullptr);
  *active = static_cast<int>((e.array() != 0.0).count());
  const Eigen::MatrixXd numeric = testing::centralDifferences(
      [&](const Eigen::VectorXd& x) {
        Eigen::VectorXd out(cost.dim());
        cost.evaluate(x, out, nullptr, nullptr);
        return out;
      },
      q, kStep);
  return (numeric - J).cwiseAbs().maxCoeff();
}

class Costs : public ::testing::Test {
 protected:
  std::shared_ptr<const RobotCollisionModel> model_ = testing::barLabCollision();
  CostWorkspace workspace_{model_};
};

TEST_F(Costs, ObstacleJacobianOnActiveAndInactiveBranches) {
  // A box just under robot1's tool: some spheres inside the margin.
  const ObstacleCost near(model_, fieldWithBox({5.47, 2.0, 1.25}), 0.10);
  int active = 0;
  EXPECT_LE(jacobianError(near, testing::reachingDown(), &active), kTolerance);
  EXPECT_GT(active, 0);
  // Far away: every hinge inactive, zero residual and Jacobian.
  const ObstacleCost far(model_, fieldWithBox({12.0, 6.5, 1.0}), 0.10);
  Eigen::VectorXd e(far.dim());
  Eigen::MatrixXd J = Eigen::MatrixXd::Ones(far.dim(), far.dof());
  graph::BlockRef J_ref = J;
  far.evaluate(testing::reachingDown(), e, &J_ref, &workspace_);
  EXPECT_EQ(e.norm(), 0.0);
  EXPECT_EQ(J.norm(), 0.0);
  // One residual row per link with obstacle-facing spheres.
  EXPECT_LT(near.dim(), static_cast<int>(model_->obstacleSpheres().size()));
  // The floor is an obstacle too: robot1 lowered (EA_Z = 0) with its arm pointing down reaches
  // it; the Jacobian there is checked the same way.
  Eigen::VectorXd low = testing::reachingDown();
  low[2] = 0.0;  // base at z 2.956
  low[4] = 0.0;
  low[5] = -1.5;  // forearm pointing down: tool0 near z 0.2, the gripper at the floor
  low[7] = 0.0;
  int floor_active = 0;
  EXPECT_LE(jacobianError(far, low, &floor_active), kTolerance);
  EXPECT_GT(floor_active, 0);
}

// Every cost's zero region: none where a hinge is active; where all are inactive, no
// configuration on its boundary (random directions scaled onto it, and every vertex of the
// weighted L1 ball: one joint moved alone) has a non-zero residual.
TEST_F(Costs, ZeroRegionsHoldEverywhereWithinThem) {
  const auto field = fieldWithBox({5.47, 2.0, 1.05});
  const ObstacleCost obstacle(model_, field, 0.10);
  const SelfCollisionCost self(model_, 0.05);
  const JointLimitCost limits(model_->robot(), 0.0);
  const ObstacleCost near(model_, fieldWithBox({5.47, 2.0, 1.25}), 0.10);
  Eigen::VectorXd weights(near.dof());
  EXPECT_FALSE(near.zeroRegion(testing::reachingDown(), &workspace_, weights));  // active there
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (const ConfigurationCost* cost :
       std::initializer_list<const ConfigurationCost*>{&obstacle, &self, &limits}) {
    const Eigen::VectorXd q = testing::reachingDown();
    ASSERT_TRUE(cost->zeroRegion(q, &workspace_, weights));
    ASSERT_TRUE((weights.array() >= 0.0).all() && weights.allFinite());
    Eigen::VectorXd e(cost->dim());
    for (int joint = 0; joint < q.size(); ++joint) {
      Eigen::VectorXd moved = q;
      // A joint the cost does not depend on may move by any amount: 1 (rad or m) here.
      moved[joint] += weights[joint] > 0.0 ? 1.0 / weights[joint] : 1.0;
      cost->evaluate(moved, e, nullptr, &workspace_);
      EXPECT_EQ(e.norm(), 0.0) << "joint " << joint;
    }
    for (int trial = 0; trial < 200; ++trial) {
      Eigen::VectorXd step(q.size());
      for (auto& v : step) v = unit(rng);
      step /= weights.dot(step.cwiseAbs());
      cost->evaluate(q + step, e, nullptr, &workspace_);
      EXPECT_EQ(e.norm(), 0.0) << "trial " << trial;
    }
  }
}

// Across the grid's edge the field's values do not bound each other: outside it the value is
// the distance to an object's bounding box. With the grid's face 3 cm beyond a sphere and a
// bounding box that covers everything past that face (two bars as one object, on opposite
// corners), the obstacle cost's zero region still holds at every vertex and on random points of
// its boundary.
TEST_F(Costs, ZeroRegionsHoldAcrossTheGridsEdge) {
  const Eigen::VectorXd q = testing::reachingDown();
  const Eigen::Matrix3Xd centres = workspace_.at(*model_, q, false).points.p_WQ;  // a copy
  Eigen::AlignedBox3d robot;
  int farthest = -1;  // the obstacle sphere farthest along +x
  for (const int k : model_->obstacleSpheres()) {
    robot.extend(Eigen::Vector3d(centres.col(k)));
    if (farthest < 0 || centres(0, k) > centres(0, farthest)) farthest = k;
  }
  geometry::FieldOptions options;
  options.cell_m = 0.1;
  options.max_distance_m = 2.0;
  options.planes.clear();
  Eigen::AlignedBox3d region(robot.min().array() - 1.5, robot.max().array() + 1.5);
  region.max().x() = centres(0, farthest) + 0.03;
  options.region = region;
  geometry::TriangleMesh bars = testing::placedBox({0.1, 0.1, 0.1}, region.min().array() + 0.1);
  const geometry::TriangleMesh beyond = testing::placedBox(
      {0.1, 0.1, 0.1},
      Eigen::Vector3d(region.max().x() + 1.0, region.max().y() + 1.0, region.max().z() + 1.0));
  const auto offset = static_cast<int>(bars.vertices.size());
  bars.vertices.insert(bars.vertices.end(), beyond.vertices.begin(), beyond.vertices.end());
  for (const auto& t : beyond.triangles) {
    bars.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  }
  const ObstacleCost cost(model_,
                          std::make_shared<const geometry::DistanceField>(
                              geometry::DistanceField::build({{"bars", bars}}, options)),
                          0.10);
  Eigen::VectorXd e(cost.dim());
  cost.evaluate(q, e, nullptr, &workspace_);
  ASSERT_EQ(e.norm(), 0.0);
  Eigen::VectorXd weights(cost.dof());
  ASSERT_TRUE(cost.zeroRegion(q, &workspace_, weights));
  // Not vacuous: the sphere by the face may move only to it (the grid's face as snapped to its
  // cells; beyond, the bounding box).
  const geometry::DistanceField& field = *cost.field();
  const double to_face = field.gridBox().max().x() - centres(0, farthest);
  ASSERT_LT(to_face, 0.2);
  EXPECT_LE(field.freeRadius(centres.col(farthest),
                             model_->radius(farthest) + 0.10 + field.interpolationBound()),
            to_face);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int joint = 0; joint < q.size(); ++joint) {
    Eigen::VectorXd moved = q;
    moved[joint] += weights[joint] > 0.0 ? 1.0 / weights[joint] : 1.0;
    cost.evaluate(moved, e, nullptr, &workspace_);
    EXPECT_EQ(e.norm(), 0.0) << "joint " << joint;
  }
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::VectorXd step(q.size());
    for (auto& v : step) v = unit(rng);
    cost.evaluate(q + step / weights.dot(step.cwiseAbs()), e, nullptr, &workspace_);
    EXPECT_EQ(e.norm(), 0.0) << "trial " << trial;
  }
}

TEST_F(Costs, ObstacleResidualsAreTheHingesGroupedByLink) {
  const auto field = fieldWithBox({5.47, 2.0, 1.25});
  const ObstacleCost cost(model_, field, 0.10);
  const Eigen::VectorXd q = testing::reachingDown();
  Eigen::VectorXd e(cost.dim());
  cost.evaluate(q, e, nullptr, &workspace_);
  // |e|^2 is the per-sphere sum of squared hinges (GPMP2's cost), computed here directly.
  robot::KinematicsWorkspace ws(model_->robot());
  robot::forwardKinematics(model_->robot(), ws, q);
  double expected = 0.0;
  int links = 0;
  int last = -1;
  for (int k : model_->obstacleSpheres()) {
    const auto& s = model_->spheres().spheres()[static_cast<std::size_t>(k)];
    links += s.link != last;
    last = s.link;
    const double d =
        field->distance(ws.X_WL(s.link) * s.sphere.center) - field->interpolationBound();
    const double hinge = std::max(0.0, s.sphere.radius + 0.10 - d);
    expected += hinge * hinge;
  }
  EXPECT_EQ(cost.dim(), links);
  EXPECT_NEAR(e.squaredNorm(), expected, 1e-12);
  EXPECT_GT(expected, 0.0);
  EXPECT_TRUE((e.array() >= 0.0).all());
}

TEST_F(Costs, SelfCollisionJacobianOnActiveAndInactiveBranches) {
  const SelfCollisionCost cost(model_, 0.05);
  ASSERT_GT(cost.dim(), 0);
  // Bring robot2 next to robot1 so the arms overlap: bridges 1.2 m apart, arms reaching across.
  Eigen::VectorXd close = testing::reachingDown();
  close.segment<3>(9) << 5.6, 2.0, 1.0;
  int active = 0;
  EXPECT_LE(jacobianError(cost, close, &active), kTolerance);
  EXPECT_GT(active, 0);
  // Arms stretched out (zero joint angles) and 5 m apart: every hinge inactive.
  Eigen::VectorXd apart = Eigen::VectorXd::Zero(18);
  apart.segment<3>(0) << 3.0, 2.0, 1.0;
  apart.segment<3>(9) << 8.0, 5.0, 1.0;
  Eigen::VectorXd e(cost.dim());
  Eigen::MatrixXd J = Eigen::MatrixXd::Ones(cost.dim(), cost.dof());
  graph::BlockRef J_ref = J;
  cost.evaluate(apart, e, &J_ref, &workspace_);
  EXPECT_EQ(e.norm(), 0.0);
  EXPECT_EQ(J.norm(), 0.0);
}

TEST_F(Costs, JointLimitJacobianOnBothSidesAndInside) {
  const JointLimitCost cost(model_->robot(), 0.01);
  Eigen::VectorXd q = testing::reachingDown();
  int active = 0;
  EXPECT_LE(jacobianError(cost, q, &active), 1e-7);
  EXPECT_EQ(active, 0);
  q[4] = 2.6;   // above robot1_joint_2's upper limit (2.44346)
  q[9] = -0.2;  // below bridge2's lower limit (0)
  Eigen::VectorXd e(cost.dim());
  cost.evaluate(q, e, nullptr, &workspace_);
  EXPECT_NEAR(e[4], 2.6 - (2.44346 - 0.01), 1e-12);
  EXPECT_NEAR(e[9], -0.2 - 0.01, 1e-12);
  EXPECT_LE(jacobianError(cost, q, &active), 1e-7);
  EXPECT_EQ(active, 2);
}

TEST_F(Costs, FactorAdaptersChainTheJacobian) {
  // The box sits where robot1's tool passes, so both adapters see active rows at every sample.
  auto cost =
      std::make_shared<const ObstacleCost>(model_, fieldWithBox({5.47, 2.0, 1.35}), 0.10);
  const auto noise = graph::NoiseModel::isotropic(cost->dim(), 0.02);
  const int dof = 18;
  std::mt19937 rng(8);
  std::normal_distribution<double> small(0.0, 0.02);
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd x_i(2 * dof), x_j(2 * dof);
    x_i << testing::reachingDown(), Eigen::VectorXd::Zero(dof);
    for (int i = 0; i < 2 * dof; ++i) x_i[i] += small(rng);
    x_j = x_i;
    for (int i = 0; i < 2 * dof; ++i) x_j[i] += small(rng);
    const graph::Values values = {x_i, x_j};
    const UnaryCostFactor unary(cost, 0, noise);
    const InterpolatedCostFactor interpolated(cost, 0, 1, gp::GpInterpolation::at(0.1, 0.25),
                                              noise);
    for (const graph::Factor* factor : std::vector<const graph::Factor*>{&unary, &interpolated}) {
      const Eigen::VectorXd e = factor->error(values);
      ASSERT_GT((e.array() != 0.0).count(), 0) << "trial " << trial;  // not a vacuous check
      EXPECT_CORRECT_FACTOR_JACOBIANS(*factor, values, kStep, kTolerance);
      // With the evaluation's workspace the same numbers (its kinematics cache and buffers).
      EXPECT_EQ(factor->error(values, nullptr, {&workspace_}), e);
    }
  }
}

// The adapters' zero regions over the states' entries: none where the error is not zero; where
// it is, random steps of both states scaled onto the region's boundary keep it zero, and the
// velocity entries a unary cost does not read weigh nothing.
TEST_F(Costs, FactorZeroRegionsHoldOnTheirBoundary) {
  const int dof = 18;
  auto cost =
      std::make_shared<const ObstacleCost>(model_, fieldWithBox({5.47, 2.0, 1.05}), 0.10);
  const auto noise = graph::NoiseModel::isotropic(cost->dim(), 0.02);
  const UnaryCostFactor unary(cost, 0, noise);
  const InterpolatedCostFactor interpolated(cost, 0, 1, gp::GpInterpolation::at(0.1, 0.25), noise);
  const VelocityLimitFactor velocity(0, Eigen::VectorXd::Constant(dof, 1.0),
                                     graph::NoiseModel::isotropic(dof, 0.01));
  Eigen::VectorXd x(2 * dof);
  x << testing::reachingDown(), Eigen::VectorXd::Constant(dof, 0.3);
  const graph::Values values = {x, x};
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (const graph::Factor* factor :
       std::vector<const graph::Factor*>{&unary, &interpolated, &velocity}) {
    const auto n = static_cast<Eigen::Index>(2 * dof * factor->keys().size());
    Eigen::VectorXd weights(n);
    ASSERT_TRUE(factor->zeroRegion(values, {}, weights));
    ASSERT_TRUE((weights.array() >= 0.0).all() && weights.allFinite());
    for (Eigen::Index i = 0; i < n; ++i) {  // the vertices: one entry moved alone
      graph::Values moved = values;
      moved[static_cast<std::size_t>(i / (2 * dof))][i % (2 * dof)] +=
          weights[i] > 0.0 ? 1.0 / weights[i] : 1.0;
      EXPECT_EQ(factor->error(moved, nullptr, {}).norm(), 0.0) << "entry " << i;
    }
    for (int trial = 0; trial < 100; ++trial) {
      Eigen::VectorXd step(n);
      for (auto& v : step) v = unit(rng);
      step /= weights.dot(step.cwiseAbs());
      graph::Values moved = values;
      for (std::size_t k = 0; k < factor->keys().size(); ++k) {
        moved[k] += step.segment(static_cast<Eigen::Index>(2 * dof * k), 2 * dof);
      }
      EXPECT_EQ(factor->error(moved, nullptr, {}).norm(), 0.0) << trial;
    }
  }
  Eigen::VectorXd weights(2 * dof);
  ASSERT_TRUE(unary.zeroRegion(values, {}, weights));
  EXPECT_EQ(weights.tail(dof).norm(), 0.0);
  graph::Values fast = values;
  fast[0][dof + 3] = 1.2;  // over its limit
  EXPECT_FALSE(velocity.zeroRegion(fast, {}, weights));
}

TEST_F(Costs, VelocityLimitHinge) {
  const int dof = 18;
  Eigen::VectorXd v_max = Eigen::VectorXd::Constant(dof, 1.0);
  const VelocityLimitFactor factor(0, v_max, graph::NoiseModel::isotropic(dof, 0.01));
  Eigen::VectorXd x = Eigen::VectorXd::Zero(2 * dof);
  x[dof + 2] = 1.5;
  x[dof + 5] = -2.0;
  x[dof + 7] = 0.9;
  const Eigen::VectorXd e = factor.error({x});
  EXPECT_NEAR(e[2], 0.5, 1e-12);
  EXPECT_NEAR(e[5], -1.0, 1e-12);
  EXPECT_EQ(e[7], 0.0);
  EXPECT_CORRECT_FACTOR_JACOBIANS(factor, graph::Values{x}, 1e-6, 1e-9);
}

}  // namespace
}  // namespace cast::costs
