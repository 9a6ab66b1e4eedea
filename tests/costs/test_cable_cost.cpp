// The cable factor (costs::CableCost): its points against an independent evaluation of the curve
// (cable::curvePoints), every Jacobian block of its unary and interpolated factors against
// central differences with the field's and the other arm's hinges active and with every hinge
// inactive, its zero regions on their boundary, and its refusals.

#include "cast/cable/cable_model.hpp"
#include "cast/cable/chebyshev.hpp"
#include "cast/costs/cable_cost.hpp"
#include "cast/costs/cost_factors.hpp"
#include "cast/robot/kinematics.hpp"
#include "support/cable_fixture.hpp"
#include "support/collision_fixture.hpp"
#include "support/factor_testing.hpp"
#include "support/meshes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <numbers>
#include <random>

namespace cast::costs {
namespace {

constexpr double kStep = 1e-7;  // as the collision costs' tests: few field-cell faces crossed
constexpr double kTolerance = 2e-5;

std::shared_ptr<const geometry::DistanceField> fieldWithBox(const Eigen::Vector3d& center,
                                                            const Eigen::Vector3d& size = {0.4, 0.4,
                                                                                           0.3}) {
  geometry::FieldOptions options;
  options.cell_m = 0.02;
  options.max_distance_m = 0.5;
  options.margin_m = 0.5;
  return std::make_shared<const geometry::DistanceField>(
      geometry::DistanceField::build({{"box", testing::placedBox(size, center)}}, options));
}

// Both arms far apart and away from the box: robot2 across the cell.
Eigen::VectorXd apart() {
  Eigen::VectorXd q = testing::reachingDown();
  q.segment<3>(9) << 9.0, 5.0, 0.5;
  return q;
}

// The sample points of `cable` (index in RobotModel::cables()), branch `branch`, at q: the
// basis' own curve (cable::curvePoints, in F) through the FK attachments, in the world.
Eigen::Matrix3Xd independentPoints(const cable::CableModels& models, int cable, int branch,
                                   const Eigen::VectorXd& q, int samples) {
  const robot::RobotModel& robot = *testing::barLab();
  const robot::Cable& c = robot.cables()[static_cast<std::size_t>(cable)];
  const cable::CableModel& model = *models.curves[static_cast<std::size_t>(cable)];
  robot::KinematicsWorkspace ws(robot);
  robot::forwardKinematics(robot, ws, q);
  const Eigen::Isometry3d X_WF = ws.X_WL(c.frame_link);
  const Eigen::Vector3d p_A = X_WF.inverse() * (ws.X_WL(c.link_a) * c.p_a);
  const Eigen::Vector3d p_B = X_WF.inverse() * (ws.X_WL(c.link_b) * c.p_b);
  Eigen::VectorXd inputs(static_cast<Eigen::Index>(c.inputs.size()));
  for (std::size_t k = 0; k < c.inputs.size(); ++k) {
    inputs[static_cast<Eigen::Index>(k)] = q[c.inputs[k]];
  }
  Eigen::VectorXd rho(3 * model.basis().interiorNodes());
  cable::MlpWorkspace mlp;
  model.residuals(branch, inputs, rho, nullptr, mlp);
  const Eigen::Matrix3Xd residuals =
      Eigen::Map<const Eigen::Matrix3Xd>(rho.data(), 3, model.basis().interiorNodes());
  const Eigen::Matrix3Xd all = cable::curvePoints(model.basis(), p_A, p_B, residuals, samples + 2);
  return X_WF * all.middleCols(1, samples);  // the interior points, in the world
}

class CableCosts : public ::testing::Test {
 protected:
  std::shared_ptr<const RobotCollisionModel> model_ = testing::barLabCollision();
  std::shared_ptr<const cable::CableModels> cables_ = testing::barLabCableModels();
  int robot1_cable_ = 0;  // index of robot1_cable in RobotModel::cables()

  void SetUp() override {
    const auto cables = model_->robot().cables();
    while (cables[static_cast<std::size_t>(robot1_cable_)].name != "robot1_cable") ++robot1_cable_;
  }

  // A box under the middle of robot1's cable, its top `gap` below the point.
  std::shared_ptr<const geometry::DistanceField> boxUnderCable(const Eigen::VectorXd& q,
                                                               double gap) const {
    const Eigen::Vector3d mid =
        independentPoints(*cables_, robot1_cable_, 0, q, CableCost::kSamples).col(4);
    return fieldWithBox(mid - Eigen::Vector3d(0.0, 0.0, gap + 0.15));
  }

  // The unary and an interpolated factor of `cost` at x_i (and x_i moved a little).
  void expectFactorJacobians(const std::shared_ptr<const CableCost>& cost, const Eigen::VectorXd& q,
                             bool active) const {
    const int dof = 18;
    const auto noise = graph::NoiseModel::isotropic(cost->dim(), 0.02);
    std::mt19937 rng(3);
    std::normal_distribution<double> small(0.0, 0.002);
    Eigen::VectorXd x_i(2 * dof);
    x_i << q, Eigen::VectorXd::Zero(dof);
    Eigen::VectorXd x_j = x_i;
    for (int i = 0; i < 2 * dof; ++i) x_j[i] += small(rng);
    const graph::Values values = {x_i, x_j};
    const UnaryCostFactor unary(cost, 0, noise);
    const InterpolatedCostFactor interpolated(cost, 0, 1, gp::GpInterpolation::at(0.1, 0.25),
                                              noise);
    for (const graph::Factor* factor : std::vector<const graph::Factor*>{&unary, &interpolated}) {
      const Eigen::VectorXd e = factor->error(values);
      if (active) {
        ASSERT_GT((e.array() != 0.0).count(), 0);  // not a vacuous check
      } else {
        ASSERT_EQ(e.norm(), 0.0);
      }
      EXPECT_CORRECT_FACTOR_JACOBIANS(*factor, values, kStep, kTolerance);
    }
  }
};

TEST_F(CableCosts, RowsAreTheHingesOfTheCurvesPointsOnTheField) {
  const Eigen::VectorXd q = apart();
  const auto field = boxUnderCable(q, 0.05);
  const CableCost cost(model_, field, cables_, 0.10, 0.05);
  ASSERT_EQ(cost.dim(), 2 * 2 * CableCost::kSamples);  // two curve cables, two branches each
  Eigen::VectorXd e(cost.dim());
  cost.evaluate(q, e, nullptr, nullptr);
  // Robot1's cable rows from the independent curve; robot2's cable is far from the box and from
  // robot1 (its rows come after robot1's: RobotModel::cables() order).
  const double radius = model_->robot().cables()[static_cast<std::size_t>(robot1_cable_)].radius_m;
  int active = 0;
  for (int branch = 0; branch < 2; ++branch) {
    const Eigen::Matrix3Xd x =
        independentPoints(*cables_, robot1_cable_, branch, q, CableCost::kSamples);
    for (int k = 0; k < CableCost::kSamples; ++k) {
      const double d = field->distance(x.col(k)) - field->interpolationBound();
      const double hinge = std::max(0.0, radius + 0.10 - d);
      EXPECT_NEAR(e[branch * CableCost::kSamples + k], hinge, 1e-9) << branch << " " << k;
      active += hinge > 0.0;
    }
  }
  EXPECT_GT(active, 0);
  EXPECT_EQ(e.tail(2 * CableCost::kSamples).norm(), 0.0);
  // The clearance is the smallest of the points' (robot1's cable is the closest to anything).
  double least = std::numeric_limits<double>::infinity();
  for (int branch = 0; branch < 2; ++branch) {
    const Eigen::Matrix3Xd x =
        independentPoints(*cables_, robot1_cable_, branch, q, CableCost::kSamples);
    for (int k = 0; k < CableCost::kSamples; ++k) {
      least = std::min(least, field->distance(x.col(k)) - field->interpolationBound() - radius);
    }
  }
  EXPECT_NEAR(cost.clearance(q), least, 1e-9);
}

TEST_F(CableCosts, JacobiansWithTheFieldActive) {
  const Eigen::VectorXd q = apart();
  expectFactorJacobians(
      std::make_shared<const CableCost>(model_, boxUnderCable(q, 0.05), cables_, 0.10, 0.05), q,
      true);
}

TEST_F(CableCosts, JacobiansWithTheOtherArmActive) {
  // Robot2's bridge 1.6 m from robot1's, its forearm reaching back over robot1's cable (its
  // link_4 near (5.0, 1.62, 2.10), robot1's cable there at y 1.58); the box far away.
  Eigen::VectorXd q = testing::reachingDown();
  q.segment<3>(9) << 5.6, 1.3, 1.0;
  auto cost = std::make_shared<const CableCost>(model_, fieldWithBox({12.0, 6.5, 1.0}), cables_,
                                                0.10, 0.05);
  Eigen::VectorXd e(cost->dim());
  cost->evaluate(q, e, nullptr, nullptr);
  ASSERT_GT(e.norm(), 0.0);
  // Not the field: the same configuration with an epsilon_self of 0 and a far field is lower.
  const CableCost no_self(model_, fieldWithBox({12.0, 6.5, 1.0}), cables_, 0.10, 0.0);
  Eigen::VectorXd e0(no_self.dim());
  no_self.evaluate(q, e0, nullptr, nullptr);
  EXPECT_LT(e0.norm(), e.norm());
  expectFactorJacobians(cost, q, true);
}

TEST_F(CableCosts, EveryHingeInactiveGivesZeroErrorAndJacobian) {
  const Eigen::VectorXd q = apart();
  auto cost = std::make_shared<const CableCost>(model_, fieldWithBox({12.0, 6.5, 1.0}), cables_,
                                                0.10, 0.05);
  Eigen::VectorXd e(cost->dim());
  Eigen::MatrixXd J = Eigen::MatrixXd::Ones(cost->dim(), cost->dof());
  graph::BlockRef J_ref = J;
  CostWorkspace workspace(model_, cables_);
  cost->evaluate(q, e, &J_ref, &workspace);
  EXPECT_EQ(e.norm(), 0.0);
  EXPECT_EQ(J.norm(), 0.0);
  expectFactorJacobians(cost, q, false);
}

TEST_F(CableCosts, TheCableIsNotCheckedAgainstItsOwnArm) {
  // Robot1's cable points, however close to robot1's own spheres, cost nothing without a field
  // or another arm near: only the other arm's links are in its rows.
  const Eigen::VectorXd q = apart();
  const CableCost cost(model_, fieldWithBox({12.0, 6.5, 1.0}), cables_, 0.10, 1.0);  // wide
  Eigen::VectorXd e(cost.dim());
  cost.evaluate(q, e, nullptr, nullptr);
  // With a 1 m sphere margin robot1's own spheres would be within it everywhere.
  EXPECT_EQ(e.head(2 * CableCost::kSamples).norm(), 0.0);
}

TEST_F(CableCosts, StillCablesAreNotCheckedAgainstTheField) {
  // Robot2 stays (its links do not move): its cable's distance to the static scene cannot change.
  const Eigen::VectorXd q = apart();
  const robot::RobotModel& robot = model_->robot();
  const robot::Group& robot1 = *robot.findGroup("robot1");
  std::vector<bool> moving(robot.links().size(), false);
  for (std::size_t link = 0; link < moving.size(); ++link) {
    for (int q_index : robot.supportingJoints(static_cast<int>(link))) {
      moving[link] =
          moving[link] || std::count(robot1.q_indices.begin(), robot1.q_indices.end(), q_index) > 0;
    }
  }
  const auto robot1_only = std::make_shared<const RobotCollisionModel>(
      testing::barLab(), testing::barLabSpheres(), testing::barLabPairs(), moving);
  int robot2_index = 0;
  while (model_->robot().cables()[static_cast<std::size_t>(robot2_index)].name != "robot2_cable") {
    ++robot2_index;
  }
  const Eigen::Vector3d mid =
      independentPoints(*cables_, robot2_index, 0, q, CableCost::kSamples).col(4);
  const auto field = fieldWithBox(mid - Eigen::Vector3d(0.0, 0.0, 0.2));
  const CableCost all(model_, field, cables_, 0.10, 0.05);
  const CableCost still(robot1_only, field, cables_, 0.10, 0.05);
  Eigen::VectorXd e_all(all.dim()), e_still(still.dim());
  all.evaluate(q, e_all, nullptr, nullptr);
  still.evaluate(q, e_still, nullptr, nullptr);
  EXPECT_GT(e_all.tail(2 * CableCost::kSamples).norm(), 0.0);
  EXPECT_EQ(e_still.tail(2 * CableCost::kSamples).norm(), 0.0);
}

// Where every hinge is inactive the zero region holds: steps scaled onto its boundary keep the
// error zero; where one is active there is none.
TEST_F(CableCosts, ZeroRegionsHoldOnTheirBoundary) {
  const int dof = 18;
  const Eigen::VectorXd q = apart();
  auto cost =
      std::make_shared<const CableCost>(model_, boxUnderCable(q, 0.30), cables_, 0.10, 0.05);
  Eigen::VectorXd weights(dof);
  CostWorkspace workspace(model_, cables_);
  ASSERT_TRUE(cost->zeroRegion(q, &workspace, weights));
  ASSERT_TRUE((weights.array() >= 0.0).all() && weights.allFinite());
  EXPECT_GT(weights.maxCoeff(), 0.0);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Eigen::VectorXd e(cost->dim());
  for (int i = 0; i < dof; ++i) {  // the vertices: one joint moved alone
    Eigen::VectorXd moved = q;
    moved[i] += weights[i] > 0.0 ? 1.0 / weights[i] : 1.0;
    cost->evaluate(moved, e, nullptr, nullptr);
    EXPECT_EQ(e.norm(), 0.0) << "joint " << i;
  }
  for (int trial = 0; trial < 100; ++trial) {
    Eigen::VectorXd step(dof);
    for (auto& v : step) v = unit(rng);
    step /= weights.dot(step.cwiseAbs());
    cost->evaluate(q + step, e, nullptr, nullptr);
    EXPECT_EQ(e.norm(), 0.0) << trial;
  }
  const CableCost active(model_, boxUnderCable(q, 0.05), cables_, 0.10, 0.05);
  EXPECT_FALSE(active.zeroRegion(q, &workspace, weights));
}

// The tool loops' envelopes are certified, not optimized: a cost given envelopes has the
// curves' rows only, with the same values, even with a box on the loop's envelope.
TEST_F(CableCosts, EnvelopesAddNoRows) {
  const auto enveloped = testing::withTestEnvelopes(cables_);
  const robot::RobotModel& robot = model_->robot();
  int loop = 0;
  while (robot.cables()[static_cast<std::size_t>(loop)].name != "robot1_tool_loop") ++loop;
  const Eigen::VectorXd q = apart();
  robot::KinematicsWorkspace ws(robot);
  robot::forwardKinematics(robot, ws, q);
  const robot::Cable& c = robot.cables()[static_cast<std::size_t>(loop)];
  const Eigen::Isometry3d& X_WF = ws.X_WL(c.frame_link);
  const cable::CableEnvelope& envelope = *enveloped->envelopes[static_cast<std::size_t>(loop)];
  const geometry::Sphere& s = envelope.spheresFor(
      X_WF.linear().transpose() * Eigen::Vector3d(0, 0, -1), q[c.inputs.back()])[0];
  const auto field = fieldWithBox(X_WF * s.center);
  const CableCost curves(model_, field, cables_, 0.10, 0.05);
  const CableCost cost(model_, field, enveloped, 0.10, 0.05);
  ASSERT_EQ(cost.dim(), curves.dim());
  Eigen::VectorXd e(cost.dim()), e_curves(curves.dim());
  cost.evaluate(q, e, nullptr, nullptr);
  curves.evaluate(q, e_curves, nullptr, nullptr);
  EXPECT_EQ(e, e_curves);
  EXPECT_EQ(cost.clearance(q), curves.clearance(q));
}

TEST_F(CableCosts, RefusalsNameWhatIsWrong) {
  const auto field = fieldWithBox({12.0, 6.5, 1.0});
  auto too_few = std::make_shared<cable::CableModels>(*cables_);
  too_few->curves.pop_back();
  try {
    CableCost(model_, field, too_few, 0.10, 0.05);
    FAIL() << "accepted too few models";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "CableCost: 3 cable models and 0 envelopes for a robot with 4 cables");
  }
  try {
    CableCost(model_, field, cables_, 0.10, 0.05, 0);
    FAIL() << "accepted no samples";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "CableCost: samples must be at least 1, got 0");
  }
  EXPECT_THROW(CableCost(model_, field, nullptr, 0.10, 0.05), std::invalid_argument);
}

}  // namespace
}  // namespace cast::costs
