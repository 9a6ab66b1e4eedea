#pragma once
// What the collision costs need to know of a robot, built once per plan and shared read-only:
// the robot, its spheres (including spheres of carried objects) as one PointSet, which spheres
// face obstacles, the self-collision link pairs with their sphere ranges, and a bounding sphere
// per link for the broad phase. Per-thread working memory lives in a CostWorkspace.

#include "cast/cable/cable_models.hpp"
#include "cast/graph/factor.hpp"
#include "cast/robot/kinematics.hpp"
#include "cast/robot/motion_bounds.hpp"
#include "cast/robot/robot_model.hpp"
#include "cast/robot/robot_spheres.hpp"

#include <Eigen/Core>

#include <functional>
#include <memory>
#include <utility>
#include <vector>

namespace cast::costs {

class CableScratch;  // cable_cost.hpp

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
  /// Spheres on moving links that can meet obstacles (Link::meetsScene()).
  const std::vector<int>& obstacleSpheres() const { return obstacle_spheres_; }
  /// obstacleSpheres() by link: spheres [first, first + count) are link's.
  struct LinkSpheres {
    int link, first, count;
  };
  const std::vector<LinkSpheres>& obstacleLinks() const { return obstacle_links_; }
  /// Every sphere of `link` (moving or not): [first, first + count), count 0 for none.
  const LinkSpheres& linkSpheres(int link) const {
    return link_spheres_[static_cast<std::size_t>(link)];
  }
  /// Whether `link` moves in this model's motion (the constructor's moving_links).
  bool moving(int link) const { return moving_[static_cast<std::size_t>(link)]; }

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
  std::vector<LinkSpheres> link_spheres_;  // per link
  std::vector<bool> moving_;               // per link
  std::vector<LinkPair> pairs_;
  std::vector<Eigen::Vector3d> bound_center_;
  std::vector<double> bound_radius_;
  robot::MotionBounds motion_bounds_;
};

/// Per-thread working memory of the cost factors (a graph::Workspace: a solver makes one per
/// thread with FactorGraph::setWorkspaceFactory(workspaceFactory(model)) and hands it in through
/// EvalContext): FK and all sphere centres, with their Jacobians when asked, kept for the last
/// configuration evaluated (obstacle and self-collision costs at the same configuration share one
/// evaluation; an error-only evaluation computes no Jacobians), and buffers for the
/// interpolated factors. One thread uses it at a time.
class CostWorkspace final : public graph::Workspace {
 public:
  /// With `cables` (the cable cost's models), the cable cost's scratch is made here, sized and
  /// warmed up: its evaluations allocate nothing.
  explicit CostWorkspace(std::shared_ptr<const RobotCollisionModel> model,
                         std::shared_ptr<const cable::CableModels> cables = nullptr);
  ~CostWorkspace() override;
  CostWorkspace(const CostWorkspace&) = delete;
  CostWorkspace& operator=(const CostWorkspace&) = delete;

  struct Kinematics {
    robot::KinematicsWorkspace ws;
    robot::PointKinematics points;
  };
  /// The kinematics of `model` at q, with the sphere centres' Jacobians if `jacobians`.
  /// @throws std::logic_error for a model other than the workspace's.
  const Kinematics& at(const RobotCollisionModel& model, const Eigen::Ref<const Eigen::VectorXd>& q,
                       bool jacobians);
  /// Scratch of dof() entries for a configuration and for zero-region weights.
  Eigen::VectorXd& configuration() { return configuration_; }
  Eigen::VectorXd& weights() { return weights_; }
  /// The cable cost's scratch for `cables` (made on first use when the workspace was made for
  /// other cables or none: that use allocates).
  CableScratch& cable(const std::shared_ptr<const cable::CableModels>& cables);

  /// `workspace` as a CostWorkspace for `model`, or `local` (made for `model` on first use) when
  /// the evaluation has none (a factor evaluated on its own, in a test or a report).
  /// @throws std::logic_error for a workspace of another kind.
  static CostWorkspace& of(graph::Workspace* workspace,
                           const std::shared_ptr<const RobotCollisionModel>& model,
                           std::unique_ptr<CostWorkspace>& local);

 private:
  std::shared_ptr<const RobotCollisionModel> model_;
  Kinematics kinematics_;
  Eigen::VectorXd q_;  // where kinematics_ was computed
  bool valid_ = false;
  bool jacobians_ = false;  // kinematics_.points.J_WQ_compact holds the Jacobians at q_
  Eigen::VectorXd configuration_;
  Eigen::VectorXd weights_;
  std::unique_ptr<CableScratch> cable_;
};

/// The factory a graph of cost factors of `model` (and of a CableCost of `cables`, when given)
/// makes its workspaces with.
std::function<std::unique_ptr<graph::Workspace>()> workspaceFactory(
    std::shared_ptr<const RobotCollisionModel> model,
    std::shared_ptr<const cable::CableModels> cables = nullptr);

}  // namespace cast::costs
