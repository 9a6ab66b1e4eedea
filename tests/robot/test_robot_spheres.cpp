// The bar_lab sphere model: budgets, coverage of every moving link's collision mesh (checked
// with independent random surface points in the world at random configurations), attachments.

#include "cast/robot/kinematics.hpp"
#include "cast/robot/robot_spheres.hpp"
#include "support/bar_lab.hpp"
#include "support/meshes.hpp"

#include <gtest/gtest.h>

#include <random>

namespace cast::robot {
namespace {

const RobotSpheres& barLabSpheres() {
  static const RobotSpheres spheres = fitRobotSpheres(*testing::barLab());
  return spheres;
}

TEST(RobotSpheres, EveryLinkWithoutABudgetMeetsTheProtrusionBound) {
  const auto model = testing::barLab();
  const RobotSpheres& spheres = barLabSpheres();
  const geometry::ProtrusionBound bound = SphereOptions{}.bound;
  int outside = 0;
  for (const LinkSphereReport& report : spheres.linkReports()) {
    SCOPED_TRACE(model->links()[report.link].name);
    EXPECT_DOUBLE_EQ(report.quality.coverage, 1.0);
    const bool meets = report.quality.protrusion_p95_m <= bound.p95_m &&
                       report.quality.protrusion_max_m <= bound.max_m;
    EXPECT_EQ(report.quality.within_bound, meets);
    // Only a <cast> budget (bar_lab's bridges, tools and flanges) may keep a link outside the
    // bound.
    if (model->links()[report.link].sphere_budget == 0) {
      EXPECT_TRUE(meets);
    }
    outside += meets ? 0 : 1;
  }
  EXPECT_EQ(spheres.report().links_outside_bound, outside);
  EXPECT_EQ(outside, 6);  // the two bridges, grippers and flanges
  EXPECT_EQ(spheres.report().count, static_cast<int>(spheres.spheres().size()));
  EXPECT_DOUBLE_EQ(spheres.report().min_coverage, 1.0);
  EXPECT_LE(spheres.obstacleFacingReport().protrusion_p95_m, bound.p95_m);
  EXPECT_LT(spheres.obstacleFacingReport().count, spheres.report().count);  // bridges excluded
}

TEST(RobotSpheres, EveryMovingLinkHasSpheresAndFixedLinksNone) {
  const auto model = testing::barLab();
  const RobotSpheres& spheres = barLabSpheres();
  for (int link = 0; link < static_cast<int>(model->links().size()); ++link) {
    int count = 0;
    for (const LinkSphere& s : spheres.spheres()) count += s.link == link;
    const bool moving = !model->supportingJoints(link).empty();
    const bool has_mesh = !model->links()[link].collision_meshes.empty();
    SCOPED_TRACE(model->links()[link].name);
    EXPECT_EQ(count > 0, moving && has_mesh);
    const int budget = model->links()[link].sphere_budget;
    if (budget > 0) {
      EXPECT_LE(count, budget);
    }
  }
  EXPECT_EQ(model->links()[*model->findLink("bridge1")].only_meets,
            std::vector<int>{*model->findLink("bridge2")});
}

TEST(RobotSpheres, SpheresContainTheLinkMeshesAtRandomConfigurations) {
  const auto model = testing::barLab();
  const RobotSpheres& spheres = barLabSpheres();
  KinematicsWorkspace ws(*model);
  std::mt19937 rng(17);
  for (int trial = 0; trial < 3; ++trial) {
    forwardKinematics(*model, ws, testing::randomConfiguration(*model, rng));
    for (const LinkSphereReport& report : spheres.linkReports()) {
      const geometry::TriangleMesh mesh = linkCollisionMesh(*model, report.link);
      const Eigen::Isometry3d& X_WL = ws.X_WL(report.link);
      int outside = 0;
      for (const Eigen::Vector3d& p_L : testing::randomSurfacePoints(mesh, 2000, rng)) {
        const Eigen::Vector3d p_W = X_WL * p_L;
        bool covered = false;
        for (const LinkSphere& s : spheres.spheres()) {
          if (s.link == report.link && (X_WL * s.sphere.center - p_W).norm() <= s.sphere.radius) {
            covered = true;
            break;
          }
        }
        outside += covered ? 0 : 1;
      }
      EXPECT_EQ(outside, 0) << model->links()[report.link].name;
    }
  }
}

TEST(RobotSpheres, AttachedObjectSpheresMoveWithTheLink) {
  const auto model = testing::barLab();
  const int tool0 = *model->findLink("robot1_tool0");
  Eigen::Isometry3d X_LO = Eigen::Isometry3d::Identity();
  X_LO.translation() = Eigen::Vector3d(0, 0, 0.35);
  const RobotSpheres with = barLabSpheres().withAttached(tool0, {{{0.5, 0, 0}, 0.07}}, X_LO);
  EXPECT_EQ(with.report().count, barLabSpheres().report().count + 1);
  int found = 0;
  for (const LinkSphere& s : with.spheres()) {
    if (s.link == tool0) {
      ++found;
      EXPECT_TRUE(s.sphere.center.isApprox(Eigen::Vector3d(0.5, 0, 0.35)));
      EXPECT_EQ(s.sphere.radius, 0.07);
    }
  }
  EXPECT_EQ(found, 1);
  // Still grouped by link.
  for (std::size_t i = 1; i < with.spheres().size(); ++i) {
    EXPECT_LE(with.spheres()[i - 1].link, with.spheres()[i].link);
  }
}

}  // namespace
}  // namespace cast::robot
