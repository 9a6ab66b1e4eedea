// The self-collision link pairs of bar_lab.

#include "cast/robot/self_collision_pairs.hpp"
#include "cast/robot/urdf_loader.hpp"
#include "support/bar_lab.hpp"

#include <gtest/gtest.h>

#include <algorithm>

namespace cast::robot {
namespace {

class SelfCollisionPairs : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = testing::barLab();
    spheres_ = std::make_unique<RobotSpheres>(fitRobotSpheres(*model_));
    pairs_ = selfCollisionPairs(*model_, *spheres_);
  }
  bool has(const char* a, const char* b) const {
    int la = *model_->findLink(a);
    int lb = *model_->findLink(b);
    if (la > lb) std::swap(la, lb);
    return std::find(pairs_.begin(), pairs_.end(), std::make_pair(la, lb)) != pairs_.end();
  }
  static inline std::shared_ptr<const RobotModel> model_;
  static inline std::unique_ptr<RobotSpheres> spheres_;
  static inline std::vector<std::pair<int, int>> pairs_;
};

TEST_F(SelfCollisionPairs, ExcludesAdjacentAndRigidlyAttachedLinks) {
  EXPECT_FALSE(has("robot1_link_1", "robot1_link_2"));      // one joint between them
  EXPECT_FALSE(has("robot1_link_6", "robot1_gripper"));     // rigid through tool0
  EXPECT_FALSE(has("robot1_xy_cart", "robot1_base_link"));  // only EA_Z between them
  EXPECT_FALSE(has("robot2_base", "robot2_link_1"));
}

TEST_F(SelfCollisionPairs, BridgesMeetOnlyEachOther) {
  EXPECT_TRUE(has("bridge1", "bridge2"));
  EXPECT_FALSE(has("bridge1", "robot2_link_4"));
  EXPECT_FALSE(has("bridge1", "robot1_base"));
}

TEST_F(SelfCollisionPairs, KeepsEveryCrossArmPairAndReachableArmPairs) {
  for (const char* a : {"robot1_link_2", "robot1_link_4", "robot1_gripper", "robot1_xy_cart"}) {
    for (const char* b : {"robot2_link_2", "robot2_link_4", "robot2_nailgun", "robot2_base"}) {
      EXPECT_TRUE(has(a, b)) << a << " " << b;
    }
  }
  EXPECT_TRUE(has("robot1_link_1", "robot1_link_4"));  // the forearm can fold onto the column
  for (const auto& [a, b] : pairs_) EXPECT_LT(a, b);
  EXPECT_TRUE(std::is_sorted(pairs_.begin(), pairs_.end()));
}

TEST_F(SelfCollisionPairs, AnSrdfDisablesPairsOfOneGroupButNotAcrossGroups) {
  // bar_lab with an SRDF that disables a pair of robot1's (forearm on the column) and a pair
  // across the arms: the first goes, the second stays (two arms can be commanded into each
  // other whatever a sampling said).
  UrdfOptions options;
  options.srdf =
      "<robot name='bar_lab'>"
      "<disable_collisions link1='robot1_link_1' link2='robot1_link_4' reason='Never'/>"
      "<disable_collisions link1='robot1_gripper' link2='robot2_nailgun' reason='Never'/>"
      "</robot>";
  const auto model = loadRobotModelFile(builtinRobotsDir() / "bar_lab" / "bar_lab.urdf", options);
  ASSERT_EQ(model->disabledCollisions().size(), 2u);
  const auto pairs = selfCollisionPairs(*model, *spheres_);
  auto in = [&](const std::vector<std::pair<int, int>>& list, const char* a, const char* b) {
    const std::pair<int, int> p{*model->findLink(a), *model->findLink(b)};
    return std::find(list.begin(), list.end(), p) != list.end();
  };
  ASSERT_TRUE(in(pairs_, "robot1_link_1", "robot1_link_4"));
  EXPECT_FALSE(in(pairs, "robot1_link_1", "robot1_link_4"));
  EXPECT_TRUE(in(pairs, "robot1_gripper", "robot2_nailgun"));
  EXPECT_EQ(pairs.size() + 1, pairs_.size());
}

TEST_F(SelfCollisionPairs, AreDeterministic) {
  EXPECT_EQ(selfCollisionPairs(*model_, *spheres_), pairs_);
}

}  // namespace
}  // namespace cast::robot
