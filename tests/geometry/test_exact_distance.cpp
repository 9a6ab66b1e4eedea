// Exact mesh-mesh and mesh-plane distances against hand-worked geometry, the FCL behaviours
// exact_distance.hpp documents (overlap gives 0 not a negative distance, containment, touching,
// world-frame nearest points), and concurrent queries on shared MeshBvh objects.

#include "cast/geometry/exact_distance.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace cast::geometry {
namespace {

constexpr double kTol = 1e-9;
const double kHalfDiagonal = std::numbers::sqrt2 / 2.0;  // unit square's centre-to-corner

Eigen::Isometry3d at(double x, double y, double z) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(x, y, z);
  return X;
}

Eigen::Isometry3d rotated(const Eigen::Isometry3d& X, double angle, const Eigen::Vector3d& axis) {
  Eigen::Isometry3d out = X;
  out.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  return out;
}

TriangleMesh unitBox() {
  return boxMesh(Eigen::Vector3d::Ones());
}

// Latitude-longitude sphere, outward triangles: 2 * slices * (stacks - 1) of them. Ring i
// (1..stacks-1) is at polar angle pi i / stacks, vertex j of a ring at azimuth 2 pi j / slices.
TriangleMesh uvSphere(double r, int slices, int stacks) {
  TriangleMesh mesh;
  mesh.vertices.emplace_back(0, 0, r);
  for (int i = 1; i < stacks; ++i) {
    const double theta = std::numbers::pi * i / stacks;
    for (int j = 0; j < slices; ++j) {
      const double phi = 2.0 * std::numbers::pi * j / slices;
      mesh.vertices.emplace_back(r * std::sin(theta) * std::cos(phi),
                                 r * std::sin(theta) * std::sin(phi), r * std::cos(theta));
    }
  }
  mesh.vertices.emplace_back(0, 0, -r);
  const int south = static_cast<int>(mesh.vertices.size()) - 1;
  auto ring = [&](int i, int j) { return 1 + (i - 1) * slices + j % slices; };
  for (int j = 0; j < slices; ++j) mesh.triangles.push_back({0, ring(1, j), ring(1, j + 1)});
  for (int i = 1; i < stacks - 1; ++i) {
    for (int j = 0; j < slices; ++j) {
      mesh.triangles.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      mesh.triangles.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
  }
  for (int j = 0; j < slices; ++j) {
    mesh.triangles.push_back({south, ring(stacks - 1, j + 1), ring(stacks - 1, j)});
  }
  return mesh;
}

// Cylinder about z, centred at the origin, outward triangles: 4 * segments of them. Vertex 2j
// (bottom) and 2j+1 (top) are at azimuth 2 pi j / segments.
TriangleMesh cylinder(double r, double height, int segments) {
  TriangleMesh mesh;
  for (int j = 0; j < segments; ++j) {
    const double phi = 2.0 * std::numbers::pi * j / segments;
    mesh.vertices.emplace_back(r * std::cos(phi), r * std::sin(phi), -height / 2);
    mesh.vertices.emplace_back(r * std::cos(phi), r * std::sin(phi), height / 2);
  }
  const int bottom = 2 * segments;
  const int top = bottom + 1;
  mesh.vertices.emplace_back(0, 0, -height / 2);
  mesh.vertices.emplace_back(0, 0, height / 2);
  for (int j = 0; j < segments; ++j) {
    const int b0 = 2 * j, t0 = 2 * j + 1;
    const int b1 = 2 * ((j + 1) % segments), t1 = b1 + 1;
    mesh.triangles.push_back({b0, b1, t1});
    mesh.triangles.push_back({b0, t1, t0});
    mesh.triangles.push_back({top, t0, t1});
    mesh.triangles.push_back({bottom, b1, b0});
  }
  return mesh;
}

double signedVolume(const TriangleMesh& mesh) {
  double volume = 0.0;
  for (const auto& t : mesh.triangles) {
    volume += mesh.vertices[t[0]].dot(mesh.vertices[t[1]].cross(mesh.vertices[t[2]])) / 6.0;
  }
  return volume;
}

void expectNear(const Eigen::Vector3d& actual, const Eigen::Vector3d& expected, double tol) {
  EXPECT_LT((actual - expected).norm(), tol)
      << "actual " << actual.transpose() << ", expected " << expected.transpose();
}

// Checks the points of a colliding pair: they witness the depth along n_W.
void expectWitnesses(const MeshDistanceResult& r) {
  ASSERT_TRUE(r.in_collision);
  EXPECT_NEAR(r.n_W.norm(), 1.0, kTol);
  EXPECT_NEAR((r.p_WA - r.p_WB).dot(r.n_W), r.penetration_depth, kTol);
}

// Checks the nearest points of a separated pair: they realize the distance.
void expectConsistentPoints(const MeshDistanceResult& r) {
  ASSERT_FALSE(r.in_collision);
  ASSERT_FALSE(r.beyond_bound);
  EXPECT_NEAR((r.p_WB - r.p_WA).norm(), r.distance, kTol);
}

class ExactDistance : public ::testing::Test {
 protected:
  MeshBvh box_{unitBox(), "box"};
  MeshBvh other_box_{unitBox(), "other_box"};
};

TEST_F(ExactDistance, TestMeshesAreClosedAndOutward) {
  const TriangleMesh sphere = uvSphere(0.5, 25, 11);
  EXPECT_EQ(sphere.triangleCount(), 500u);
  EXPECT_GT(signedVolume(sphere), 0.0);
  EXPECT_GT(signedVolume(cylinder(0.3, 1.0, 32)), 0.0);
  EXPECT_TRUE(MeshBvh(sphere, "sphere").isClosed());
  EXPECT_TRUE(MeshBvh(cylinder(0.3, 1.0, 32), "cylinder").isClosed());
  EXPECT_TRUE(box_.isClosed());
  EXPECT_EQ(box_.componentCount(), 1u);
  EXPECT_EQ(box_.triangleCount(), 12u);
  EXPECT_TRUE(box_.localBounds().min().isApprox(Eigen::Vector3d::Constant(-0.5)));
}

TEST_F(ExactDistance, ClosednessWeldsRepeatedVerticesAndSeesHoles) {
  // A triangle soup (every triangle with its own three vertices, as in STL) is still closed.
  const TriangleMesh box = unitBox();
  TriangleMesh soup;
  for (const auto& t : box.triangles) {
    const int base = static_cast<int>(soup.vertices.size());
    for (int v : t) soup.vertices.push_back(box.vertices[v]);
    soup.triangles.push_back({base, base + 1, base + 2});
  }
  EXPECT_TRUE(MeshBvh(soup, "soup").isClosed());

  TriangleMesh open = box;
  open.triangles.pop_back();
  EXPECT_FALSE(MeshBvh(open, "open").isClosed());

  TriangleMesh flipped = box;  // one face turned inside out: edges no longer balance
  std::swap(flipped.triangles[0][1], flipped.triangles[0][2]);
  std::swap(flipped.triangles[1][1], flipped.triangles[1][2]);
  EXPECT_FALSE(MeshBvh(flipped, "flipped").isClosed());
}

TEST_F(ExactDistance, SeparatedAlongEachAxisInBothDirections) {
  for (int axis = 0; axis < 3; ++axis) {
    for (double sign : {1.0, -1.0}) {
      for (double gap : {1e-3, 0.25, 0.5, 2.0}) {
        Eigen::Vector3d centre = Eigen::Vector3d::Zero();
        centre[axis] = sign * (1.0 + gap);
        const MeshDistanceResult r = meshDistance(box_, Eigen::Isometry3d::Identity(), other_box_,
                                                  at(centre.x(), centre.y(), centre.z()));
        SCOPED_TRACE("axis " + std::to_string(axis) + " sign " + std::to_string(sign) + " gap " +
                     std::to_string(gap));
        EXPECT_NEAR(r.distance, gap, kTol);
        EXPECT_EQ(r.kind, CollisionKind::kNone);
        EXPECT_EQ(r.signedDistance(), r.distance);
        expectConsistentPoints(r);
        // On the facing faces, and opposite each other across the gap.
        EXPECT_NEAR(r.p_WA[axis], sign * 0.5, kTol);
        EXPECT_NEAR(r.p_WB[axis], sign * (0.5 + gap), kTol);
        for (int k = 0; k < 3; ++k) {
          if (k == axis) continue;
          EXPECT_LE(std::abs(r.p_WA[k]), 0.5 + kTol);
          EXPECT_NEAR(r.p_WA[k], r.p_WB[k], kTol);
        }
      }
    }
  }
}

TEST_F(ExactDistance, DiagonalSeparationsGoCornerToCornerAndEdgeToEdge) {
  const MeshDistanceResult corner =
      meshDistance(box_, Eigen::Isometry3d::Identity(), other_box_, at(2, 2, 2));
  EXPECT_NEAR(corner.distance, std::sqrt(3.0), kTol);
  expectNear(corner.p_WA, Eigen::Vector3d(0.5, 0.5, 0.5), kTol);
  expectNear(corner.p_WB, Eigen::Vector3d(1.5, 1.5, 1.5), kTol);

  // Vertical edges face each other: distance between (0.5, 0.5) and (1, 1) in the xy-plane.
  const MeshDistanceResult edge =
      meshDistance(box_, Eigen::Isometry3d::Identity(), other_box_, at(1.5, 1.5, 0));
  EXPECT_NEAR(edge.distance, std::sqrt(0.5), kTol);
  expectConsistentPoints(edge);
  EXPECT_NEAR(edge.p_WA.x(), 0.5, kTol);
  EXPECT_NEAR(edge.p_WA.y(), 0.5, kTol);
  EXPECT_NEAR(edge.p_WB.x(), 1.0, kTol);
  EXPECT_NEAR(edge.p_WB.y(), 1.0, kTol);
}

TEST_F(ExactDistance, NearestPointsAreInTheWorldFrame) {
  // Both boxes moved and turned; B sits 1.5 m along A's own x axis.
  const Eigen::Isometry3d X_WA = rotated(at(5, -2, 1), 0.3, Eigen::Vector3d(0.2, 0.1, 1));
  const Eigen::Isometry3d X_WB = X_WA * at(1.5, 0, 0);
  const MeshDistanceResult r = meshDistance(box_, X_WA, other_box_, X_WB);
  EXPECT_NEAR(r.distance, 0.5, kTol);
  expectConsistentPoints(r);
  const Eigen::Vector3d p_AA = X_WA.inverse() * r.p_WA;  // A's point in A's frame: on face x=+0.5
  const Eigen::Vector3d p_BB = X_WB.inverse() * r.p_WB;  // B's point in B's frame: on face x=-0.5
  EXPECT_NEAR(p_AA.x(), 0.5, kTol);
  EXPECT_NEAR(p_BB.x(), -0.5, kTol);
  EXPECT_NEAR(p_AA.y(), p_BB.y(), kTol);
  EXPECT_NEAR(p_AA.z(), p_BB.z(), kTol);
}

TEST_F(ExactDistance, SwappingTheMeshesSwapsThePoints) {
  const Eigen::Isometry3d X_WB = rotated(at(1.2, 1.9, 0.3), 0.4, Eigen::Vector3d(1, 1, 0));
  const MeshDistanceResult ab = meshDistance(box_, Eigen::Isometry3d::Identity(), other_box_, X_WB);
  const MeshDistanceResult ba = meshDistance(other_box_, X_WB, box_, Eigen::Isometry3d::Identity());
  EXPECT_GT(ab.distance, 0.1);
  EXPECT_NEAR(ab.distance, ba.distance, kTol);
  expectNear(ab.p_WA, ba.p_WB, 1e-7);
  expectNear(ab.p_WB, ba.p_WA, 1e-7);

  const MeshDistanceResult hit_ab =
      meshDistance(box_, Eigen::Isometry3d::Identity(), other_box_, at(0.8, 0, 0));
  const MeshDistanceResult hit_ba =
      meshDistance(other_box_, at(0.8, 0, 0), box_, Eigen::Isometry3d::Identity());
  EXPECT_NEAR(hit_ab.penetration_depth, hit_ba.penetration_depth, kTol);
  expectNear(hit_ab.n_W, -hit_ba.n_W, kTol);
}

TEST_F(ExactDistance, TouchingIsACollisionWithZeroDepth) {
  const MeshDistanceResult face =
      meshDistance(box_, Eigen::Isometry3d::Identity(), other_box_, at(1, 0, 0));
  EXPECT_TRUE(face.in_collision);
  EXPECT_EQ(face.kind, CollisionKind::kSurfacesIntersect);
  EXPECT_EQ(face.distance, 0.0);
  EXPECT_NEAR(face.penetration_depth, 0.0, kTol);

  const MeshDistanceResult corner =
      meshDistance(box_, Eigen::Isometry3d::Identity(), other_box_, at(1, 1, 1));
  EXPECT_TRUE(corner.in_collision);
  EXPECT_NEAR(corner.penetration_depth, 0.0, kTol);
  expectWitnesses(corner);
}

TEST_F(ExactDistance, OverlapGivesZeroDistanceAndTheDepthAlongTheAxis) {
  struct Case {
    Eigen::Vector3d centre;
    double depth;
    Eigen::Vector3d n_W;
  };
  const std::vector<Case> cases = {
      {{0.9, 0, 0}, 0.1, Eigen::Vector3d::UnitX()},
      {{0.7, 0.2, 0.1}, 0.3, Eigen::Vector3d::UnitX()},  // least overlap along x
      {{0.1, -0.75, 0.3}, 0.25, -Eigen::Vector3d::UnitY()},
      {{0, 0, -0.6}, 0.4, -Eigen::Vector3d::UnitZ()},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE("centre " + std::to_string(c.centre.x()) + " " + std::to_string(c.centre.y()) +
                 " " + std::to_string(c.centre.z()));
    const MeshDistanceResult r = meshDistance(box_, Eigen::Isometry3d::Identity(), other_box_,
                                              at(c.centre.x(), c.centre.y(), c.centre.z()));
    EXPECT_TRUE(r.in_collision);
    EXPECT_EQ(r.kind, CollisionKind::kSurfacesIntersect);
    EXPECT_EQ(r.distance, 0.0);  // FCL's mesh-mesh distance never goes negative
    EXPECT_NEAR(r.penetration_depth, c.depth, kTol);  // FCL's own per-contact depth says 1.0
    EXPECT_NEAR(r.signedDistance(), -c.depth, kTol);
    expectNear(r.n_W, c.n_W, kTol);
    // The witnesses are vertices of A and of B.
    expectWitnesses(r);
    EXPECT_NEAR(r.p_WA.cwiseAbs().minCoeff(), 0.5, kTol);
    EXPECT_NEAR((r.p_WB - c.centre).cwiseAbs().minCoeff(), 0.5, kTol);
  }
}

TEST_F(ExactDistance, DepthIsAnUpperBoundThatSeparatesWhenApplied) {
  // Random overlapping poses: moving B by (depth + 1 mm) along n_W must separate the boxes.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int collisions = 0;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Isometry3d X_WB =
        rotated(at(u(rng), u(rng), u(rng)), 3.0 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)));
    const MeshDistanceResult r =
        meshDistance(box_, Eigen::Isometry3d::Identity(), other_box_, X_WB);
    if (!r.in_collision) continue;
    ++collisions;
    expectWitnesses(r);
    Eigen::Isometry3d moved = X_WB;
    moved.translation() += (r.penetration_depth + 1e-3) * r.n_W;
    const MeshDistanceResult after =
        meshDistance(box_, Eigen::Isometry3d::Identity(), other_box_, moved);
    EXPECT_FALSE(after.in_collision) << "pose " << i;
    EXPECT_GT(after.distance, 0.0);
  }
  EXPECT_GT(collisions, 50);
}

TEST_F(ExactDistance, BoxTurned45DegreesPresentsAnEdge) {
  const double d = 2.0;
  // B's vertical edge points at A's face x = 0.5.
  const MeshDistanceResult edge_face =
      meshDistance(box_, Eigen::Isometry3d::Identity(), other_box_,
                   rotated(at(d, 0, 0), std::numbers::pi / 4, Eigen::Vector3d::UnitZ()));
  EXPECT_NEAR(edge_face.distance, d - kHalfDiagonal - 0.5, kTol);
  expectConsistentPoints(edge_face);
  EXPECT_NEAR(edge_face.p_WA.x(), 0.5, kTol);
  EXPECT_NEAR(edge_face.p_WA.y(), 0.0, kTol);
  EXPECT_NEAR(edge_face.p_WB.x(), d - kHalfDiagonal, kTol);
  EXPECT_NEAR(edge_face.p_WB.y(), 0.0, kTol);

  // Both turned: two vertical edges face each other.
  const MeshDistanceResult edge_edge = meshDistance(
      box_, rotated(at(0, 0, 0), std::numbers::pi / 4, Eigen::Vector3d::UnitZ()), other_box_,
      rotated(at(d, 0, 0), std::numbers::pi / 4, Eigen::Vector3d::UnitZ()));
  EXPECT_NEAR(edge_edge.distance, d - 2 * kHalfDiagonal, kTol);
  EXPECT_NEAR(edge_edge.p_WA.x(), kHalfDiagonal, kTol);

  // A's vertical edge (0.5, 0.5) points at the middle of a face of B turned 45 degrees at
  // (2, 2, 0): that face lies 0.5 from B's centre along (-1, -1)/sqrt 2.
  const MeshDistanceResult face_edge =
      meshDistance(box_, Eigen::Isometry3d::Identity(), other_box_,
                   rotated(at(2, 2, 0), std::numbers::pi / 4, Eigen::Vector3d::UnitZ()));
  EXPECT_NEAR(face_edge.distance, 3.0 / std::numbers::sqrt2 - 0.5, kTol);
  EXPECT_NEAR(face_edge.p_WA.x(), 0.5, kTol);
  EXPECT_NEAR(face_edge.p_WA.y(), 0.5, kTol);
  const double on_face = 2.0 - 0.5 / std::numbers::sqrt2;
  EXPECT_NEAR(face_edge.p_WB.x(), on_face, kTol);
  EXPECT_NEAR(face_edge.p_WB.y(), on_face, kTol);

  // Turned about y instead: a horizontal edge (along y) faces A's face x = 0.5.
  const MeshDistanceResult about_y =
      meshDistance(box_, Eigen::Isometry3d::Identity(), other_box_,
                   rotated(at(d, 0, 0), std::numbers::pi / 4, Eigen::Vector3d::UnitY()));
  EXPECT_NEAR(about_y.distance, d - kHalfDiagonal - 0.5, kTol);
  EXPECT_NEAR(about_y.p_WB.z(), 0.0, kTol);

  // Turned box overlapping A's face by 0.05 with its edge: depth 0.05 along x.
  const MeshDistanceResult dent = meshDistance(
      box_, Eigen::Isometry3d::Identity(), other_box_,
      rotated(at(0.45 + kHalfDiagonal, 0, 0), std::numbers::pi / 4, Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(dent.in_collision);
  EXPECT_NEAR(dent.penetration_depth, 0.05, kTol);
  expectNear(dent.n_W, Eigen::Vector3d::UnitX(), kTol);
}

TEST_F(ExactDistance, BoxAgainstTessellatedSphere) {
  const double r = 0.5;
  const MeshBvh sphere(uvSphere(r, 25, 11), "sphere");
  // Above the pole vertex (0, 0, r): the sphere's highest point.
  for (double gap : {0.01, 0.3}) {
    const MeshDistanceResult above =
        meshDistance(sphere, Eigen::Isometry3d::Identity(), box_, at(0.1, -0.2, r + 0.5 + gap));
    EXPECT_NEAR(above.distance, gap, kTol);
    expectNear(above.p_WA, Eigen::Vector3d(0, 0, r), kTol);
    expectNear(above.p_WB, Eigen::Vector3d(0, 0, r + gap), kTol);
  }
  // Beside it: the farthest vertices along x are those at azimuth 0 on rings 5 and 6 (polar
  // angles 5 pi / 11 and 6 pi / 11, same sine), at x = r sin(5 pi / 11), z = +-r cos(5 pi / 11).
  const double x_max = r * std::sin(5 * std::numbers::pi / 11);
  const MeshDistanceResult beside =
      meshDistance(sphere, Eigen::Isometry3d::Identity(), box_, at(x_max + 0.5 + 0.2, 0, 0));
  EXPECT_NEAR(beside.distance, 0.2, kTol);
  EXPECT_NEAR(beside.p_WA.x(), x_max, kTol);
  EXPECT_LE(std::abs(beside.p_WA.z()), r * std::cos(5 * std::numbers::pi / 11) + kTol);

  // The box's bottom face 0.1 below the pole: depth 0.1 along +z.
  const MeshDistanceResult dent =
      meshDistance(sphere, Eigen::Isometry3d::Identity(), box_, at(0, 0, r + 0.5 - 0.1));
  EXPECT_TRUE(dent.in_collision);
  EXPECT_NEAR(dent.penetration_depth, 0.1, kTol);
  expectNear(dent.n_W, Eigen::Vector3d::UnitZ(), kTol);
}

TEST_F(ExactDistance, BoxAgainstTessellatedCylinder) {
  const MeshBvh cyl(cylinder(0.3, 1.0, 32), "cylinder");
  // Over the top cap (z = 0.5).
  const MeshDistanceResult over =
      meshDistance(cyl, Eigen::Isometry3d::Identity(), box_, at(0, 0, 1.25));
  EXPECT_NEAR(over.distance, 0.25, kTol);
  EXPECT_NEAR(over.p_WA.z(), 0.5, kTol);
  EXPECT_LE(over.p_WA.head<2>().norm(), 0.3 + kTol);
  // Beside the side: the vertex column at azimuth 0 is at x = 0.3.
  const MeshDistanceResult side =
      meshDistance(cyl, Eigen::Isometry3d::Identity(), box_, at(0.3 + 0.5 + 0.15, 0, 0.2));
  EXPECT_NEAR(side.distance, 0.15, kTol);
  EXPECT_NEAR(side.p_WA.x(), 0.3, kTol);
  EXPECT_NEAR(side.p_WA.y(), 0.0, kTol);
  // Turned about y so its axis lies along x: the top cap now faces +x at x = 0.5.
  const Eigen::Isometry3d X_WC =
      rotated(at(0, 0, 0), std::numbers::pi / 2, Eigen::Vector3d::UnitY());
  const MeshDistanceResult end = meshDistance(cyl, X_WC, box_, at(0.5 + 0.5 + 0.4, 0, 0));
  EXPECT_NEAR(end.distance, 0.4, kTol);
  EXPECT_NEAR(end.p_WA.x(), 0.5, kTol);
}

TEST_F(ExactDistance, ContainmentIsACollisionFclDoesNotSee) {
  const MeshBvh big(boxMesh(Eigen::Vector3d::Constant(3.0)), "big");
  const MeshBvh small(boxMesh(Eigen::Vector3d::Constant(0.2)), "small");
  // Small box at x = 0.3 inside the big one: the nearest wall is x = 1.5, 1.1 away; the
  // shortest way out moves it 1.5 - 0.2 = 1.3 along +x.
  for (bool small_first : {true, false}) {
    const MeshDistanceResult r =
        small_first ? meshDistance(small, at(0.3, 0, 0), big, Eigen::Isometry3d::Identity())
                    : meshDistance(big, Eigen::Isometry3d::Identity(), small, at(0.3, 0, 0));
    EXPECT_TRUE(r.in_collision);
    EXPECT_EQ(r.kind, CollisionKind::kContainment);
    EXPECT_EQ(r.distance, 0.0);
    EXPECT_NEAR(r.penetration_depth, 1.3, kTol);
    expectNear(r.n_W, Eigen::Vector3d((small_first ? -1.0 : 1.0), 0, 0), kTol);
    // The witnesses: the small box's far side x = 0.2 and the big box's wall x = 1.5.
    expectWitnesses(r);
    const Eigen::Vector3d& on_small = small_first ? r.p_WA : r.p_WB;
    const Eigen::Vector3d& on_big = small_first ? r.p_WB : r.p_WA;
    EXPECT_NEAR(on_small.x(), 0.2, kTol);
    EXPECT_NEAR(on_big.x(), 1.5, kTol);
  }
  // Found also when the distance bound cut FCL short.
  DistanceOptions bounded;
  bounded.distance_bound = 0.05;
  const MeshDistanceResult cut =
      meshDistance(small, at(0.3, 0, 0), big, Eigen::Isometry3d::Identity(), bounded);
  EXPECT_TRUE(cut.in_collision);
  EXPECT_FALSE(cut.beyond_bound);
  EXPECT_NEAR(cut.p_WB.x(), 1.5, kTol);
  // Turned off on request: then only the surface distance remains.
  DistanceOptions blind;
  blind.detect_containment = false;
  const MeshDistanceResult surfaces =
      meshDistance(small, at(0.3, 0, 0), big, Eigen::Isometry3d::Identity(), blind);
  EXPECT_FALSE(surfaces.in_collision);
  EXPECT_NEAR(surfaces.distance, 1.1, kTol);
  // Inside the sphere's bounding box but outside the sphere: the winding number says outside.
  const MeshBvh sphere(uvSphere(0.5, 25, 11), "sphere");
  const MeshBvh tiny(boxMesh(Eigen::Vector3d::Constant(0.05)), "tiny");
  const MeshDistanceResult corner =
      meshDistance(tiny, at(0.42, 0.42, 0.42), sphere, Eigen::Isometry3d::Identity());
  EXPECT_FALSE(corner.in_collision);
  EXPECT_GT(corner.distance, 0.1);
  EXPECT_EQ(meshDistance(tiny, at(0.1, 0.2, -0.1), sphere, Eigen::Isometry3d::Identity()).kind,
            CollisionKind::kContainment);
}

TEST_F(ExactDistance, ContainmentNeedsAClosedOuterMeshAndChecksEveryComponent) {
  TriangleMesh open_big = boxMesh(Eigen::Vector3d::Constant(3.0));
  open_big.triangles.resize(10);  // drop the last face (x = +1.5): a bin, no volume
  const MeshBvh bin(open_big, "bin");
  const MeshBvh small(boxMesh(Eigen::Vector3d::Constant(0.2)), "small");
  const MeshDistanceResult in_bin =
      meshDistance(small, Eigen::Isometry3d::Identity(), bin, Eigen::Isometry3d::Identity());
  EXPECT_FALSE(in_bin.in_collision);
  EXPECT_NEAR(in_bin.distance, 1.4, kTol);

  // An open inner mesh (one triangle) inside a closed box is contained.
  TriangleMesh triangle;
  triangle.vertices = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}};
  triangle.triangles = {{0, 1, 2}};
  const MeshBvh big(boxMesh(Eigen::Vector3d::Constant(3.0)), "big");
  EXPECT_EQ(meshDistance(MeshBvh(triangle, "tri"), Eigen::Isometry3d::Identity(), big,
                         Eigen::Isometry3d::Identity())
                .kind,
            CollisionKind::kContainment);

  // Two boxes in one mesh, 10 m apart: only the second is inside `big` (placed at x = 10).
  TriangleMesh pair = boxMesh(Eigen::Vector3d::Constant(0.2));
  const TriangleMesh second = transformed(pair, at(10, 0, 0));
  const int offset = static_cast<int>(pair.vertices.size());
  pair.vertices.insert(pair.vertices.end(), second.vertices.begin(), second.vertices.end());
  for (auto t : second.triangles)
    pair.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  const MeshBvh two(pair, "two");
  EXPECT_EQ(two.componentCount(), 2u);
  EXPECT_TRUE(two.isClosed());
  EXPECT_EQ(meshDistance(two, Eigen::Isometry3d::Identity(), big, at(10, 0, 0)).kind,
            CollisionKind::kContainment);
  EXPECT_EQ(meshDistance(big, at(10, 0, 0), two, Eigen::Isometry3d::Identity()).kind,
            CollisionKind::kContainment);
  EXPECT_EQ(meshDistance(two, Eigen::Isometry3d::Identity(), big, at(5, 0, 0)).kind,
            CollisionKind::kNone);

  // An inside-out closed mesh still encloses its volume (winding number -1).
  TriangleMesh inverted = boxMesh(Eigen::Vector3d::Constant(3.0));
  for (auto& t : inverted.triangles) std::swap(t[1], t[2]);
  EXPECT_EQ(meshDistance(small, Eigen::Isometry3d::Identity(), MeshBvh(inverted, "inverted"),
                         Eigen::Isometry3d::Identity())
                .kind,
            CollisionKind::kContainment);
}

TEST_F(ExactDistance, DistanceBoundStopsEarlyAndStaysExactBelowIt) {
  const Eigen::Isometry3d X_WB = at(1.5, 0, 0);  // 0.5 apart
  DistanceOptions options;
  options.distance_bound = 1.0;
  const MeshDistanceResult below =
      meshDistance(box_, Eigen::Isometry3d::Identity(), other_box_, X_WB, options);
  EXPECT_FALSE(below.beyond_bound);
  EXPECT_NEAR(below.distance, 0.5, kTol);
  expectConsistentPoints(below);

  for (double bound : {0.3, 0.5}) {  // at least the bound away (0.5 is not closer than 0.5)
    options.distance_bound = bound;
    const MeshDistanceResult beyond =
        meshDistance(box_, Eigen::Isometry3d::Identity(), other_box_, X_WB, options);
    EXPECT_TRUE(beyond.beyond_bound);
    EXPECT_FALSE(beyond.in_collision);
    EXPECT_EQ(beyond.distance, bound);
    EXPECT_TRUE(beyond.p_WA.array().isNaN().all());
  }

  options.distance_bound = 0.01;
  const MeshDistanceResult hit =
      meshDistance(box_, Eigen::Isometry3d::Identity(), other_box_, at(0.9, 0, 0), options);
  EXPECT_TRUE(hit.in_collision);
  EXPECT_FALSE(hit.beyond_bound);
  EXPECT_NEAR(hit.penetration_depth, 0.1, kTol);
}

TEST_F(ExactDistance, FloorPlaneIsSignedAndExact) {
  const PlaneDistanceResult above = planeDistance(box_, at(3, 4, 0.7), Plane::floor());
  EXPECT_NEAR(above.signed_distance, 0.2, kTol);
  EXPECT_FALSE(above.in_collision());
  EXPECT_NEAR(above.p_WA.z(), 0.2, kTol);
  EXPECT_NEAR(above.p_WP.z(), 0.0, kTol);
  EXPECT_NEAR(above.p_WP.x(), above.p_WA.x(), kTol);

  // Turned 45 degrees about x: a horizontal edge hangs sqrt(2)/2 below the centre.
  const PlaneDistanceResult edge = planeDistance(
      box_, rotated(at(0, 0, 0.5), std::numbers::pi / 4, Eigen::Vector3d::UnitX()), Plane::floor());
  EXPECT_NEAR(edge.signed_distance, 0.5 - kHalfDiagonal, kTol);
  EXPECT_TRUE(edge.in_collision());
  EXPECT_NEAR(edge.p_WA.y(), 0.0, kTol);
  EXPECT_NEAR(std::abs(edge.p_WA.x()), 0.5, kTol);

  EXPECT_TRUE(
      planeDistance(box_, at(0, 0, 0.5), Plane::floor()).in_collision());  // resting: touching
  EXPECT_NEAR(planeDistance(box_, at(0, 0, -2), Plane::floor()).signed_distance, -2.5, kTol);

  // A sphere's lowest vertex is its south pole; the plane need not be the floor.
  const MeshBvh sphere(uvSphere(0.5, 25, 11), "sphere");
  EXPECT_NEAR(planeDistance(sphere, at(0, 0, 2), Plane::floor()).signed_distance, 1.5, kTol);
  const Plane wall{-Eigen::Vector3d::UnitX(), -4.0};  // the plane x = 4, solid for x > 4
  const PlaneDistanceResult near_wall = planeDistance(box_, at(3.2, 0, 0), wall);
  EXPECT_NEAR(near_wall.signed_distance, 0.3, kTol);
  EXPECT_NEAR(near_wall.p_WP.x(), 4.0, kTol);
}

TEST_F(ExactDistance, PlaneIgnoresVerticesOfDroppedDegenerateTriangles) {
  TriangleMesh mesh = unitBox();
  mesh.vertices.emplace_back(0.5, 0.5, -10.0);  // only used by a zero-area sliver
  mesh.vertices.emplace_back(0.5, 0.5, -20.0);
  mesh.triangles.push_back({7, 8, 9});  // 7 = (0.5, 0.5, 0.5): all three on one vertical line
  const MeshBvh box(mesh, "box_with_sliver");
  EXPECT_EQ(box.triangleCount(), 12u);
  EXPECT_TRUE(box.isClosed());  // the sliver adds no area, so what is left still encloses
  EXPECT_NEAR(planeDistance(box, at(0, 0, 1), Plane::floor()).signed_distance, 0.5, kTol);
}

TEST_F(ExactDistance, BadInputIsRejectedByName) {
  auto messageOf = [](auto&& f) -> std::string {
    try {
      f();
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "accepted";
  };
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d nan = at(1, 0, 0);
  nan.translation().y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(messageOf([&] { meshDistance(box_, I, other_box_, nan); }),
            "meshDistance: X_WB is not finite");
  EXPECT_EQ(messageOf([&] { meshDistance(box_, nan, other_box_, I); }),
            "meshDistance: X_WA is not finite");
  Eigen::Isometry3d scaled_pose = I;
  scaled_pose.linear() *= 2.0;
  EXPECT_EQ(messageOf([&] { meshDistance(box_, scaled_pose, other_box_, I); }),
            "meshDistance: X_WA is not a rigid transform (rotation not orthonormal)");
  Eigen::Isometry3d mirror = I;
  mirror.linear()(2, 2) = -1.0;
  EXPECT_EQ(messageOf([&] { planeDistance(box_, mirror, Plane::floor()); }),
            "planeDistance: X_WA is not a rigid transform (rotation not orthonormal)");
  DistanceOptions zero_bound;
  zero_bound.distance_bound = 0.0;
  EXPECT_EQ(messageOf([&] { meshDistance(box_, I, other_box_, at(2, 0, 0), zero_bound); }),
            "meshDistance: options.distance_bound must be > 0, got 0.000000");
  DistanceOptions nan_bound;
  nan_bound.distance_bound = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(messageOf([&] { meshDistance(box_, I, other_box_, at(2, 0, 0), nan_bound); }),
            "accepted");
  DistanceOptions no_contacts;
  no_contacts.max_contacts = 0;
  EXPECT_EQ(messageOf([&] { meshDistance(box_, I, other_box_, at(2, 0, 0), no_contacts); }),
            "meshDistance: options.max_contacts must be >= 1, got 0");
  EXPECT_EQ(messageOf([&] {
              planeDistance(box_, I, Plane{Eigen::Vector3d(0, 0, 2), 0.0});
            }),
            "planeDistance: plane.normal must be a finite unit vector");

  try {
    MeshBvh bad(TriangleMesh{}, "tool");
    ADD_FAILURE() << "empty mesh accepted";
  } catch (const MeshError& e) {
    EXPECT_EQ(e.kind(), MeshError::Kind::kEmpty);
    EXPECT_EQ(e.object(), "tool");
  }
  TriangleMesh non_finite = unitBox();
  non_finite.vertices[3].x() = std::numeric_limits<double>::infinity();
  try {
    MeshBvh bad(non_finite, "tool");
    ADD_FAILURE() << "non-finite mesh accepted";
  } catch (const MeshError& e) {
    EXPECT_EQ(e.kind(), MeshError::Kind::kNonFinite);
  }

  MeshBvh moved(unitBox(), "moved");
  const MeshBvh taker(std::move(moved));
  EXPECT_EQ(taker.name(), "moved");
  // A moved-from MeshBvh is refused, not dereferenced.
  // NOLINTNEXTLINE(bugprone-use-after-move)
  EXPECT_THROW(meshDistance(moved, I, other_box_, I), std::logic_error);
}

TEST_F(ExactDistance, ConcurrentQueriesOnSharedMeshesMatchSerialOnes) {
  const MeshBvh sphere(uvSphere(0.5, 25, 11), "sphere");
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  std::vector<Eigen::Isometry3d> poses;
  poses.reserve(300);
  for (int i = 0; i < 300; ++i) {
    poses.push_back(
        rotated(at(u(rng), u(rng), u(rng)), u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng))));
  }
  auto run = [&](std::vector<MeshDistanceResult>& out) {
    out.clear();
    for (const Eigen::Isometry3d& X : poses) {
      out.push_back(meshDistance(sphere, Eigen::Isometry3d::Identity(), box_, X));
      out.push_back(meshDistance(box_, X, other_box_, Eigen::Isometry3d::Identity()));
    }
  };
  std::vector<MeshDistanceResult> serial;
  run(serial);
  std::vector<MeshDistanceResult> first, second;
  std::thread t1([&] { run(first); });
  std::thread t2([&] { run(second); });
  t1.join();
  t2.join();
  int collisions = 0;
  ASSERT_EQ(first.size(), serial.size());
  ASSERT_EQ(second.size(), serial.size());
  for (std::size_t i = 0; i < serial.size(); ++i) {
    for (const auto* other : {&first[i], &second[i]}) {
      EXPECT_EQ(other->distance, serial[i].distance) << i;
      EXPECT_EQ(other->in_collision, serial[i].in_collision) << i;
      EXPECT_EQ(other->penetration_depth, serial[i].penetration_depth) << i;
      EXPECT_TRUE(other->p_WA == serial[i].p_WA) << i;
      EXPECT_TRUE(other->p_WB == serial[i].p_WB) << i;
    }
    collisions += serial[i].in_collision ? 1 : 0;
  }
  // Both branches were exercised.
  EXPECT_GT(collisions, 20);
  EXPECT_LT(collisions, static_cast<int>(serial.size()) - 20);
}

}  // namespace
}  // namespace cast::geometry

namespace cast::geometry {
namespace {

// A ball against the unit box (centred at the origin): face, edge, overlap, containment, bound.
TEST(SphereMeshDistance, MatchesHandWorkedDistancesToABox) {
  const MeshBvh box(boxMesh(Eigen::Vector3d::Ones()), "box");
  const Eigen::Isometry3d X = Eigen::Isometry3d::Identity();

  const MeshDistanceResult face = sphereMeshDistance({1.5, 0.0, 0.0}, 0.25, box, X);
  EXPECT_FALSE(face.in_collision);
  EXPECT_NEAR(face.distance, 0.75, 1e-9);
  EXPECT_NEAR(face.p_WA.x(), 1.25, 1e-9);
  EXPECT_NEAR(face.p_WB.x(), 0.5, 1e-9);

  const MeshDistanceResult edge = sphereMeshDistance({1.0, 1.0, 0.2}, 0.1, box, X);
  EXPECT_NEAR(edge.distance, std::sqrt(0.5) - 0.1, 1e-9);

  const MeshDistanceResult overlap = sphereMeshDistance({0.55, 0.0, 0.0}, 0.1, box, X);
  EXPECT_TRUE(overlap.in_collision);
  EXPECT_EQ(overlap.distance, 0.0);
  EXPECT_NEAR(overlap.penetration_depth, 0.05, 1e-9);

  const MeshDistanceResult inside = sphereMeshDistance({0.0, 0.1, 0.0}, 0.05, box, X);
  EXPECT_TRUE(inside.in_collision);
  EXPECT_EQ(inside.kind, CollisionKind::kContainment);

  DistanceOptions bounded;
  bounded.distance_bound = 0.3;
  const MeshDistanceResult far = sphereMeshDistance({1.5, 0.0, 0.0}, 0.25, box, X, bounded);
  EXPECT_TRUE(far.beyond_bound);
  EXPECT_EQ(far.distance, 0.3);
  // Placed meshes: the box moved by 1 along x.
  const MeshDistanceResult moved = sphereMeshDistance(
      {1.5, 0.0, 0.0}, 0.25, box, Eigen::Isometry3d(Eigen::Translation3d(1.0, 0.0, 0.0)));
  EXPECT_TRUE(moved.in_collision);
}

TEST(SphereMeshDistance, RefusesABadRadiusByName) {
  const MeshBvh box(boxMesh(Eigen::Vector3d::Ones()), "box");
  try {
    sphereMeshDistance({2.0, 0.0, 0.0}, -1.0, box, Eigen::Isometry3d::Identity());
    FAIL() << "no error";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("radius must be positive"), std::string::npos);
  }
}

}  // namespace
}  // namespace cast::geometry
