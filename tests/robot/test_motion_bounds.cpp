// Motion bounds against simulated motions: along random straight joint motions of bar_lab, no
// point within a link's extent moves farther than the link's bound, and no distance between two
// such points (on two links) changes by more than the pair's bound.

#include "cast/robot/kinematics.hpp"
#include "cast/robot/motion_bounds.hpp"
#include "support/bar_lab.hpp"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>
#include <vector>

namespace cast::robot {
namespace {

constexpr double kExtent = 0.4;  // every link's bodies reach this far from its origin here

// Points on every link within kExtent of its origin (the link frame), a few per link.
std::vector<std::vector<Eigen::Vector3d>> linkPoints(const RobotModel& model, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<std::vector<Eigen::Vector3d>> points(model.links().size());
  for (auto& on_link : points) {
    on_link.push_back(Eigen::Vector3d::Zero());
    while (on_link.size() < 6) {
      const Eigen::Vector3d p(u(rng), u(rng), u(rng));
      if (p.norm() <= 1.0) on_link.push_back(kExtent * p.normalized());  // on the extent's sphere
    }
  }
  return points;
}

// A random straight motion within the limits: a configuration and a random step from it.
std::pair<Eigen::VectorXd, Eigen::VectorXd> randomMotion(const RobotModel& model,
                                                         std::mt19937& rng) {
  const Eigen::VectorXd a = testing::randomConfiguration(model, rng);
  Eigen::VectorXd b = testing::randomConfiguration(model, rng);
  const double fraction = std::uniform_real_distribution<double>(0.05, 1.0)(rng);
  return {a, a + fraction * (b - a)};
}

TEST(MotionBounds, NoPointMovesFartherThanItsLinksBound) {
  const RobotModel& model = *testing::barLab();
  const std::vector<double> extent(model.links().size(), kExtent);
  const MotionBounds bounds(model, extent);
  std::mt19937 rng(7);
  const auto points = linkPoints(model, rng);
  KinematicsWorkspace ws(model);
  const int links = static_cast<int>(model.links().size());
  int tight = 0;  // motions that use at least a third of their bound somewhere
  for (int trial = 0; trial < 40; ++trial) {
    const auto [a, b] = randomMotion(model, rng);
    std::vector<std::vector<Eigen::Vector3d>> start(links);
    std::vector<double> moved(static_cast<std::size_t>(links), 0.0);
    constexpr int kSteps = 400;
    for (int s = 0; s <= kSteps; ++s) {
      forwardKinematics(model, ws, a + (b - a) * (static_cast<double>(s) / kSteps));
      for (int l = 0; l < links; ++l) {
        for (std::size_t i = 0; i < points[l].size(); ++i) {
          const Eigen::Vector3d p_W = ws.X_WL(l) * points[l][i];
          if (s == 0) {
            start[l].push_back(p_W);
          } else {
            moved[l] = std::max(moved[l], (p_W - start[l][i]).norm());
          }
        }
      }
    }
    bool uses_bound = false;
    for (int l = 0; l < links; ++l) {
      const double bound = bounds.link(l, b - a);
      EXPECT_LE(moved[l], bound + 1e-9) << model.links()[l].name << ", trial " << trial;
      if (bound > 0.0 && moved[l] > bound / 3) uses_bound = true;
    }
    tight += uses_bound ? 1 : 0;
  }
  EXPECT_GT(tight, 20) << "the bounds are far looser than the motions";
}

TEST(MotionBounds, NoDistanceBetweenTwoLinksChangesByMoreThanThePairsBound) {
  const RobotModel& model = *testing::barLab();
  const std::vector<double> extent(model.links().size(), kExtent);
  const MotionBounds bounds(model, extent);
  std::mt19937 rng(11);
  const auto points = linkPoints(model, rng);
  const auto link = [&](const char* name) { return *model.findLink(name); };
  // Pairs of one arm (the wrist about the forearm, the tool about the upper arm), across the arms
  // and a link against its own bridge.
  const std::vector<std::pair<int, int>> pairs = {
      {link("robot1_link_4"), link("robot1_link_6")},
      {link("robot1_link_2"), link("robot1_tool0")},
      {link("robot1_link_5"), link("robot2_link_5")},
      {link("bridge1"), link("robot1_link_3")},
      {link("robot2_link_6"), link("robot2_link_6")}};
  KinematicsWorkspace ws(model);
  for (int trial = 0; trial < 40; ++trial) {
    const auto [a, b] = randomMotion(model, rng);
    for (const auto& [la, lb] : pairs) {
      std::vector<double> start;
      double changed = 0.0;
      constexpr int kSteps = 200;
      for (int s = 0; s <= kSteps; ++s) {
        forwardKinematics(model, ws, a + (b - a) * (static_cast<double>(s) / kSteps));
        std::size_t n = 0;
        for (const Eigen::Vector3d& pa : points[la]) {
          for (const Eigen::Vector3d& pb : points[lb]) {
            const double d = (ws.X_WL(la) * pa - ws.X_WL(lb) * pb).norm();
            if (s == 0) {
              start.push_back(d);
            } else {
              changed = std::max(changed, std::abs(d - start[n]));
            }
            ++n;
          }
        }
      }
      EXPECT_LE(changed, bounds.pair(la, lb, b - a) + 1e-9)
          << model.links()[la].name << " / " << model.links()[lb].name << ", trial " << trial;
    }
  }
}

TEST(MotionBounds, SharedJointsDoNotCountForAPair) {
  const RobotModel& model = *testing::barLab();
  const std::vector<double> extent(model.links().size(), kExtent);
  const MotionBounds bounds(model, extent);
  const int link_4 = *model.findLink("robot1_link_4");
  const int link_6 = *model.findLink("robot1_link_6");
  Eigen::VectorXd delta = Eigen::VectorXd::Zero(model.dof());
  delta.head(7).setConstant(0.5);  // the gantry and joints 1-4: link_4 and link_6 move as one
  EXPECT_GT(bounds.link(link_6, delta), 1.0);
  EXPECT_EQ(bounds.pair(link_4, link_6, delta), 0.0);
  delta[7] = 0.1;  // joint 5 turns the wrist: 0.1 rad about an axis 0.163 m + extent from link_6
  EXPECT_NEAR(bounds.pair(link_4, link_6, delta), 0.1 * (0.163 + kExtent), 1e-12);
  EXPECT_EQ(bounds.pair(link_6, link_4, delta), bounds.pair(link_4, link_6, delta));
}

TEST(MotionBounds, BadExtentsAreRefusedWithTheLinksName) {
  const RobotModel& model = *testing::barLab();
  EXPECT_THROW(MotionBounds(model, std::vector<double>(3, 0.1)), std::invalid_argument);
  std::vector<double> extent(model.links().size(), 0.1);
  extent[1] = -1.0;
  try {
    MotionBounds bounds(model, extent);
    FAIL() << "a negative extent was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(model.links()[1].name), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cast::robot
