// The mesh type's validation and helpers.

#include "cast/geometry/triangle_mesh.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

namespace cast::geometry {
namespace {

TriangleMesh triangle() {
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  mesh.triangles = {{0, 1, 2}};
  return mesh;
}

MeshError::Kind rejectedKind(TriangleMesh mesh, const MeshLimits& limits = {}) {
  try {
    validateMesh(mesh, "part", limits);
  } catch (const MeshError& e) {
    EXPECT_EQ(e.object(), "part");
    EXPECT_EQ(std::string(e.what()).rfind("mesh 'part': ", 0), 0u) << e.what();
    return e.kind();
  }
  ADD_FAILURE() << "mesh accepted";
  return MeshError::Kind::kInvalidStructure;
}

TEST(ValidateMesh, DropsAndCountsDegenerateTriangles) {
  TriangleMesh mesh = triangle();
  mesh.vertices.push_back({2, 0, 0});
  mesh.triangles.push_back({0, 1, 3});  // collinear
  mesh.triangles.push_back({1, 1, 2});  // repeated vertex
  const MeshCleanup cleanup = validateMesh(mesh, "part", {});
  EXPECT_EQ(cleanup.degenerate_dropped, 2u);
  ASSERT_EQ(mesh.triangleCount(), 1u);
}

TEST(ValidateMesh, RejectsEachViolation) {
  TriangleMesh nan = triangle();
  nan.vertices[1].y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(rejectedKind(nan), MeshError::Kind::kNonFinite);

  TriangleMesh out_of_range = triangle();
  out_of_range.triangles.push_back({0, 1, 7});
  EXPECT_EQ(rejectedKind(out_of_range), MeshError::Kind::kIndexOutOfRange);

  TriangleMesh negative = triangle();
  negative.triangles[0][2] = -1;
  EXPECT_EQ(rejectedKind(negative), MeshError::Kind::kIndexOutOfRange);

  EXPECT_EQ(rejectedKind(TriangleMesh{}), MeshError::Kind::kEmpty);

  TriangleMesh flat = triangle();
  flat.vertices[2] = {0.5, 0, 0};
  EXPECT_EQ(rejectedKind(flat), MeshError::Kind::kEmpty);

  TriangleMesh two = triangle();
  two.triangles.push_back({0, 2, 1});
  EXPECT_EQ(rejectedKind(two, MeshLimits{1}), MeshError::Kind::kTooLarge);

  TriangleMesh far = triangle();
  far.vertices[2].z() = -(kWorldBound_m + 1.0);
  EXPECT_EQ(rejectedKind(far), MeshError::Kind::kOutOfBounds);
}

TEST(ValidateMesh, TheWorldBoundNamesTheObjectAndTheVertex) {
  TriangleMesh at_bound = triangle();
  at_bound.vertices[1].x() = kWorldBound_m;
  EXPECT_NO_THROW(checkWithinWorld(at_bound, "post"));
  TriangleMesh beyond = triangle();
  beyond.vertices[1].x() = 5e11;
  try {
    checkWithinWorld(beyond, "beam");
    FAIL() << "a vertex 5e11 m away was accepted";
  } catch (const MeshError& e) {
    EXPECT_EQ(e.kind(), MeshError::Kind::kOutOfBounds);
    EXPECT_EQ(e.object(), "beam");
    EXPECT_EQ(std::string(e.what()),
              "mesh 'beam': vertex 1 lies 5e+11 m from the origin along an axis; every vertex "
              "must be within 1000 m (the world bound)");
  }
}

TEST(TriangleMesh, BoxIsClosedOutwardAndHasTheRightArea) {
  const TriangleMesh box = boxMesh({1.0, 2.0, 3.0});
  EXPECT_EQ(box.triangleCount(), 12u);
  EXPECT_NEAR(surfaceArea(box), 2 * (2.0 + 3.0 + 6.0), 1e-12);
  // Divergence theorem: the signed volume is positive only for outward triangles.
  double volume = 0.0;
  for (const auto& t : box.triangles) {
    volume += box.vertices[t[0]].dot(box.vertices[t[1]].cross(box.vertices[t[2]])) / 6.0;
  }
  EXPECT_NEAR(volume, 6.0, 1e-12);
  const Eigen::AlignedBox3d b = bounds(box);
  EXPECT_TRUE(b.min().isApprox(Eigen::Vector3d(-0.5, -1.0, -1.5)));
  EXPECT_TRUE(scaled(box, 0.001).vertices[7].isApprox(Eigen::Vector3d(0.0005, 0.001, 0.0015)));
}

// Outward and closed (the signed volume equals the enclosed volume, positive), and every face
// plane at least `radius` from `axis_point` (the shape's centre line or centre): the mesh holds
// the shape. Returns the signed volume.
double checkContains(const TriangleMesh& mesh, double radius, bool cylinder) {
  double volume = 0.0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices[t[0]];
    const Eigen::Vector3d& b = mesh.vertices[t[1]];
    const Eigen::Vector3d& c = mesh.vertices[t[2]];
    volume += a.dot(b.cross(c)) / 6.0;
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    if (cylinder && std::abs(n.z()) > 0.5) continue;  // a cap: its plane is the cylinder's
    EXPECT_GE(n.dot(a), radius * (1.0 - 1e-12));      // outward, and outside the shape
  }
  return volume;
}

TEST(TriangleMesh, CylinderAndSphereMeshesHoldTheirShapes) {
  const double r = 0.3, length = 1.2;
  const TriangleMesh cylinder = cylinderMesh(r, length, 32);
  const double cylinder_volume = checkContains(cylinder, r, true);
  const double exact = std::numbers::pi * r * r * length;
  EXPECT_GT(cylinder_volume, exact);
  EXPECT_LT(cylinder_volume, exact * 1.01);  // 32 sides: 0.3 % more than the cylinder
  EXPECT_NEAR(bounds(cylinder).max().z(), 0.5 * length, 1e-12);
  const TriangleMesh sphere = sphereMesh(r, 2);
  EXPECT_EQ(sphere.triangleCount(), 320u);
  const double sphere_volume = checkContains(sphere, r, false);
  const double ball = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  EXPECT_GT(sphere_volume, ball);
  EXPECT_LT(sphere_volume, ball * 1.1);
  for (const Eigen::Vector3d& v : sphere.vertices) EXPECT_LT(v.norm(), r * 1.1);
}

}  // namespace
}  // namespace cast::geometry
