#include "cast/costs/collision_model.hpp"

#include "cast/costs/cable_cost.hpp"

#include <algorithm>
#include <span>
#include <stdexcept>
#include <string>
#include <tuple>

namespace cast::costs {
namespace {

std::vector<robot::LinkPoint> centres(const robot::RobotSpheres& spheres) {
  std::vector<robot::LinkPoint> points;
  for (const robot::LinkSphere& s : spheres.spheres()) points.push_back({s.link, s.sphere.center});
  return points;
}

// Per link: the bounding sphere of its spheres, centred on the mean of their centres.
std::pair<std::vector<Eigen::Vector3d>, std::vector<double>> boundingSpheres(
    std::size_t link_count, std::span<const robot::LinkSphere> spheres) {
  std::vector<Eigen::Vector3d> centre(link_count, Eigen::Vector3d::Zero());
  std::vector<double> radius(link_count, 0.0);
  std::vector<int> count(link_count, 0);
  for (const robot::LinkSphere& s : spheres) {
    centre[static_cast<std::size_t>(s.link)] += s.sphere.center;
    ++count[static_cast<std::size_t>(s.link)];
  }
  for (std::size_t l = 0; l < link_count; ++l) {
    if (count[l] > 0) centre[l] /= count[l];
  }
  for (const robot::LinkSphere& s : spheres) {
    const auto l = static_cast<std::size_t>(s.link);
    radius[l] = std::max(radius[l], (s.sphere.center - centre[l]).norm() + s.sphere.radius);
  }
  return {std::move(centre), std::move(radius)};
}

// Per link: the farthest sphere centre or bounding-sphere centre from the link's origin.
std::vector<double> centreExtents(std::span<const robot::LinkSphere> spheres,
                                  const std::vector<Eigen::Vector3d>& bound_centre) {
  std::vector<double> extent(bound_centre.size(), 0.0);
  for (const robot::LinkSphere& s : spheres) {
    const auto l = static_cast<std::size_t>(s.link);
    extent[l] = std::max({extent[l], s.sphere.center.norm(), bound_centre[l].norm()});
  }
  return extent;
}

}  // namespace

RobotCollisionModel::RobotCollisionModel(std::shared_ptr<const robot::RobotModel> robot,
                                         robot::RobotSpheres spheres,
                                         std::vector<std::pair<int, int>> pairs,
                                         std::vector<bool> moving_links)
    : robot_(std::move(robot)),
      spheres_(std::move(spheres)),
      points_(*robot_, centres(spheres_)),
      motion_bounds_(
          *robot_,
          centreExtents(spheres_.spheres(),
                        boundingSpheres(robot_->links().size(), spheres_.spheres()).first)) {
  const std::size_t link_count = robot_->links().size();
  if (moving_links.empty()) moving_links.assign(link_count, true);
  if (moving_links.size() != link_count) {
    throw std::invalid_argument("RobotCollisionModel: moving_links needs one entry per link");
  }
  std::vector<int> first(link_count, -1);
  std::vector<int> count(link_count, 0);
  const auto all = spheres_.spheres();
  for (std::size_t k = 0; k < all.size(); ++k) {
    const int link = all[k].link;
    if (first[link] < 0) first[link] = static_cast<int>(k);
    ++count[link];
    if (robot_->links()[link].meetsScene() && moving_links[link]) {
      if (obstacle_links_.empty() || obstacle_links_.back().link != link) {
        obstacle_links_.push_back({link, static_cast<int>(k), 0});
      }
      ++obstacle_links_.back().count;
      obstacle_spheres_.push_back(static_cast<int>(k));
    }
  }
  std::tie(bound_center_, bound_radius_) = boundingSpheres(link_count, all);
  moving_ = std::move(moving_links);
  for (std::size_t link = 0; link < link_count; ++link) {
    link_spheres_.push_back({static_cast<int>(link), std::max(first[link], 0), count[link]});
  }
  for (const auto& [a, b] : pairs) {
    if (count[a] == 0 || count[b] == 0) {
      throw std::invalid_argument("RobotCollisionModel: link pair (" + robot_->links()[a].name +
                                  ", " + robot_->links()[b].name + ") has a link without spheres");
    }
    if (moving_[a] || moving_[b]) {
      pairs_.push_back({a, b, first[a], count[a], first[b], count[b]});
    }
  }
}

CostWorkspace::CostWorkspace(std::shared_ptr<const RobotCollisionModel> model,
                             std::shared_ptr<const cable::CableModels> cables)
    : model_(std::move(model)),
      kinematics_{robot::KinematicsWorkspace(model_->robot()),
                  robot::PointKinematics(model_->points())},
      configuration_(model_->robot().dof()),
      weights_(model_->robot().dof()) {
  if (cables) cable_ = std::make_unique<CableScratch>(model_->robot(), std::move(cables));
}

CostWorkspace::~CostWorkspace() = default;

CableScratch& CostWorkspace::cable(const std::shared_ptr<const cable::CableModels>& cables) {
  if (!cable_ || cable_->cables() != cables) {
    cable_ = std::make_unique<CableScratch>(model_->robot(), cables);
  }
  return *cable_;
}

const CostWorkspace::Kinematics& CostWorkspace::at(const RobotCollisionModel& model,
                                                   const Eigen::Ref<const Eigen::VectorXd>& q,
                                                   bool jacobians) {
  if (&model != model_.get()) {
    throw std::logic_error("CostWorkspace: made for another collision model");
  }
  const bool same = valid_ && q_.size() == q.size() && q_ == q;
  if (!same) robot::forwardKinematics(model_->robot(), kinematics_.ws, q);
  if (!same || (jacobians && !jacobians_)) {
    robot::computePointKinematics(model_->robot(), kinematics_.ws, model_->points(),
                                  kinematics_.points, jacobians);
    q_ = q;
    valid_ = true;
    jacobians_ = jacobians;
  }
  return kinematics_;
}

CostWorkspace& CostWorkspace::of(graph::Workspace* workspace,
                                 const std::shared_ptr<const RobotCollisionModel>& model,
                                 std::unique_ptr<CostWorkspace>& local) {
  if (workspace != nullptr) {
    auto* own = dynamic_cast<CostWorkspace*>(workspace);
    if (own == nullptr) throw std::logic_error("cost factors need a CostWorkspace");
    return *own;
  }
  if (!local) local = std::make_unique<CostWorkspace>(model);
  return *local;
}

std::function<std::unique_ptr<graph::Workspace>()> workspaceFactory(
    std::shared_ptr<const RobotCollisionModel> model,
    std::shared_ptr<const cable::CableModels> cables) {
  return [model = std::move(model),
          cables = std::move(cables)]() -> std::unique_ptr<graph::Workspace> {
    return std::make_unique<CostWorkspace>(model, cables);
  };
}

}  // namespace cast::costs
