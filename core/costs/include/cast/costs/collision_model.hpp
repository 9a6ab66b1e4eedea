#pragma once
// What the collision costs need to know of a robot, built once per plan and shared read-only:
// the robot, its spheres (including spheres of carried objects) as one PointSet, which spheres
// face obstacles, the self-collision link pairs with their sphere ranges, and a bounding sphere
// per link for the broad phase. Per-thread working memory lives in a KinematicsPool.

#include "cast/robot/kinematics.hpp"
#include "cast/robot/motion_bounds.hpp"
#include "cast/robot/robot_model.hpp"
#include "cast/robot/robot_spheres.hpp"

#include <Eigen/Core>

#include <memory>
#include <utility>
#include <vector>

namespace cast::costs {

class RobotCollisionModel {
 public:
  /// `pairs` are link index pairs (robot::selfCollisionPairs). `moving_links` (by link index;
  /// empty: every link) restricts the model to one motion: links that stay where they are have no
  /// obstacle spheres (their distances to the static scene cannot change) and pairs of two such
  /// links are dropped. @throws std::invalid_argument if a pair names a link without spheres or
  /// `moving_links` has the wrong size.
  RobotCollisionModel(std::shared_ptr<const robot::RobotModel> robot, robot::RobotSpheres spheres,
                      std::vector<std::pair<int, int>> pairs, std::vector<bool> moving_links = {});

  const robot::RobotModel& robot() const { return *robot_; }
  const std::shared_ptr<const robot::RobotModel>& robotPtr() const { return robot_; }
  const robot::RobotSpheres& spheres() const { return spheres_; }
  /// Sphere centres as points on links; index k = spheres().spheres()[k].
  const robot::PointSet& points() const { return points_; }
  double radius(int k) const {
    return spheres_.spheres()[static_cast<std::size_t>(k)].sphere.radius;
  }
  /// Spheres on moving links that can meet obstacles (Link::only_meets empty).
  const std::vector<int>& obstacleSpheres() const { return obstacle_spheres_; }
  /// obstacleSpheres() by link: spheres [first, first + count) are link's.
  struct LinkSpheres {
    int link, first, count;
  };
  const std::vector<LinkSpheres>& obstacleLinks() const { return obstacle_links_; }

  struct LinkPair {
    int link_a, link_b;
    int first_a, count_a;  ///< spheres [first_a, first_a + count_a) are on link_a
    int first_b, count_b;
  };
  const std::vector<LinkPair>& pairs() const { return pairs_; }

  /// Bounding sphere of a link's spheres, centre in the link frame (radius 0 if none).
  const Eigen::Vector3d& boundCenter(int link) const { return bound_center_[link]; }
  double boundRadius(int link) const { return bound_radius_[link]; }
  /// How far the sphere centres and the links' bounding-sphere centres can move along a straight
  /// joint motion (each link's extent: the farthest of those centres from its origin).
  const robot::MotionBounds& motionBounds() const { return motion_bounds_; }

 private:
  std::shared_ptr<const robot::RobotModel> robot_;
  robot::RobotSpheres spheres_;
  robot::PointSet points_;
  std::vector<int> obstacle_spheres_;
  std::vector<LinkSpheres> obstacle_links_;
  std::vector<LinkPair> pairs_;
  std::vector<Eigen::Vector3d> bound_center_;
  std::vector<double> bound_radius_;
  robot::MotionBounds motion_bounds_;
};

/// Per-thread kinematics for the costs: FK and all sphere centres, with their Jacobians when
/// asked, cached for the last configuration each thread evaluated (obstacle and self-collision
/// costs at the same configuration share one evaluation; an error-only evaluation computes no
/// Jacobians).
class KinematicsPool {
 public:
  KinematicsPool(std::shared_ptr<const RobotCollisionModel> model, int threads);

  struct Slot {
    robot::KinematicsWorkspace ws;
    robot::PointKinematics points;
    Eigen::VectorXd q;
    bool valid = false;
    bool jacobians = false;  // points.J_WQ_compact holds the Jacobians at q
  };

  /// The thread's slot evaluated at q, with the sphere centres' Jacobians if `jacobians`. A pool
  /// serves one optimization at a time: every factor sharing it must be evaluated with distinct
  /// thread indices at any moment. @throws std::out_of_range unless 0 <= thread < threads().
  const Slot& at(int thread, const Eigen::VectorXd& q, bool jacobians);
  int threads() const { return static_cast<int>(slots_.size()); }

 private:
  std::shared_ptr<const RobotCollisionModel> model_;
  std::vector<Slot> slots_;
};

}  // namespace cast::costs
