// The sphere checker: its state check equals the plain check of every sphere; its motion check
// (conservative advancement) never accepts a motion that states 1 mm apart reject, on random
// edges through a cluttered scene, and accepts most that they accept; messages name what blocks.

#include "cast/planning/sphere_checker.hpp"
#include "support/collision_fixture.hpp"
#include "support/meshes.hpp"

#include <gtest/gtest.h>

#include <random>

namespace cast::planning {
namespace {

// A table, crates, a pillar and a low wall in robot1's work area.
const geometry::DistanceField& clutter() {
  static const geometry::DistanceField field = [] {
    geometry::FieldOptions options;
    options.region = Eigen::AlignedBox3d(Eigen::Vector3d(1, -1, 0), Eigen::Vector3d(10, 7, 3));
    return geometry::DistanceField::build(
        {{"crate", testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.45})},
         {"pillar", testing::placedBox({0.4, 0.4, 2.5}, {4.5, 3.0, 1.25})},
         {"wall", testing::placedBox({3.0, 0.1, 1.2}, {5.5, 4.2, 0.6})},
         {"table", testing::placedBox({1.8, 0.9, 0.05}, {5.0, 2.5, 0.75})},
         {"crate_2", testing::placedBox({0.5, 0.5, 0.5}, {6.5, 3.5, 0.9})},
         {"crate_3", testing::placedBox({0.6, 0.4, 0.8}, {3.8, 1.8, 0.4})}},
        options);
  }();
  return field;
}

// Every obstacle sphere and every sphere pair of the self pairs, no bounding spheres.
bool plainValid(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field,
                const Eigen::VectorXd& q) {
  robot::KinematicsWorkspace ws(robot.robot());
  robot::forwardKinematics(robot.robot(), ws, q);
  const auto spheres = robot.spheres().spheres();
  auto centre = [&](int k) {
    const auto& s = spheres[static_cast<std::size_t>(k)];
    return Eigen::Vector3d(ws.X_WL(s.link) * s.sphere.center);
  };
  for (int k : robot.obstacleSpheres()) {
    if (field.distance(centre(k)) - field.interpolationBound() < robot.radius(k)) return false;
  }
  for (const auto& p : robot.pairs()) {
    for (int s = p.first_a; s < p.first_a + p.count_a; ++s) {
      for (int t = p.first_b; t < p.first_b + p.count_b; ++t) {
        if ((centre(s) - centre(t)).norm() < robot.radius(s) + robot.radius(t)) return false;
      }
    }
  }
  return true;
}

// robot1 moving over the work area (robot2 parked), the others as in reachingDown.
Eigen::VectorXd randomRobot1(std::mt19937& rng) {
  Eigen::VectorXd q = testing::reachingDown();
  std::uniform_real_distribution<double> x(3.0, 7.0), y(1.0, 5.0), z(0.0, 1.2), turn(-1.2, 1.2);
  q[0] = x(rng);
  q[1] = y(rng);
  q[2] = z(rng);
  for (int j = 3; j < 9; ++j) q[j] += turn(rng);
  return q.cwiseMax(testing::barLab()->lowerLimits()).cwiseMin(testing::barLab()->upperLimits());
}

TEST(SphereChecker, TheStateCheckEqualsThePlainCheckOfEverySphere) {
  const auto robot = testing::barLabCollision();
  SphereChecker checker(*robot, clutter());
  std::mt19937 rng(3);
  int invalid = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::VectorXd q = randomRobot1(rng);
    const bool plain = plainValid(*robot, clutter(), q);
    EXPECT_EQ(checker.valid(q), plain) << "trial " << trial;
    EXPECT_EQ(checker.conflict(q).empty(), plain) << "trial " << trial;
    invalid += plain ? 0 : 1;
  }
  EXPECT_GT(invalid, 20);  // the scene blocks often enough for the comparison to mean something
  EXPECT_LT(invalid, 180);
}

TEST(SphereChecker, MotionsAreNeverAcceptedWhereStates1mmApartCollide) {
  const auto robot = testing::barLabCollision();
  const robot::RobotModel& model = robot->robot();
  SphereChecker checker(*robot, clutter());
  // The dense reference: states no farther apart than 1 mm of any sphere centre's motion (the
  // bound of the whole robot: every joint's largest reach).
  std::vector<double> reach(static_cast<std::size_t>(model.dof()), 0.0);
  for (int l = 0; l < static_cast<int>(model.links().size()); ++l) {
    for (const auto& term : robot->motionBounds().terms(l)) {
      reach[static_cast<std::size_t>(term.q)] =
          std::max(reach[static_cast<std::size_t>(term.q)], term.reach);
    }
  }
  auto denseValid = [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    double motion = 0.0;
    for (int j = 0; j < model.dof(); ++j) motion += std::abs(b[j] - a[j]) * reach[j];
    const int steps = std::max(1, static_cast<int>(std::ceil(motion / 0.001)));
    for (int s = 0; s <= steps; ++s) {
      if (!plainValid(*robot, clutter(), a + (b - a) * (static_cast<double>(s) / steps))) {
        return false;
      }
    }
    return true;
  };
  std::mt19937 rng(5);
  int accepted = 0, dense_accepted = 0, edges = 0;
  while (edges < 150) {
    const Eigen::VectorXd a = randomRobot1(rng);
    if (!plainValid(*robot, clutter(), a)) continue;
    // An RRT-like edge: up to 1.2 (rad or m) in joint space toward another random state.
    const Eigen::VectorXd toward = randomRobot1(rng);
    const double length = std::uniform_real_distribution<double>(0.05, 1.2)(rng);
    const Eigen::VectorXd b = a + (toward - a).normalized() * length;
    ++edges;
    const bool dense = denseValid(a, b);
    double last_valid = -1.0;
    const bool advanced = checker.motionValid(a, b, &last_valid);
    if (advanced) {
      EXPECT_TRUE(dense) << "edge " << edges << ": accepted, but a state 1 mm apart collides";
    } else {
      EXPECT_GE(last_valid, 0.0);
      EXPECT_LT(last_valid, 1.0);
      // Every state up to the last valid s is free.
      EXPECT_TRUE(denseValid(a, a + last_valid * (b - a))) << "edge " << edges;
    }
    accepted += advanced ? 1 : 0;
    dense_accepted += dense ? 1 : 0;
  }
  EXPECT_GT(dense_accepted, 30);
  EXPECT_LT(dense_accepted, 140);
  // Conservative, but not much: only motions grazing a sphere within 0.1 mm may be refused.
  EXPECT_GE(accepted, dense_accepted - 2) << accepted << " of " << dense_accepted;
}

TEST(SphereChecker, BlockingMessagesNameTheLinkAndTheObjectItIsIn) {
  const auto robot = testing::barLabCollision();
  SphereChecker checker(*robot, clutter());
  EXPECT_EQ(checker.blockingSummary(), "");
  Eigen::VectorXd q = testing::reachingDown();
  q[0] = 4.5 - 1.47;  // the tool in the pillar
  q[1] = 3.0;
  ASSERT_FALSE(checker.valid(q));
  EXPECT_NE(checker.conflict(q).find("into the scene (inside 'pillar')"), std::string::npos)
      << checker.conflict(q);
  const std::string summary = checker.blockingSummary();
  EXPECT_NE(summary.find("the scene inside 'pillar': 1 time"), std::string::npos) << summary;
}

// A robot inside a large box (a 40 m enclosure around the cell): the conflict names the box it is
// inside, not the floor whose surface is nearer than the box's walls.
TEST(SphereChecker, AConflictInsideAnEnclosureNamesTheEnclosure) {
  const auto robot = testing::barLabCollision();
  geometry::FieldOptions options;
  options.region = Eigen::AlignedBox3d(Eigen::Vector3d(1, -1, 0), Eigen::Vector3d(10, 7, 3));
  options.cell_m = 0.1;
  const geometry::DistanceField field = geometry::DistanceField::build(
      {{"enclosure", testing::placedBox({40.0, 40.0, 40.0}, {5.0, 3.0, 1.0})}}, options);
  SphereChecker checker(*robot, field);
  const Eigen::VectorXd q = testing::reachingDown();
  ASSERT_FALSE(checker.valid(q));
  const std::string conflict = checker.conflict(q);
  EXPECT_NE(conflict.find("into the scene (inside 'enclosure')"), std::string::npos) << conflict;
  EXPECT_EQ(conflict.find("floor"), std::string::npos) << conflict;
  EXPECT_NE(checker.blockingSummary().find("the scene inside 'enclosure'"), std::string::npos)
      << checker.blockingSummary();
}

}  // namespace
}  // namespace cast::planning
