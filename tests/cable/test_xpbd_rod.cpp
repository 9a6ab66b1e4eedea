// The XPBD rod against physics: the analytic catenary, the effect of bending stiffness, length
// preservation, contacts, determinism and the reported step cap.

#include "cast/cable/xpbd_rod.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace cast::cable {
namespace {

constexpr double kLength = 1.25;

RodParameters chain() {
  RodParameters rod;
  rod.length_m = kLength;
  rod.radius_m = 0.04;
  rod.mass_per_m_kg = 1.5;
  rod.bending_stiffness_Nm2 = 0.0;
  return rod;
}

RodRest relax(const RodParameters& rod, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
              const std::vector<geometry::Sphere>& obstacles = {},
              const XpbdSettings& settings = {},
              const Eigen::Vector3d& bow = -Eigen::Vector3d::UnitZ()) {
  const Eigen::Matrix3Xd initial = initialRodShape(rod, a, b, bow, settings.particles);
  return relaxRod(rod, a, b, obstacles, settings, initial);
}

// The catenary of length L through a and b under gravity -z, evaluated at arc length s from a.
// In the vertical plane of the chord with horizontal offset d and rise v:
//   sqrt(L^2 - v^2) = 2 c sinh(d / (2 c)),  x0 = d / 2 - c atanh(v / L),
//   z(x) = c (cosh((x - x0) / c) - cosh(x0 / c)),  s(x) = c (sinh((x - x0) / c) + sinh(x0 / c)).
class Catenary {
 public:
  Catenary(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double length) : a_(a) {
    const Eigen::Vector3d chord = b - a;
    horizontal_ = Eigen::Vector3d(chord.x(), chord.y(), 0.0);
    const double d = horizontal_.norm();
    horizontal_ /= d;
    const double v = chord.z();
    const double target = std::sqrt(length * length - v * v);
    double low = 1e-4, high = 1e4;  // 2 c sinh(d / 2c) falls from infinity to d as c grows
    for (int i = 0; i < 200; ++i) {
      const double mid = std::sqrt(low * high);
      (2.0 * mid * std::sinh(d / (2.0 * mid)) > target ? low : high) = mid;
    }
    c_ = std::sqrt(low * high);
    x0_ = d / 2.0 - c_ * std::atanh(v / length);
  }

  Eigen::Vector3d at(double s) const {
    const double x = x0_ + c_ * std::asinh(s / c_ - std::sinh(x0_ / c_));
    const double z = c_ * (std::cosh((x - x0_) / c_) - std::cosh(x0_ / c_));
    return a_ + x * horizontal_ + z * Eigen::Vector3d::UnitZ();
  }

 private:
  Eigen::Vector3d a_;
  Eigen::Vector3d horizontal_;
  double c_ = 1.0;
  double x0_ = 0.0;
};

struct EndPair {
  const char* name;
  Eigen::Vector3d b;  // a is the origin
};

std::vector<EndPair> endPairs() {
  return {
      {"level", {0.8, 0.0, 0.0}},    {"deep sag", {0.3, 0.0, 0.0}},
      {"rising", {0.6, 0.0, 0.4}},   {"steep falling", {0.2, 0.0, -0.9}},
      {"diagonal", {0.5, 0.5, 0.3}}, {"almost taut (chord 0.992 L)", {1.24, 0.0, 0.0}},
  };
}

TEST(XpbdRod, ChainWithoutBendingRestsOnTheAnalyticCatenary) {
  const RodParameters rod = chain();
  for (const EndPair& pair : endPairs()) {
    SCOPED_TRACE(pair.name);
    const Eigen::Vector3d a = Eigen::Vector3d::Zero();
    const RodRest rest = relax(rod, a, pair.b);
    ASSERT_TRUE(rest.rested) << "last frame step " << rest.last_frame_step_m;
    const Catenary catenary(a, pair.b, kLength);
    const int n = static_cast<int>(rest.points.cols());
    double worst = 0.0;
    for (int i = 0; i < n; ++i) {
      const double s = kLength * i / (n - 1);
      worst = std::max(worst, (rest.points.col(i) - catenary.at(s)).norm());
    }
    EXPECT_LT(worst, 0.005) << "largest distance of a particle from the catenary";

    EXPECT_NEAR(polylineLength(rest.points), kLength, 0.005 * kLength);
  }
}

double lowestPoint(const RodRest& rest) {
  return rest.points.row(2).minCoeff();
}

TEST(XpbdRod, StifferRodsSagLess) {
  const Eigen::Vector3d a(0, 0, 0), b(0.7, 0.0, 0.0);
  std::vector<double> sags;
  for (double stiffness : {0.0, 0.2, 0.6, 2.0, 8.0}) {
    SCOPED_TRACE(stiffness);
    RodParameters rod = chain();
    rod.bending_stiffness_Nm2 = stiffness;
    const RodRest rest = relax(rod, a, b);
    ASSERT_TRUE(rest.rested);
    sags.push_back(-lowestPoint(rest));

    EXPECT_NEAR(polylineLength(rest.points), kLength, 0.005 * kLength);
  }
  for (std::size_t k = 1; k < sags.size(); ++k) EXPECT_LT(sags[k], sags[k - 1] - 3e-4) << k;
  EXPECT_GT(sags.front() - sags.back(), 0.015);
}

TEST(XpbdRod, DrapesOverABarOfSpheresAndKeepsItsLength) {
  RodParameters rod = chain();
  rod.bending_stiffness_Nm2 = 0.6;
  const Eigen::Vector3d a(0, 0, 0), b(0.6, 0.0, 0.0);
  // A horizontal bar across the rod's plane, as spheres along y.
  std::vector<geometry::Sphere> obstacles;
  for (double y = -0.8; y <= 0.8; y += 0.04) obstacles.push_back({{0.3, y, -0.25}, 0.06});
  // Started above the bar, it falls onto it.
  const RodRest rest = relax(rod, a, b, obstacles, {}, Eigen::Vector3d(0.0, 0.3, 1.0));
  ASSERT_TRUE(rest.rested);
  const RodRest free = relax(rod, a, b);
  const Eigen::Index middle = rest.points.cols() / 2;
  EXPECT_GT(rest.points(2, middle), free.points(2, middle) + 0.1) << "the sphere holds it up";
  for (int i = 0; i < rest.points.cols(); ++i) {
    for (const geometry::Sphere& sphere : obstacles) {
      EXPECT_GE((rest.points.col(i) - sphere.center).norm(), sphere.radius + rod.radius_m - 1e-3);
    }
  }
  EXPECT_NEAR(polylineLength(rest.points), kLength, 0.005 * kLength);
}

// Attachments lie inside their links' spheres; the rod must leave them without fighting the pins.
TEST(XpbdRod, LeavesTheSpheresThatHoldItsEndsWithoutStretching) {
  RodParameters rod = chain();
  rod.bending_stiffness_Nm2 = 0.6;
  const Eigen::Vector3d a(0, 0, 0), b(0.8, 0.0, 0.1);
  const std::vector<geometry::Sphere> obstacles = {
      {{0.05, 0.0, 0.02}, 0.22}, {{0.2, 0.0, 0.1}, 0.15}, {{0.78, 0.0, 0.05}, 0.12}};
  const RodRest rest = relax(rod, a, b, obstacles);
  ASSERT_TRUE(rest.rested);
  EXPECT_NEAR(polylineLength(rest.points), kLength, 0.005 * kLength);
  // Past its way out, no particle is inside a sphere.
  const int n = static_cast<int>(rest.points.cols());
  for (int i = 0; i < n; ++i) {
    const double s = kLength * i / (n - 1);
    for (const geometry::Sphere& sphere : obstacles) {
      const double reach = sphere.radius + rod.radius_m;
      const double way_out_a =
          (sphere.center - a).norm() < reach ? reach + (sphere.center - a).norm() : 0.0;
      const double way_out_b =
          (sphere.center - b).norm() < reach ? reach + (sphere.center - b).norm() : 0.0;
      if (s <= way_out_a + 0.03 || kLength - s <= way_out_b + 0.03) continue;
      EXPECT_GE((rest.points.col(i) - sphere.center).norm(), reach - 1e-3) << "particle " << i;
    }
  }
}

TEST(XpbdRod, IsDeterministic) {
  RodParameters rod = chain();
  rod.bending_stiffness_Nm2 = 0.6;
  const Eigen::Vector3d b(0.5, 0.2, -0.1);
  const std::vector<geometry::Sphere> obstacles = {{{0.25, 0.1, -0.3}, 0.1}};
  const RodRest first = relax(rod, Eigen::Vector3d::Zero(), b, obstacles);
  const RodRest second = relax(rod, Eigen::Vector3d::Zero(), b, obstacles);
  EXPECT_EQ(first.frames, second.frames);
  EXPECT_TRUE(first.points == second.points);
}

TEST(XpbdRod, ReportsTheFrameCapWhenHit) {
  XpbdSettings settings;
  settings.max_frames = 3;
  const RodRest rest = relax(chain(), Eigen::Vector3d::Zero(), {0.5, 0.0, 0.0}, {}, settings);
  EXPECT_FALSE(rest.rested);
  EXPECT_EQ(rest.frames, 3);
  EXPECT_GT(rest.last_frame_step_m, settings.rest_step_m);
}

TEST(XpbdRod, RejectsImpossibleRodsByName) {
  RodParameters rod = chain();
  EXPECT_THROW(
      {
        try {
          relax(rod, Eigen::Vector3d::Zero(), {2.0, 0.0, 0.0});
        } catch (const RodError& error) {
          EXPECT_STREQ(error.what(),
                       "rod attachments are 2 m apart, further than its length 1.25 m");
          throw;
        }
      },
      RodError);
  rod.mass_per_m_kg = -1.0;
  EXPECT_THROW(
      {
        try {
          relax(rod, Eigen::Vector3d::Zero(), {0.5, 0.0, 0.0});
        } catch (const RodError& error) {
          EXPECT_STREQ(error.what(), "rod mass_per_m_kg must be a positive finite number, got -1");
          throw;
        }
      },
      RodError);
}

}  // namespace
}  // namespace cast::cable
