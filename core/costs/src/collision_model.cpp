#include "cast/costs/collision_model.hpp"

#include <stdexcept>
#include <string>

namespace cast::costs {
namespace {

std::vector<robot::LinkPoint> centres(const robot::RobotSpheres& spheres) {
  std::vector<robot::LinkPoint> points;
  for (const robot::LinkSphere& s : spheres.spheres()) points.push_back({s.link, s.sphere.center});
  return points;
}

}  // namespace

RobotCollisionModel::RobotCollisionModel(std::shared_ptr<const robot::RobotModel> robot,
                                         robot::RobotSpheres spheres,
                                         std::vector<std::pair<int, int>> pairs,
                                         std::vector<bool> moving_links)
    : robot_(std::move(robot)), spheres_(std::move(spheres)), points_(*robot_, centres(spheres_)) {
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
    if (robot_->links()[link].only_meets.empty() && moving_links[link]) {
      obstacle_spheres_.push_back(static_cast<int>(k));
    }
  }
  // Bounding spheres: centred on the mean of the sphere centres.
  bound_center_.assign(link_count, Eigen::Vector3d::Zero());
  bound_radius_.assign(link_count, 0.0);
  for (std::size_t l = 0; l < link_count; ++l) {
    if (count[l] == 0) continue;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int k = first[l]; k < first[l] + count[l]; ++k) c += all[k].sphere.center;
    c /= count[l];
    double r = 0.0;
    for (int k = first[l]; k < first[l] + count[l]; ++k) {
      r = std::max(r, (all[k].sphere.center - c).norm() + all[k].sphere.radius);
    }
    bound_center_[l] = c;
    bound_radius_[l] = r;
  }
  for (const auto& [a, b] : pairs) {
    if (count[a] == 0 || count[b] == 0) {
      throw std::invalid_argument("RobotCollisionModel: link pair (" + robot_->links()[a].name +
                                  ", " + robot_->links()[b].name + ") has a link without spheres");
    }
    if (moving_links[a] || moving_links[b]) {
      pairs_.push_back({a, b, first[a], count[a], first[b], count[b]});
    }
  }
}

KinematicsPool::KinematicsPool(std::shared_ptr<const RobotCollisionModel> model, int threads)
    : model_(std::move(model)) {
  for (int t = 0; t < std::max(threads, 1); ++t) {
    slots_.push_back({robot::KinematicsWorkspace(model_->robot()),
                      robot::PointKinematics(model_->points()), Eigen::VectorXd(), false});
  }
}

const KinematicsPool::Slot& KinematicsPool::at(int thread, const Eigen::VectorXd& q) {
  if (thread < 0 || thread >= threads()) {
    throw std::out_of_range("KinematicsPool: thread " + std::to_string(thread) + " of " +
                            std::to_string(threads()));
  }
  Slot& slot = slots_[static_cast<std::size_t>(thread)];
  if (!slot.valid || slot.q.size() != q.size() || slot.q != q) {
    robot::forwardKinematics(model_->robot(), slot.ws, q);
    robot::computePointKinematics(model_->robot(), slot.ws, model_->points(), slot.points);
    slot.q = q;
    slot.valid = true;
  }
  return slot;
}

}  // namespace cast::costs
