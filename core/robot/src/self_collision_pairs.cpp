#include "cast/robot/self_collision_pairs.hpp"

#include "cast/robot/kinematics.hpp"

#include <algorithm>
#include <map>
#include <random>
#include <set>

namespace cast::robot {
namespace {

// Number of actuated joints on the tree path between links a and b.
int actuatedJointsBetween(const RobotModel& model, int a, int b) {
  auto ancestors = [&](int link) {
    std::vector<int> path{link};
    while (model.links()[link].parent_joint >= 0) {
      link = model.joints()[model.links()[link].parent_joint].parent_link;
      path.push_back(link);
    }
    return path;
  };
  const std::vector<int> pa = ancestors(a);
  const std::vector<int> pb = ancestors(b);
  int common = -1;
  for (int link : pa) {
    if (std::find(pb.begin(), pb.end(), link) != pb.end()) {
      common = link;
      break;
    }
  }
  int count = 0;
  for (const std::vector<int>* path : {&pa, &pb}) {
    for (int link : *path) {
      if (link == common) break;
      count += model.joints()[model.links()[link].parent_joint].actuated() ? 1 : 0;
    }
  }
  return count;
}

// The group owning a link: the group containing any of its supporting joints (-1 if none).
int groupOf(const RobotModel& model, int link) {
  const auto support = model.supportingJoints(link);
  for (std::size_t g = 0; g < model.groups().size(); ++g) {
    for (int q : model.groups()[g].q_indices) {
      if (std::find(support.begin(), support.end(), q) != support.end()) {
        return static_cast<int>(g);
      }
    }
  }
  return -1;
}

}  // namespace

std::vector<std::pair<int, int>> selfCollisionPairs(const RobotModel& model,
                                                    const RobotSpheres& spheres,
                                                    const PairOptions& options) {
  std::map<int, std::vector<geometry::Sphere>> by_link;
  for (const LinkSphere& s : spheres.spheres()) by_link[s.link].push_back(s.sphere);

  // The SRDF's disabled pairs: honoured within a group, or where it says the links are
  // adjacent; across groups kept (its samples moved one arm at a time, or not our cell's arms).
  std::set<std::pair<int, int>> disabled;
  for (const DisabledCollision& d : model.disabledCollisions()) {
    const int ga = groupOf(model, d.a);
    if (d.reason == "Adjacent" || (ga >= 0 && ga == groupOf(model, d.b))) {
      disabled.emplace(d.a, d.b);
    }
  }

  std::vector<std::pair<int, int>> candidates;
  for (auto a = by_link.begin(); a != by_link.end(); ++a) {
    for (auto b = std::next(a); b != by_link.end(); ++b) {
      const Link& la = model.links()[a->first];
      const Link& lb = model.links()[b->first];
      auto allows = [](const Link& l, int other) {
        return l.only_meets.empty() ||
               std::find(l.only_meets.begin(), l.only_meets.end(), other) != l.only_meets.end();
      };
      if (!allows(la, b->first) || !allows(lb, a->first)) continue;
      if (actuatedJointsBetween(model, a->first, b->first) <= 1) continue;
      if (disabled.count({a->first, b->first}) != 0) continue;
      candidates.emplace_back(a->first, b->first);
    }
  }

  KinematicsWorkspace ws(model);
  auto within = [&](int a, int b, double margin) {
    for (const geometry::Sphere& sa : by_link[a]) {
      const Eigen::Vector3d ca = ws.X_WL(a) * sa.center;
      for (const geometry::Sphere& sb : by_link[b]) {
        if ((ca - ws.X_WL(b) * sb.center).norm() < sa.radius + sb.radius + margin) return true;
      }
    }
    return false;
  };

  // Default configuration: pairs of one group touching there are touching by design.
  forwardKinematics(model, ws, Eigen::VectorXd::Zero(model.dof()));
  std::vector<bool> by_design(candidates.size(), false);
  for (std::size_t p = 0; p < candidates.size(); ++p) {
    const auto [a, b] = candidates[p];
    const int ga = groupOf(model, a);
    by_design[p] = ga >= 0 && ga == groupOf(model, b) && within(a, b, options.default_margin);
  }

  // Sample configurations: count collisions per candidate pair.
  std::vector<int> hits(candidates.size(), 0);
  std::mt19937 rng(options.seed);
  for (int n = 0; n < options.samples; ++n) {
    Eigen::VectorXd q(model.dof());
    for (int i = 0; i < model.dof(); ++i) {
      const JointLimits& limits = model.actuatedJoint(i).limits;
      q[i] = std::uniform_real_distribution<double>(limits.lower, limits.upper)(rng);
    }
    forwardKinematics(model, ws, q);
    for (std::size_t p = 0; p < candidates.size(); ++p) {
      if (by_design[p]) continue;
      hits[p] += within(candidates[p].first, candidates[p].second, 0.0) ? 1 : 0;
    }
  }

  std::vector<std::pair<int, int>> pairs;
  for (std::size_t p = 0; p < candidates.size(); ++p) {
    if (by_design[p]) continue;
    const auto [a, b] = candidates[p];
    const double fraction = static_cast<double>(hits[p]) / std::max(options.samples, 1);
    if (fraction >= options.always_fraction) continue;
    const int ga = groupOf(model, a);
    if (hits[p] == 0 && ga >= 0 && ga == groupOf(model, b)) continue;
    pairs.push_back(candidates[p]);
  }
  return pairs;
}

}  // namespace cast::robot
