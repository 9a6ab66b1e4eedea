// Sphere models: conservative coverage checked with an independent random surface sampling,
// budgets, determinism and the quality report.

#include "cast/geometry/sphere_model.hpp"
#include "support/meshes.hpp"

#include <gtest/gtest.h>

#include <random>

namespace cast::geometry {
namespace {

std::vector<Eigen::Vector3d> randomSurfacePoints(const TriangleMesh& mesh, int count,
                                                 unsigned seed) {
  std::mt19937 rng(seed);
  return testing::randomSurfacePoints(mesh, count, rng);
}

bool insideUnion(const std::vector<Sphere>& spheres, const Eigen::Vector3d& p) {
  for (const Sphere& s : spheres) {
    if ((p - s.center).norm() <= s.radius) return true;
  }
  return false;
}

struct Shape {
  const char* name;
  TriangleMesh mesh;
};

std::vector<Shape> shapes() {
  return {{"timber member", testing::placedBox({1.2, 0.14, 0.09}, {0, 0, 0})},
          {"upper arm box", testing::placedBox({0.30, 0.35, 0.975}, {0.1, 0, 0.5})},
          {"forearm cylinder", testing::zCylinder(0.12, 0, 0, 0, 0.705)},
          {"wrist sphere", testing::uvSphere(0.1, {0, 0, 0})}};
}

TEST(SphereModel, EveryRandomSurfacePointIsCovered) {
  for (const Shape& shape : shapes()) {
    SCOPED_TRACE(shape.name);
    const SphereModel model = fitSpheres(shape.mesh);
    ASSERT_FALSE(model.spheres.empty());
    int outside = 0;
    for (const Eigen::Vector3d& p : randomSurfacePoints(shape.mesh, 20000, 11)) {
      outside += insideUnion(model.spheres, p) ? 0 : 1;
    }
    EXPECT_EQ(outside, 0);
    EXPECT_DOUBLE_EQ(model.quality.coverage, 1.0);
    EXPECT_LE(model.quality.count, SphereFitOptions{}.max_spheres);
    EXPECT_EQ(model.quality.count, static_cast<int>(model.spheres.size()));
    EXPECT_GE(model.quality.protrusion_p95_m, model.quality.protrusion_mean_m * 0.5);
    EXPECT_LE(model.quality.protrusion_p95_m, model.quality.protrusion_max_m);
  }
}

TEST(SphereModel, BudgetTradesCountForProtrusion) {
  const TriangleMesh member = testing::placedBox({1.2, 0.14, 0.09}, {0, 0, 0});
  SphereFitOptions tight;
  tight.max_spheres = 4;
  SphereFitOptions loose;
  loose.max_spheres = 40;
  const SphereModel few = fitSpheres(member, tight);
  const SphereModel many = fitSpheres(member, loose);
  EXPECT_LE(few.quality.count, 4);
  EXPECT_LE(many.quality.count, 40);
  EXPECT_GT(many.quality.count, few.quality.count);
  EXPECT_LT(many.quality.protrusion_p95_m, few.quality.protrusion_p95_m);
  EXPECT_LT(many.quality.protrusion_p95_m, 0.06);
}

TEST(SphereModel, ABoundedFitGrowsWithTheLinkAndMeetsTheBound) {
  // Beams of one profile and growing length (a cart, a bridge, a rail's stretch): the count
  // grows with the length and every fit stays within the bound.
  SphereFitOptions options;
  options.max_spheres = 512;
  options.bound = ProtrusionBound{0.05, 0.10};
  options.target_protrusion_m = 0.005;
  int previous = 0;
  for (double length : {1.0, 3.0, 6.0}) {
    SCOPED_TRACE(length);
    const TriangleMesh beam = testing::placedBox({length, 0.2, 0.16}, {0, 0, 0});
    const SphereModel model = fitSpheres(beam, options);
    EXPECT_TRUE(model.quality.within_bound);
    EXPECT_LE(model.quality.protrusion_p95_m, 0.05);
    EXPECT_LE(model.quality.protrusion_max_m, 0.10);
    EXPECT_DOUBLE_EQ(model.quality.coverage, 1.0);
    EXPECT_GT(model.quality.count, previous);
    previous = model.quality.count;
    int outside = 0;
    for (const Eigen::Vector3d& p : randomSurfacePoints(beam, 5000, 3)) {
      outside += insideUnion(model.spheres, p) ? 0 : 1;
    }
    EXPECT_EQ(outside, 0);
  }
  // The same beam held to a cap it cannot meet the bound within: the tightest fit the cap
  // allows, flagged.
  options.max_spheres = 3;
  const SphereModel capped = fitSpheres(testing::placedBox({6.0, 0.2, 0.16}, {0, 0, 0}), options);
  EXPECT_FALSE(capped.quality.within_bound);
  EXPECT_LE(capped.quality.count, 3);
  EXPECT_GT(capped.quality.protrusion_max_m, 0.10);
}

TEST(SphereModel, ASphereMeshNeedsOneTightSphere) {
  const SphereModel model = fitSpheres(testing::uvSphere(0.3, {1, 2, 3}, 24, 48));
  ASSERT_EQ(model.spheres.size(), 1u);
  EXPECT_LT((model.spheres[0].center - Eigen::Vector3d(1, 2, 3)).norm(), 0.02);
  EXPECT_LT(model.quality.protrusion_max_m, 0.05);
}

TEST(SphereModel, IsDeterministic) {
  const TriangleMesh mesh = testing::zCylinder(0.2, 0.1, 0, 0, 0.8);
  const SphereModel a = fitSpheres(mesh);
  const SphereModel b = fitSpheres(mesh);
  ASSERT_EQ(a.spheres.size(), b.spheres.size());
  for (std::size_t i = 0; i < a.spheres.size(); ++i) {
    EXPECT_EQ(a.spheres[i].center, b.spheres[i].center);
    EXPECT_EQ(a.spheres[i].radius, b.spheres[i].radius);
  }
}

TEST(SphereModel, SurfaceSamplesHaveTheFillDistance) {
  // A box and thin, obtuse triangles (where a grid's slanted edge leaves the largest gaps).
  TriangleMesh slivers;
  slivers.vertices = {{0, 0, 0},   {1.0, 0, 0},   {0.97, 0.05, 0},
                      {0, 0, 0.3}, {0.6, 0, 0.3}, {0.05, 0.4, 0.3}};
  slivers.triangles = {{0, 1, 2}, {3, 4, 5}};
  for (const TriangleMesh& mesh : {testing::placedBox({0.5, 0.2, 0.1}, {0, 0, 0}), slivers}) {
    const double spacing = 0.02;
    const std::vector<Eigen::Vector3d> samples = sampleSurface(mesh, spacing);
    double worst = 0.0;
    for (const Eigen::Vector3d& p : randomSurfacePoints(mesh, 4000, 5)) {
      double nearest = 1e9;
      for (const Eigen::Vector3d& s : samples) nearest = std::min(nearest, (s - p).norm());
      worst = std::max(worst, nearest);
    }
    EXPECT_LE(worst, 1.25 * spacing);
  }
}

TEST(SphereModel, RejectsBadOptions) {
  SphereFitOptions options;
  options.max_spheres = 0;
  EXPECT_THROW(fitSpheres(testing::uvSphere(0.1, {0, 0, 0}), options), std::invalid_argument);
}

}  // namespace
}  // namespace cast::geometry
