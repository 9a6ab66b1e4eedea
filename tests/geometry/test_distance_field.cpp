// The signed distance field against independent references: analytic box distances,
// brute-force point-to-triangle distances, finite differences, a full rebuild.

#include "cast/geometry/distance_field.hpp"
#include "support/finite_difference.hpp"
#include "support/meshes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

namespace cast::geometry {
namespace {

using testing::boxSignedDistance;
using testing::bruteForceDistance;

constexpr double kNodeTolerance = 1e-6;

FieldOptions options(double cell = 0.05, double cap = 0.5) {
  FieldOptions o;
  o.cell_m = cell;
  o.max_distance_m = cap;
  o.margin_m = cap;
  o.planes.clear();  // the floor is tested on its own
  return o;
}

template <typename F>
void forEachNode(const DistanceField& field, F f) {
  const Eigen::Vector3i n = field.dims();
  for (int k = 0; k < n.z(); ++k) {
    for (int j = 0; j < n.y(); ++j) {
      for (int i = 0; i < n.x(); ++i) {
        f(i, j, k, Eigen::Vector3d(field.origin() + field.cellSize() * Eigen::Vector3d(i, j, k)));
      }
    }
  }
}

TEST(DistanceField, BoxNodesAreExactSignedDistances) {
  const Eigen::Vector3d size(0.4, 0.3, 0.2);
  const Eigen::Vector3d center(1.0, -0.5, 0.7);
  const auto field = DistanceField::build({{"box", testing::placedBox(size, center)}}, options());
  EXPECT_GT(field.nodeCount(), 1000u);
  double worst = 0.0;
  int inside = 0;
  forEachNode(field, [&](int i, int j, int k, const Eigen::Vector3d& p) {
    const double expected = std::clamp(boxSignedDistance(p, size, center), -0.5, 0.5);
    worst = std::max(worst, std::abs(field.node(i, j, k) - expected));
    inside += expected < 0;
  });
  EXPECT_LE(worst, kNodeTolerance);
  EXPECT_GT(inside, 50);
}

TEST(DistanceField, SphereAndCylinderNodesMatchBruteForceDistances) {
  const TriangleMesh sphere = testing::uvSphere(0.3, {0, 0, 1.0});
  const TriangleMesh cylinder = testing::zCylinder(0.15, 1.0, 0.0, 0.5, 1.3);
  for (const TriangleMesh* mesh : {&sphere, &cylinder}) {
    const auto field = DistanceField::build({{"shape", *mesh}}, options(0.04, 0.3));
    double worst = 0.0;
    forEachNode(field, [&](int i, int j, int k, const Eigen::Vector3d& p) {
      const double u = std::min(bruteForceDistance(*mesh, p), 0.3);
      const double expected = testing::insideConvex(*mesh, p) ? -u : u;
      worst = std::max(worst, std::abs(field.node(i, j, k) - expected));
    });
    EXPECT_LE(worst, kNodeTolerance);
  }
}

TEST(DistanceField, InterpolatedValuesStayWithinTheCellSize) {
  const double cell = 0.04;
  const Eigen::Vector3d center(0.2, 0.1, 1.0);
  const TriangleMesh sphere = testing::uvSphere(0.3, center, 24, 48);
  const auto field = DistanceField::build({{"sphere", sphere}}, options(cell, 0.4));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> offset(-0.6, 0.6);
  double worst = 0.0;
  for (int n = 0; n < 2000; ++n) {
    const Eigen::Vector3d p = center + Eigen::Vector3d(offset(rng), offset(rng), offset(rng));
    const double u = bruteForceDistance(sphere, p);
    const double exact = std::clamp(testing::insideConvex(sphere, p) ? -u : u, -0.4, 0.4);
    worst = std::max(worst, std::abs(field.distance(p) - exact));
  }
  EXPECT_LE(worst, cell);
}

TEST(DistanceField, GradientMatchesFiniteDifferencesInsideCells) {
  const auto field = DistanceField::build({{"box", testing::placedBox({0.5, 0.4, 0.3}, {0, 0, 1})},
                                           {"sphere", testing::uvSphere(0.2, {0.6, 0.2, 1.1})}},
                                          options(0.05, 0.5));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> coordinate(-0.6, 0.9);
  int checked = 0;
  for (int n = 0; n < 500; ++n) {
    const Eigen::Vector3d p(coordinate(rng), coordinate(rng), 1.0 + coordinate(rng) * 0.5);
    // Away from kinks: the trilinear field is smooth inside a cell, not across its faces.
    const Eigen::Vector3d f = (p - field.origin()) / field.cellSize();
    const Eigen::Vector3d frac = f - f.array().floor().matrix();
    if ((frac.array() < 1e-3).any() || (frac.array() > 1 - 1e-3).any()) continue;
    Eigen::Vector3d gradient;
    field.distance(p, &gradient);
    const Eigen::MatrixXd numeric = testing::centralDifferences(
        [&](const Eigen::VectorXd& x) {
          return Eigen::VectorXd::Constant(1, field.distance(Eigen::Vector3d(x)));
        },
        p, 1e-7);
    EXPECT_LE((numeric.transpose() - gradient).cwiseAbs().maxCoeff(), 1e-6) << p.transpose();
    ++checked;
  }
  EXPECT_GT(checked, 400);
}

TEST(DistanceField, GradientPointsAwayFromTheSurface) {
  const Eigen::Vector3d center(0, 0, 1);
  const auto field =
      DistanceField::build({{"sphere", testing::uvSphere(0.3, center, 24, 48)}}, options(0.02));
  for (const Eigen::Vector3d& direction : {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, -1, 0),
                                           Eigen::Vector3d(1, 1, 1).normalized()}) {
    for (double radius : {0.22, 0.45}) {  // inside and outside
      Eigen::Vector3d gradient;
      field.distance(center + radius * direction, &gradient);
      EXPECT_GT(gradient.normalized().dot(direction), 0.98) << radius;
      // Inside a faceted sphere the faces' medial sheets reach far in: only outside is the
      // field smooth enough for a unit gradient.
      if (radius > 0.3) {
        EXPECT_NEAR(gradient.norm(), 1.0, 0.05);
      }
    }
  }
}

TEST(DistanceField, SignHoldsForAnOpenMesh) {
  // A box with one face missing (two triangles): the winding number inside stays ~5/6.
  TriangleMesh open = testing::placedBox({0.6, 0.6, 0.6}, {0, 0, 1});
  open.triangles.erase(open.triangles.begin(), open.triangles.begin() + 2);  // the -z face
  const auto field = DistanceField::build({{"open", open}}, options(0.05));
  EXPECT_LT(field.distance({0, 0, 1}), -0.25);
  EXPECT_LT(field.distance({0.2, -0.2, 1.15}), -0.05);
  EXPECT_GT(field.distance({0, 0, 1.5}), 0.15);
  EXPECT_GT(field.distance({0.5, 0, 1}), 0.15);
}

TEST(DistanceField, IncrementalUnionEqualsAFullRebuild) {
  FieldOptions o = options(0.04, 0.4);
  o.region = Eigen::AlignedBox3d(Eigen::Vector3d(-1, -1, 0), Eigen::Vector3d(2, 1, 2));
  const FieldObject table{"table", testing::placedBox({1.2, 0.6, 0.05}, {0, 0, 0.75})};
  const FieldObject post{"post", testing::zCylinder(0.05, 0.3, 0.1, 0.775, 1.4)};
  const FieldObject beam{"beam", testing::placedBox({1.2, 0.14, 0.09}, {1.0, 0.2, 1.45})};
  const auto full = DistanceField::build({table, post, beam}, o);
  const auto incremental = DistanceField::build({table}, o).withObject(post).withObject(beam);
  ASSERT_EQ(full.nodeCount(), incremental.nodeCount());
  EXPECT_TRUE(std::equal(full.nodes().begin(), full.nodes().end(), incremental.nodes().begin()));
  EXPECT_EQ(full.contentHash(), incremental.contentHash());

  // Removal rebuilds the neighbourhood and equals the field built without the object.
  const auto removed = full.withoutObject("post");
  const auto without = DistanceField::build({table, beam}, o);
  EXPECT_TRUE(std::equal(removed.nodes().begin(), removed.nodes().end(), without.nodes().begin()));
  EXPECT_EQ(removed.contentHash(), without.contentHash());
  EXPECT_EQ(removed.objectIds(), (std::vector<std::string>{"table", "beam"}));

  // Nodes farther than the truncation from the new object's bounds are untouched by the add.
  const auto before = DistanceField::build({table, post}, o);
  const Eigen::AlignedBox3d beam_box = bounds(beam.mesh);
  int far_nodes = 0;
  forEachNode(full, [&](int i, int j, int k, const Eigen::Vector3d& p) {
    if (beam_box.exteriorDistance(p) > 0.4 + 1e-9) {
      ++far_nodes;
      ASSERT_EQ(full.node(i, j, k), before.node(i, j, k));
    }
  });
  EXPECT_GT(far_nodes, 10000);
}

TEST(DistanceField, BuildOrderDoesNotMatterForOverlappingObjects) {
  FieldOptions o = options(0.04, 0.4);
  o.region = Eigen::AlignedBox3d(Eigen::Vector3d(-1, -1, 0), Eigen::Vector3d(1, 1, 2));
  const FieldObject a{"a", testing::placedBox({0.6, 0.3, 0.3}, {0, 0, 1})};
  const FieldObject b{"b", testing::uvSphere(0.25, {0.2, 0.1, 1.1})};    // overlaps a
  const FieldObject c{"c", testing::zCylinder(0.1, -0.3, 0, 0.6, 1.4)};  // overlaps a
  const auto forward = DistanceField::build({a, b, c}, o);
  const auto backward = DistanceField::build({c, b, a}, o);
  const auto incremental = DistanceField::build({b}, o).withObject(c).withObject(a);
  EXPECT_TRUE(std::equal(forward.nodes().begin(), forward.nodes().end(), backward.nodes().begin()));
  EXPECT_TRUE(
      std::equal(forward.nodes().begin(), forward.nodes().end(), incremental.nodes().begin()));
  EXPECT_EQ(forward.contentHash(), backward.contentHash());
  const auto removed = forward.withoutObject("b").withObject(b);
  EXPECT_TRUE(std::equal(forward.nodes().begin(), forward.nodes().end(), removed.nodes().begin()));
}

TEST(DistanceField, TruncationShorterThanTwoCellsStillWorks) {
  const Eigen::Vector3d size(0.4, 0.3, 0.2);
  const Eigen::Vector3d center(0, 0, 1);
  for (const auto& [cell, cap] : {std::pair{0.3, 0.5}, std::pair{0.02, 0.01}}) {
    FieldOptions o = options(cell, cap);
    const auto field = DistanceField::build({{"box", testing::placedBox(size, center)}}, o);
    double worst = 0.0;
    forEachNode(field, [&](int i, int j, int k, const Eigen::Vector3d& p) {
      const double expected = std::clamp(boxSignedDistance(p, size, center), -cap, cap);
      worst = std::max(worst, std::abs(field.node(i, j, k) - expected));
    });
    EXPECT_LE(worst, kNodeTolerance) << cell << " " << cap;
  }
}

TEST(DistanceField, ARegionDeepInsideAnObjectIsInside) {
  FieldOptions o = options(0.05, 0.5);
  o.region = Eigen::AlignedBox3d(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 1, 1));
  const auto field =
      DistanceField::build({{"block", testing::placedBox({10, 10, 10}, {0.5, 0.5, 0.5})}}, o);
  EXPECT_DOUBLE_EQ(field.distance({0.5, 0.5, 0.5}), -0.5);
  EXPECT_LT(*std::max_element(field.nodes().begin(), field.nodes().end()), 0.0f);
}

TEST(DistanceField, NonFinitePointsAreNeverFree) {
  const auto field =
      DistanceField::build({{"box", testing::placedBox({0.2, 0.2, 0.2}, {0, 0, 1})}}, options());
  Eigen::Vector3d gradient(1, 1, 1);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(field.distance({nan, 0, 1}, &gradient), -std::numeric_limits<double>::infinity());
  EXPECT_EQ(gradient, Eigen::Vector3d::Zero());
  EXPECT_EQ(field.distance({0, std::numeric_limits<double>::infinity(), 1}),
            -std::numeric_limits<double>::infinity());
  EXPECT_NEAR(field.interpolationBound(), 0.8660254 * 0.05, 1e-9);
}

TEST(DistanceField, HugeRegionsAreRefusedNotOverflowed) {
  FieldOptions o = options(0.02, 0.5);
  o.region = Eigen::AlignedBox3d(Eigen::Vector3d(-84000, -84000, -84000),
                                 Eigen::Vector3d(84000, 84000, 84000));
  EXPECT_THROW(DistanceField::build({}, o), FieldError);
  TriangleMesh bad = testing::placedBox({0.2, 0.2, 0.2}, {0, 0, 1});
  bad.vertices[3].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(DistanceField::build({{"bad", bad}}, options()), FieldError);
}

TEST(DistanceField, IdsAreCheckedOnUpdates) {
  const FieldObject box{"box", testing::placedBox({0.2, 0.2, 0.2}, {0, 0, 1})};
  const auto field = DistanceField::build({box}, options());
  EXPECT_THROW(field.withObject(box), FieldError);
  EXPECT_THROW(field.withoutObject("nothing"), FieldError);
  EXPECT_THROW(DistanceField::build({box, box}, options()), FieldError);
}

TEST(DistanceField, OutsideTheGridTheAnswerIsAConservativeLowerBound) {
  FieldOptions o = options(0.05, 0.5);
  o.region = Eigen::AlignedBox3d(Eigen::Vector3d(-0.5, -0.5, 0), Eigen::Vector3d(0.5, 0.5, 1));
  const Eigen::Vector3d size(0.4, 0.4, 3.0);
  const Eigen::Vector3d center(1.5, 0, 1.5);  // a column outside the region
  const auto field = DistanceField::build({{"column", testing::placedBox(size, center)}}, o);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> coordinate(-1.0, 3.0);
  for (int n = 0; n < 500; ++n) {
    const Eigen::Vector3d p(coordinate(rng), coordinate(rng) - 1.0, coordinate(rng));
    if (field.gridBox().contains(p)) continue;
    const double truth = boxSignedDistance(p, size, center);
    EXPECT_LE(field.distance(p), std::max(truth, 0.0) + 1e-12) << p.transpose();
  }
  // Right next to the column but outside the grid: near, not free.
  EXPECT_NEAR(field.distance({1.25, 0, 2.0}), 0.05, 1e-12);
  Eigen::Vector3d gradient;
  field.distance({1.0, 0, 2.0}, &gradient);
  EXPECT_TRUE(gradient.isApprox(Eigen::Vector3d(-1, 0, 0)));
}

// freeRadius holds at random points of its ball, for centres inside the grid (near and inside a
// non-convex object, whose bounding box outside the grid is far below its true distance, with the
// floor), outside it, and for balls across its edge.
TEST(DistanceField, TheFreeRadiusHoldsOverItsBall) {
  FieldOptions o = options(0.05, 0.5);
  o.planes = {Plane{}};
  o.region = Eigen::AlignedBox3d(Eigen::Vector3d(-1, -1, 0), Eigen::Vector3d(1, 1, 2));
  // Two bars as one object: its bounding box spans the empty space between them, and one bar
  // leaves the grid.
  TriangleMesh bars = testing::placedBox({0.2, 0.2, 1.0}, {-0.6, 0, 1.0});
  const TriangleMesh other = testing::placedBox({0.2, 0.2, 1.0}, {1.2, 0, 1.0});
  const auto offset = static_cast<int>(bars.vertices.size());
  bars.vertices.insert(bars.vertices.end(), other.vertices.begin(), other.vertices.end());
  for (const auto& t : other.triangles) {
    bars.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  }
  const auto field = DistanceField::build({{"bars", bars}}, o);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int inside = 0, outside = 0, across = 0;
  for (int n = 0; n < 600; ++n) {
    const double spread = n % 2 == 0 ? 0.9 : 2.0;  // half the centres within the grid
    const Eigen::Vector3d p(spread * unit(rng), spread * unit(rng), 1.0 + spread * unit(rng));
    const double level = 0.15 * (1.0 + unit(rng));
    const double radius = field.freeRadius(p, level);
    if (!(radius > 0.0)) {
      EXPECT_LE(field.distance(p), level) << p.transpose();
      continue;
    }
    const Eigen::AlignedBox3d grid = field.gridBox();
    const Eigen::AlignedBox3d ball(p.array() - radius, p.array() + radius);
    if (grid.contains(ball)) {
      ++inside;
    } else if (grid.exteriorDistance(p) > radius) {
      ++outside;
    } else {
      ++across;
    }
    for (int m = 0; m < 300; ++m) {
      Eigen::Vector3d step(unit(rng), unit(rng), unit(rng));
      if (step.norm() > 1.0) continue;
      EXPECT_GE(field.distance(p + radius * step), level) << p.transpose() << " r " << radius;
    }
  }
  EXPECT_GT(inside, 50);
  EXPECT_GT(outside, 50);
  EXPECT_GT(across, 20);
}

TEST(DistanceField, FloorPlaneCombinesWithTheGrid) {
  FieldOptions o = options(0.05, 0.5);
  o.planes = {Plane{}};
  const auto field =
      DistanceField::build({{"box", testing::placedBox({0.2, 0.2, 0.2}, {0, 0, 1.5})}}, o);
  EXPECT_GE(field.gridBox().min().z(), -0.05 - 1e-12);  // the automatic region stops at the floor
  Eigen::Vector3d gradient;
  EXPECT_NEAR(field.distance({0.3, 0.2, 0.12}, &gradient), 0.12, 1e-12);
  EXPECT_TRUE(gradient.isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_NEAR(field.distance({5, 5, -0.2}), -0.2, 1e-12);  // under the floor, outside the grid
  EXPECT_NEAR(field.distance({0, 0, 1.5}), -0.1, 1e-6);    // inside the box
}

TEST(DistanceField, ResultsDoNotDependOnTheThreadCount) {
  FieldOptions one = options(0.03, 0.4);
  one.threads = 1;
  FieldOptions two = one;
  two.threads = 2;
  std::vector<FieldObject> objects = {{"s", testing::uvSphere(0.25, {0, 0, 1})},
                                      {"c", testing::zCylinder(0.1, 0.4, 0, 0.5, 1.5)}};
  const auto a = DistanceField::build(objects, one);
  const auto b = DistanceField::build(objects, two);
  EXPECT_TRUE(std::equal(a.nodes().begin(), a.nodes().end(), b.nodes().begin()));
}

TEST(DistanceField, SaveAndLoadRoundTrip) {
  const auto dir = std::filesystem::temp_directory_path() / "cast_field_io";
  std::filesystem::create_directories(dir);
  const std::vector<FieldObject> objects = {{"a", testing::placedBox({0.3, 0.3, 0.3}, {0, 0, 1})},
                                            {"b", testing::uvSphere(0.2, {0.5, 0, 1})}};
  const FieldOptions o = options(0.05, 0.4);
  const auto field = DistanceField::build(objects, o);
  const auto file = dir / "field.castsdf";
  field.save(file);
  const auto loaded = DistanceField::load(file, objects, o);
  EXPECT_EQ(loaded.contentHash(), field.contentHash());
  EXPECT_TRUE(std::equal(field.nodes().begin(), field.nodes().end(), loaded.nodes().begin()));
  // The inside masks came back too: removal after load equals removal before.
  const auto r1 = field.withoutObject("b");
  const auto r2 = loaded.withoutObject("b");
  EXPECT_TRUE(std::equal(r1.nodes().begin(), r1.nodes().end(), r2.nodes().begin()));

  std::vector<FieldObject> moved = objects;
  moved[1].mesh = testing::uvSphere(0.2, {0.55, 0, 1});
  EXPECT_THROW(DistanceField::load(file, moved, o), FieldError);
  EXPECT_THROW(DistanceField::load(dir / "missing.castsdf", objects, o), FieldError);
  {  // flip one byte inside the node values: the checksum catches it
    std::fstream io(file, std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(64);
    io.put('\x7f');
  }
  EXPECT_THROW(DistanceField::load(file, objects, o), FieldError);
  field.save(file);
  const auto size = std::filesystem::file_size(file);
  std::filesystem::resize_file(file, size - 20);
  EXPECT_THROW(DistanceField::load(file, objects, o), FieldError);
  std::filesystem::remove_all(dir);
}

TEST(DistanceField, RejectsBadOptions) {
  const std::vector<FieldObject> box = {{"b", testing::placedBox({0.2, 0.2, 0.2}, {0, 0, 1})}};
  FieldOptions o = options();
  o.cell_m = 0.0;
  EXPECT_THROW(DistanceField::build(box, o), FieldError);
  o = options();
  o.max_nodes = 100;
  EXPECT_THROW(DistanceField::build(box, o), FieldError);
  EXPECT_THROW(DistanceField::build({}, options()), FieldError);  // no objects, no region
}

}  // namespace
}  // namespace cast::geometry
