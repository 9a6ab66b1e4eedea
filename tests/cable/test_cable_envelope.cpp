// The wrist-to-tool loops' envelopes (cable_envelope.hpp): the committed files of bar_lab hold
// every rest shape of the loop at joint-6 values and gravity directions that were not used to
// build them, the cover holds its points, the files round-trip and are refused by name when
// malformed or stale, and spheresFor picks the bin of joint 6's sector and the nearest direction.

#include "cast/cable/cable_dataset.hpp"
#include "cast/cable/cable_envelope.hpp"
#include "cast/robot/builtin_robots.hpp"
#include "cast/robot/robot_spheres.hpp"
#include "support/bar_lab.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <random>

#include <unistd.h>

namespace cast::cable {
namespace {

std::filesystem::path barLabDir() {
  return robot::builtinRobotsDir() / "bar_lab";
}

int cableIndex(const robot::RobotModel& model, const std::string& name) {
  for (std::size_t c = 0; c < model.cables().size(); ++c) {
    if (model.cables()[c].name == name) return static_cast<int>(c);
  }
  return -1;
}

class Envelopes : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    spheres_ = std::make_unique<robot::RobotSpheres>(robot::fitRobotSpheres(*testing::barLab()));
  }
  ~Envelopes() override { std::filesystem::remove_all(dir()); }
  static std::filesystem::path dir() {
    return std::filesystem::temp_directory_path() / ("cast_envelope_" + std::to_string(::getpid()));
  }
  std::filesystem::path temporary(const std::string& name) const {
    std::filesystem::create_directories(dir());
    return dir() / name;
  }
  static std::unique_ptr<robot::RobotSpheres> spheres_;
};
std::unique_ptr<robot::RobotSpheres> Envelopes::spheres_;

// Shapes at q6 and directions off both the build grid (q6 at whole steps of 15 degrees, the
// Fibonacci lattice untwisted) and the held-out grid the file reports (half steps, twist 1).
std::vector<double> unseenQ6() {
  std::vector<double> q6;
  for (int k = 0; k < 5; ++k) q6.push_back(-3.0 + 1.37 * k);  // not multiples of pi / 24
  return q6;
}
std::vector<Eigen::Matrix3Xd> unseenShapes(const robot::RobotModel& model,
                                           const robot::RobotSpheres& spheres, int cable) {
  return envelopeRestShapes(model, spheres, cable, unseenQ6(), sphereDirections(7, 2.3),
                            XpbdSettings{}, 3, 0);
}

TEST_F(Envelopes, CommittedEnvelopesHoldRestShapesNotUsedToBuildThem) {
  const robot::RobotModel& model = *testing::barLab();
  const std::vector<CableEnvelope> envelopes = loadCableEnvelopes(model, barLabDir());
  ASSERT_EQ(envelopes.size(), 2u);
  for (const CableEnvelope& envelope : envelopes) {
    SCOPED_TRACE(envelope.cable);
    EXPECT_EQ(envelope.figures.heldout_uncovered, 0);
    EXPECT_GE(envelope.figures.heldout_min_slack_m, 0.0);
    const std::vector<Eigen::Matrix3Xd> shapes =
        unseenShapes(model, *spheres_, cableIndex(model, envelope.cable));
    ASSERT_EQ(shapes.size(), 5u * 7u * 3u);
    const std::vector<Eigen::Vector3d> directions = sphereDirections(7, 2.3);
    // Each shape against the bin its q6 and gravity direction select (shapes: start outer, then
    // q6, direction inner).
    CableEnvelope bare = envelope;
    for (EnvelopeBin& bin : bare.bins) {
      for (geometry::Sphere& s : bin.spheres) s.radius -= envelope.figures.margin_m + 0.01;
    }
    int uncovered = 0, bare_uncovered = 0;
    double min_slack = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < shapes.size(); ++k) {
      const Eigen::Vector3d& g = directions[k % directions.size()];
      const double q6 = unseenQ6()[(k / directions.size()) % unseenQ6().size()];
      const EnvelopeCoverage coverage =
          envelopeCoverage(envelope.spheresFor(g, q6), {shapes[k]}, envelope.radius_m);
      uncovered += coverage.uncovered;
      min_slack = std::min(min_slack, coverage.min_slack_m);
      bare_uncovered +=
          envelopeCoverage(bare.spheresFor(g, q6), {shapes[k]}, envelope.radius_m).uncovered;
    }
    EXPECT_EQ(uncovered, 0);
    EXPECT_GE(min_slack, 0.0);
    // The check can fail: without its margin the bins leave some of these shapes' hose out
    // (the margin is what covers the shapes between the samples).
    EXPECT_GT(bare_uncovered, 0);
  }
}

TEST_F(Envelopes, TheLoopsRestShapeDependsOnGravityAndJointSix) {
  // Why a fixed volume has to cover every direction: the loop hangs where gravity points.
  const robot::RobotModel& model = *testing::barLab();
  const int cable = cableIndex(model, "robot1_tool_loop");
  const auto down = envelopeRestShapes(model, *spheres_, cable, {0.0}, {{0, 0, -1}}, {}, 1, 1);
  const auto up = envelopeRestShapes(model, *spheres_, cable, {0.0}, {{0, 0, 1}}, {}, 1, 1);
  const auto turned = envelopeRestShapes(model, *spheres_, cable, {2.0}, {{0, 0, -1}}, {}, 1, 1);
  const Eigen::Index middle = down[0].cols() / 2;
  EXPECT_GT((down[0].col(middle) - up[0].col(middle)).norm(), 0.1);
  EXPECT_GT((down[0].col(middle) - turned[0].col(middle)).norm(), 0.05);
  // Deterministic and thread-count independent.
  const auto twice =
      envelopeRestShapes(model, *spheres_, cable, {0.0, 2.0}, {{0, 0, -1}, {0, 0, 1}}, {}, 1, 2);
  EXPECT_EQ(twice[0], down[0]);
  EXPECT_EQ(twice[1], up[0]);
  EXPECT_EQ(twice[2], turned[0]);
}

TEST_F(Envelopes, AJammedStartIsLeftOutAndTheSampleKeepsARestShape) {
  // Robot1's loop hanging from its arch at q6 = -11 pi / 12 for this gravity direction starts
  // through the wrist and ends stretched over it: not a rest shape, so it is returned empty. The
  // sample's other starts rest at the hose's length (the 0.80 m loop is nowhere taut).
  const robot::RobotModel& model = *testing::barLab();
  const int cable = cableIndex(model, "robot1_tool_loop");
  const double length = model.cables()[static_cast<std::size_t>(cable)].rest_length_m;
  const Eigen::Vector3d g = sphereDirections(32, 1.0)[17];
  RestShapeCounts counts;
  const auto shapes = envelopeRestShapes(model, *spheres_, cable,
                                         {-std::numbers::pi + std::numbers::pi / 12.0}, {g}, {}, 3,
                                         1, &counts);
  ASSERT_EQ(shapes.size(), 3u);
  EXPECT_EQ(shapes[0].cols(), 0);
  EXPECT_GE(counts.jammed, 1);
  EXPECT_EQ(counts.taut, 0);
  int rested = 0;
  for (const Eigen::Matrix3Xd& shape : shapes) {
    if (shape.cols() == 0) continue;
    ++rested;
    EXPECT_LT(polylineLength(shape), (1.0 + kJamStretch) * length);
  }
  EXPECT_GE(rested, 1);
}

TEST(CoverPoints, HoldsEveryPointInflatedAndUsesTheBudget) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < 2000; ++k) points.emplace_back(u(rng), u(rng), 0.3 * u(rng));
  const std::vector<geometry::Sphere> cover = coverPoints(points, 0.04, 0.02, 12);
  EXPECT_EQ(cover.size(), 12u);
  std::vector<Eigen::Matrix3Xd> shapes(1, Eigen::Matrix3Xd(3, points.size()));
  for (std::size_t k = 0; k < points.size(); ++k)
    shapes[0].col(static_cast<Eigen::Index>(k)) = points[k];
  const EnvelopeCoverage coverage = envelopeCoverage(cover, shapes, 0.04);
  EXPECT_EQ(coverage.uncovered, 0);
  EXPECT_GE(coverage.min_slack_m, 0.02 - 1e-12);
  // More spheres: a tighter union (a smaller largest radius).
  auto largest = [](const std::vector<geometry::Sphere>& s) {
    return std::max_element(s.begin(), s.end(),
                            [](auto& a, auto& b) { return a.radius < b.radius; })
        ->radius;
  };
  EXPECT_LT(largest(coverPoints(points, 0.04, 0.02, 48)), largest(cover));
  // A point outside the union counts.
  shapes[0].col(0) = Eigen::Vector3d(5, 5, 5);
  EXPECT_EQ(envelopeCoverage(cover, shapes, 0.04).uncovered, 1);
  EXPECT_THROW(coverPoints({}, 0.04, 0.0, 4), EnvelopeError);
  try {
    coverPoints(points, 0.04, 0.0, 0);
    FAIL() << "no error";
  } catch (const EnvelopeError& error) {
    EXPECT_NE(std::string(error.what()).find("count must be >= 1"), std::string::npos);
  }
}

TEST(SphereDirections, AreUnitAndDifferWithTheTwist) {
  const auto a = sphereDirections(48);
  const auto b = sphereDirections(48, 1.0);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_NEAR(a[k].norm(), 1.0, 1e-12);
    sum += a[k];
    if (std::abs(a[k].z()) < 0.99) {
      EXPECT_GT((a[k] - b[k]).norm(), 1e-3);
    }
  }
  EXPECT_LT(sum.norm(), 0.5);  // spread over the sphere, not bunched
}

TEST_F(Envelopes, BuildRefusesACurveCableAndBadOptionsByName) {
  const robot::RobotModel& model = *testing::barLab();
  try {
    buildCableEnvelope(model, *spheres_, cableIndex(model, "robot1_cable"));
    FAIL() << "no error";
  } catch (const EnvelopeError& error) {
    EXPECT_NE(std::string(error.what()).find("'robot1_cable': model=\"curve\""), std::string::npos);
  }
  EnvelopeOptions options;
  options.margin_m = -0.1;
  try {
    buildCableEnvelope(model, *spheres_, cableIndex(model, "robot1_tool_loop"), options);
    FAIL() << "no error";
  } catch (const EnvelopeError& error) {
    EXPECT_NE(std::string(error.what()).find("margin_m: expected a finite value >= 0"),
              std::string::npos);
  }
}

TEST_F(Envelopes, FilesRoundTripAndAreRefusedByNameWhenBadOrStale) {
  const robot::RobotModel& model = *testing::barLab();
  const CableEnvelope committed = readCableEnvelope(barLabDir() / "robot1_tool_loop.envelope");
  const auto file = temporary("robot1_tool_loop.envelope");
  writeCableEnvelope(file, committed);
  const CableEnvelope back = readCableEnvelope(file);
  ASSERT_EQ(back.bins.size(), committed.bins.size());
  for (std::size_t b = 0; b < back.bins.size(); ++b) {
    EXPECT_EQ(back.bins[b].direction, committed.bins[b].direction);
    ASSERT_EQ(back.bins[b].spheres.size(), committed.bins[b].spheres.size());
    for (std::size_t k = 0; k < back.bins[b].spheres.size(); ++k) {
      EXPECT_EQ(back.bins[b].spheres[k].center, committed.bins[b].spheres[k].center);
      EXPECT_EQ(back.bins[b].spheres[k].radius, committed.bins[b].spheres[k].radius);
    }
  }
  EXPECT_EQ(back.figures.cone_half_angle_rad, committed.figures.cone_half_angle_rad);
  EXPECT_EQ(back.figures.heldout_min_slack_m, committed.figures.heldout_min_slack_m);
  EXPECT_EQ(back.figures.starts, 3);

  // A stale envelope (another hose radius) is refused, naming the file and the fix.
  CableEnvelope stale = committed;
  stale.radius_m = 0.05;
  writeCableEnvelope(file, stale);
  writeCableEnvelope(temporary("robot2_tool_loop.envelope"),
                     readCableEnvelope(barLabDir() / "robot2_tool_loop.envelope"));
  try {
    loadCableEnvelopes(model, dir());
    FAIL() << "no error";
  } catch (const CableFileError& error) {
    const std::string what = error.what();
    EXPECT_NE(what.find("robot1_tool_loop.envelope: built for a hose of radius 0.05"),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("cast cable envelope"), std::string::npos);
  }
  // A bad sphere line names the line.
  {
    std::ofstream out(file);
    out << "cast-cable-envelope 3\nrobot bar_lab\ncable robot1_tool_loop\nlink robot1_link_5\n"
           "radius_m 0.04\nrest_length_m 0.62\nq6_samples 1\ndirections 1\nstarts 1\n"
           "particles 48\nmargin_m 0\nnot_rested 0\ncone_half_angle_rad 3.2\n"
           "build_min_slack_m 0\nheldout 1 1\nheldout_min_slack_m 0\nheldout_uncovered 0\n"
           "jammed 0 0 0\nsectors 1 0\nbins 1\nbin 0 0 -1\nspheres 1\n0 0 0 -1\n";
  }
  try {
    readCableEnvelope(file);
    FAIL() << "no error";
  } catch (const CableFileError& error) {
    EXPECT_NE(std::string(error.what()).find(":23: a sphere needs a finite centre and a positive"),
              std::string::npos)
        << error.what();
  }
  // A second sector whose bin has another direction than sector 0's names the line.
  {
    std::ofstream out(file);
    out << "cast-cable-envelope 3\nrobot bar_lab\ncable robot1_tool_loop\nlink robot1_link_5\n"
           "radius_m 0.04\nrest_length_m 0.62\nq6_samples 2\ndirections 1\nstarts 1\n"
           "particles 48\nmargin_m 0\nnot_rested 0\ncone_half_angle_rad 3.2\n"
           "build_min_slack_m 0\nheldout 1 1\nheldout_min_slack_m 0\nheldout_uncovered 0\n"
           "jammed 0 0 0\nsectors 2 0\nbins 1\nbin 0 0 -1\nspheres 1\n0 0 0 1\nbin 0 0 1\nspheres 1\n0 0 0 1\n";
  }
  try {
    readCableEnvelope(file);
    FAIL() << "no error";
  } catch (const CableFileError& error) {
    EXPECT_NE(std::string(error.what()).find(":24: a bin's direction must be that of the same bin"),
              std::string::npos)
        << error.what();
  }
  // The version before joint-6 sectors is refused with the command that rebuilds it.
  {
    std::ofstream out(file);
    out << "cast-cable-envelope 2\n";
  }
  try {
    readCableEnvelope(file);
    FAIL() << "no error";
  } catch (const CableFileError& error) {
    EXPECT_NE(std::string(error.what()).find("cast cable envelope"), std::string::npos)
        << error.what();
  }
  std::filesystem::remove(file);
  EXPECT_THROW(loadCableEnvelopes(model, dir()), CableFileError);  // missing
}

TEST(Q6Sector, CoversOneTurnForAnyWinding) {
  EXPECT_EQ(q6Sector(-std::numbers::pi, 12), 0);
  EXPECT_EQ(q6Sector(std::numbers::pi - 1e-9, 12), 11);
  EXPECT_EQ(q6Sector(std::numbers::pi, 12), 0);  // one turn on: the first sector again
  EXPECT_EQ(q6Sector(0.1, 12), 6);
  EXPECT_EQ(q6Sector(0.1 + 2.0 * std::numbers::pi, 12), 6);
  EXPECT_EQ(q6Sector(0.1 - 4.0 * std::numbers::pi, 12), 6);
  EXPECT_EQ(q6Sector(-0.1, 12), 5);
  EXPECT_EQ(q6Sector(5.0, 1), 0);
}

TEST_F(Envelopes, SpheresForPicksTheSectorAndTheNearestBinWithinItsCone) {
  const robot::RobotModel& model = *testing::barLab();
  const std::vector<CableEnvelope> envelopes = loadCableEnvelopes(model, barLabDir());
  for (const CableEnvelope& envelope : envelopes) {
    SCOPED_TRACE(envelope.cable);
    ASSERT_GT(envelope.sectors, 1);
    const int per_sector = static_cast<int>(envelope.bins.size()) / envelope.sectors;
    ASSERT_EQ(per_sector * envelope.sectors, static_cast<int>(envelope.bins.size()));
    ASSERT_GT(per_sector, 1);
    // Every direction gets the bin of largest dot product within q6's sector, whatever its
    // length; each bin's own direction gets its bin.
    for (const double q6 : {-3.1, -0.2, 0.0, 1.3, 3.1, 7.5}) {
      const int first = q6Sector(q6, envelope.sectors) * per_sector;
      for (const Eigen::Vector3d& g : sphereDirections(200, 0.7)) {
        int best = first;
        for (int b = first + 1; b < first + per_sector; ++b) {
          if (envelope.bins[b].direction.dot(g) > envelope.bins[best].direction.dot(g)) best = b;
        }
        EXPECT_EQ(envelope.binFor(9.81 * g, q6), best);
        EXPECT_EQ(&envelope.spheresFor(g, q6), &envelope.bins[best].spheres);
        const double angle =
            std::acos(std::clamp(envelope.bins[best].direction.dot(g), -1.0, 1.0));
        EXPECT_LE(angle, envelope.figures.cone_half_angle_rad);
      }
      for (int b = first; b < first + per_sector; ++b) {
        EXPECT_EQ(envelope.binFor(envelope.bins[b].direction, q6), b);
      }
    }
  }
}

}  // namespace
}  // namespace cast::cable
