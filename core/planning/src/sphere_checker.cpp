#include "cast/planning/sphere_checker.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <sstream>

namespace cast::planning {

SphereChecker::SphereChecker(const costs::RobotCollisionModel& robot,
                             const geometry::DistanceField& field)
    : robot_(robot),
      field_(field),
      field_bound_(field.interpolationBound()),
      ws_(robot.robot()),
      centre_W_(robot.spheres().spheres().size(), Eigen::Vector3d::Zero()),
      centre_epoch_(robot.spheres().spheres().size(), 0),
      bound_W_(robot.robot().links().size(), Eigen::Vector3d::Zero()),
      link_rate_(robot.obstacleLinks().size(), 0.0),
      pair_rate_(robot.pairs().size(), 0.0) {
  for (const robot::LinkSphere& s : robot.spheres().spheres()) {  // grouped by link
    if (sphere_links_.empty() || sphere_links_.back() != s.link) sphere_links_.push_back(s.link);
  }
  const robot::RobotModel& model = robot.robot();
  chain_.resize(model.links().size());
  for (std::size_t l = 0; l < chain_.size(); ++l) {
    const auto terms = robot.motionBounds().terms(static_cast<int>(l));
    for (const robot::RobotModel::Motion& motion : model.supportingMotions(static_cast<int>(l))) {
      const auto term = std::find_if(terms.begin(), terms.end(),
                                     [&](const auto& t) { return t.slot == motion.slot; });
      chain_[l].push_back(
          {motion.q, motion.slot, std::abs(motion.scale), ws_.prismatic(motion.slot), term->reach});
    }
  }
  // A link's group: the first whose joints include every joint under the link (-1: none).
  const auto groups = model.groups();
  auto groupOf = [&](int link) {
    for (std::size_t g = 0; g < groups.size(); ++g) {
      const auto& joints = groups[g].q_indices;
      const auto support = model.supportingJoints(link);
      if (!support.empty() && std::all_of(support.begin(), support.end(), [&](int q) {
            return std::find(joints.begin(), joints.end(), q) != joints.end();
          })) {
        return static_cast<int>(g);
      }
    }
    return -1;
  };
  group_links_.resize(groups.size());
  for (const int link : sphere_links_) {
    if (const int g = groupOf(link); g >= 0)
      group_links_[static_cast<std::size_t>(g)].push_back(link);
  }
  group_centre_.assign(groups.size(), Eigen::Vector3d::Zero());
  group_radius_.assign(groups.size(), 0.0);
  for (std::size_t i = 0; i < robot.pairs().size(); ++i) {
    const auto& pair = robot.pairs()[i];
    const int ga = groupOf(pair.link_a), gb = groupOf(pair.link_b);
    if (ga < 0 || gb < 0 || ga == gb) {
      group_pairs_.push_back(i);
      continue;
    }
    auto run = std::find_if(pair_runs_.begin(), pair_runs_.end(), [&](const PairRun& r) {
      return r.link == pair.link_a && r.group == gb;
    });
    if (run == pair_runs_.end()) run = pair_runs_.insert(pair_runs_.end(), {pair.link_a, gb, {}});
    run->pairs.push_back(i);
  }
  for (const auto& pair : robot.pairs()) {
    pair_reach_.push_back(robot.boundRadius(pair.link_a) + robot.boundRadius(pair.link_b));
    const auto& a = chain_[static_cast<std::size_t>(pair.link_a)];
    const auto& b = chain_[static_cast<std::size_t>(pair.link_b)];
    std::size_t shared = 0;
    while (shared < a.size() && shared < b.size() && a[shared].slot == b[shared].slot) ++shared;
    pair_shared_.push_back(shared);
  }
}

void SphereChecker::localMotion(int link, std::size_t shared, const Eigen::VectorXd& delta,
                                double* A, double* B) const {
  const auto& chain = chain_[static_cast<std::size_t>(link)];
  const Eigen::Vector3d& centre = boundCentre(link);
  const double radius = robot_.boundRadius(link);
  double later = 0.0;  // the worst-case motion per unit s of the joints after this one
  for (std::size_t i = chain.size(); i-- > shared;) {
    const ChainJoint& joint = chain[i];
    const double rate = joint.scale * std::abs(delta[joint.q]);
    if (joint.prismatic) {
      *A += rate;
    } else {
      const double rho =
          ws_.axis_W(joint.slot).cross(centre - ws_.origin_W(joint.slot)).norm() + radius;
      *A += rate * rho;
      *B += rate * later;
    }
    later += rate * joint.reach;
  }
}

void SphereChecker::kinematics(const Eigen::VectorXd& q) {
  robot::forwardKinematics(robot_.robot(), ws_, q);
  for (const int link : sphere_links_) {
    bound_W_[static_cast<std::size_t>(link)] = ws_.X_WL(link) * robot_.boundCenter(link);
  }
  if (++epoch_ == 0) {  // wrapped: no link may look computed
    std::fill(centre_epoch_.begin(), centre_epoch_.end(), 0u);
    epoch_ = 1;
  }
}

const Eigen::Vector3d& SphereChecker::centre(int sphere) {
  const auto k = static_cast<std::size_t>(sphere);
  if (centre_epoch_[k] != epoch_) {
    centre_epoch_[k] = epoch_;
    const auto& s = robot_.spheres().spheres()[k];
    centre_W_[k] = ws_.X_WL(s.link) * s.sphere.center;
  }
  return centre_W_[k];
}

const Eigen::Vector3d& SphereChecker::boundCentre(int link) const {
  return bound_W_[static_cast<std::size_t>(link)];
}

double SphereChecker::fieldClearance(const Eigen::Vector3d& p_W) const {
  return field_.distance(p_W) - field_bound_;
}

double SphereChecker::sphereClearance(const costs::RobotCollisionModel::LinkSpheres& link,
                                      int* deepest) {
  double least = std::numeric_limits<double>::infinity();
  for (int k = link.first; k < link.first + link.count; ++k) {
    const double c = fieldClearance(centre(k)) - robot_.radius(k);
    if (c < least) {
      least = c;
      *deepest = k;
    }
  }
  return least;
}

double SphereChecker::pairGap(const costs::RobotCollisionModel::LinkPair& pair, double cap,
                              double stop_below) {
  // Each sphere first against the other link's bounding sphere, in its own link's frame (no
  // transform): a lower bound of its gaps. Only spheres that can come below the least gap so far
  // (at first the cap) take part in the sphere pairs.
  const auto spheres = robot_.spheres().spheres();
  const Eigen::Isometry3d& X_WA = ws_.X_WL(pair.link_a);
  const Eigen::Isometry3d& X_WB = ws_.X_WL(pair.link_b);
  const Eigen::Vector3d bound_b_A =
      X_WA.linear().transpose() * (boundCentre(pair.link_b) - X_WA.translation());
  const Eigen::Vector3d bound_a_B =
      X_WB.linear().transpose() * (boundCentre(pair.link_a) - X_WB.translation());
  const double radius_a = robot_.boundRadius(pair.link_a);
  const double radius_b = robot_.boundRadius(pair.link_b);
  near_b_.clear();
  for (int t = pair.first_b; t < pair.first_b + pair.count_b; ++t) {
    const auto& sphere = spheres[static_cast<std::size_t>(t)].sphere;
    const double lower = (sphere.center - bound_a_B).norm() - sphere.radius - radius_a;
    if (lower < cap) near_b_.push_back({t, lower});
  }
  double least = cap;
  for (int s = pair.first_a; s < pair.first_a + pair.count_a && least >= stop_below; ++s) {
    const auto& sphere = spheres[static_cast<std::size_t>(s)].sphere;
    if ((sphere.center - bound_b_A).norm() - sphere.radius - radius_b >= least) continue;
    const Eigen::Vector3d& cs = centre(s);
    for (const auto& [t, lower] : near_b_) {
      if (lower >= least) continue;
      least = std::min(least, (cs - centre(t)).norm() - sphere.radius - robot_.radius(t));
    }
  }
  return least;
}

void SphereChecker::noteBlock(int link, int other, double depth, const Eigen::Vector3d& where) {
  auto it = std::find_if(blocks_.begin(), blocks_.end(),
                         [&](const Block& b) { return b.link == link && b.other == other; });
  if (it == blocks_.end()) {
    blocks_.push_back({link, other});
    it = blocks_.end() - 1;
  }
  ++it->count;
  if (depth > it->depth || it->count == 1) {
    it->depth = depth;
    it->where = where;
  }
}

bool SphereChecker::valid(const Eigen::VectorXd& q) {
  ++state_checks_;
  kinematics(q);
  for (const auto& link : robot_.obstacleLinks()) {
    if (fieldClearance(boundCentre(link.link)) >= robot_.boundRadius(link.link)) continue;
    int deepest = -1;
    const double c = sphereClearance(link, &deepest);
    if (c < 0.0) {
      noteBlock(link.link, -1, -c, centre(deepest));
      return false;
    }
  }
  // The groups' bounding spheres, around the mean of their links' bounding centres.
  for (std::size_t g = 0; g < group_links_.size(); ++g) {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const int link : group_links_[g]) centre += boundCentre(link);
    if (!group_links_[g].empty()) centre /= static_cast<double>(group_links_[g].size());
    double radius = 0.0;
    for (const int link : group_links_[g]) {
      radius = std::max(radius, (boundCentre(link) - centre).norm() + robot_.boundRadius(link));
    }
    group_centre_[g] = centre;
    group_radius_[g] = radius;
  }
  auto pairValid = [&](std::size_t i) {
    const auto& pair = robot_.pairs()[i];
    const double reach = pair_reach_[i];
    if ((boundCentre(pair.link_a) - boundCentre(pair.link_b)).squaredNorm() >= reach * reach) {
      return true;
    }
    const double gap = pairGap(pair, 0.0, 0.0);
    if (gap < 0.0) noteBlock(pair.link_a, pair.link_b, -gap, Eigen::Vector3d::Zero());
    return gap >= 0.0;
  };
  for (const PairRun& run : pair_runs_) {
    const auto g = static_cast<std::size_t>(run.group);
    const double reach = robot_.boundRadius(run.link) + group_radius_[g];
    if ((boundCentre(run.link) - group_centre_[g]).squaredNorm() >= reach * reach) continue;
    for (const std::size_t i : run.pairs) {
      if (!pairValid(i)) return false;
    }
  }
  for (const std::size_t i : group_pairs_) {
    if (!pairValid(i)) return false;
  }
  return true;
}

namespace {

// The largest h >= 0 with A h + B h^2 / 2 <= c (A, B, c >= 0).
double advance(double c, double A, double B) {
  const double root = A + std::sqrt(A * A + 2.0 * B * c);
  return root > 0.0 ? 2.0 * c / root : std::numeric_limits<double>::infinity();
}

}  // namespace

bool SphereChecker::motionValid(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                                double* last_valid) {
  const Eigen::VectorXd delta = b - a;
  const robot::MotionBounds& bounds = robot_.motionBounds();
  const auto& links = robot_.obstacleLinks();
  const auto& pairs = robot_.pairs();
  for (std::size_t i = 0; i < links.size(); ++i) link_rate_[i] = bounds.link(links[i].link, delta);
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    pair_rate_[i] = bounds.pair(pairs[i].link_a, pairs[i].link_b, delta);
  }
  // A clearance c with motion rate m leaves the segment free for c / m; a clearance too small
  // to advance by (or negative) fails the motion, except for bodies that do not move.
  auto blocked = [](double c, double rate) {
    return rate > 0.0 ? c < kMotionClearance_m : c < 0.0;
  };
  double s = 0.0;
  for (int checks = 0; checks < kMaxMotionChecks; ++checks) {
    ++state_checks_;
    kinematics(a + s * delta);
    double step = 1.0 - s;  // shrinks to what every clearance allows
    bool free = true;
    for (std::size_t i = 0; i < links.size() && free; ++i) {
      const int link = links[i].link;
      const double rate = link_rate_[i];
      const double coarse = fieldClearance(boundCentre(link)) - robot_.boundRadius(link);
      if (coarse >= step * rate && coarse >= 0.0) continue;
      int deepest = -1;
      const double c = sphereClearance(links[i], &deepest);
      if (blocked(c, rate)) {
        noteBlock(link, -1, std::max(-c, 0.0), centre(deepest));
        free = false;
      } else if (rate > 0.0) {
        double A = 0.0, B = 0.0;
        localMotion(link, 0, delta, &A, &B);
        step = std::min(step, std::max(c / rate, advance(c, A, B)));
      }
    }
    for (std::size_t i = 0; i < pairs.size() && free; ++i) {
      const auto& pair = pairs[i];
      const double rate = pair_rate_[i];
      const double coarse = (boundCentre(pair.link_a) - boundCentre(pair.link_b)).norm() -
                            robot_.boundRadius(pair.link_a) - robot_.boundRadius(pair.link_b);
      if (coarse >= step * rate && coarse >= 0.0) continue;
      // Gaps at or above what this step needs do not shorten it.
      const double gap = pairGap(pair, std::max(step * rate, kMotionClearance_m),
                                 rate > 0.0 ? kMotionClearance_m : 0.0);
      if (blocked(gap, rate)) {
        noteBlock(pair.link_a, pair.link_b, std::max(-gap, 0.0), Eigen::Vector3d::Zero());
        free = false;
      } else if (rate > 0.0) {
        double A = 0.0, B = 0.0;
        localMotion(pair.link_a, pair_shared_[i], delta, &A, &B);
        localMotion(pair.link_b, pair_shared_[i], delta, &A, &B);
        step = std::min(step, std::max(gap / rate, advance(gap, A, B)));
      }
    }
    if (!free) {
      if (last_valid != nullptr) *last_valid = s;
      return false;
    }
    s += step;
    if (s >= 1.0) return true;
  }
  if (last_valid != nullptr) *last_valid = s;
  return false;
}

std::string SphereChecker::conflict(const Eigen::VectorXd& q) {
  kinematics(q);
  const auto links = robot_.robot().links();
  double deepest = 0.0;
  std::string text;
  for (const auto& link : robot_.obstacleLinks()) {
    int k = -1;
    const double depth = -sphereClearance(link, &k);
    if (depth > deepest) {
      deepest = depth;
      std::ostringstream out;
      out << links[link.link].name << " reaches " << depth << " m into the scene";
      bool inside = false;
      const std::string near = field_.nearestObject(centre(k), &inside);
      if (!near.empty()) out << (inside ? " (inside '" : " (near '") << near << "')";
      text = out.str();
    }
  }
  for (const auto& pair : robot_.pairs()) {
    const double depth = -pairGap(pair, 0.0, -std::numeric_limits<double>::infinity());
    if (depth > deepest) {
      deepest = depth;
      std::ostringstream out;
      out << links[pair.link_a].name << " overlaps " << links[pair.link_b].name << " by " << depth
          << " m";
      text = out.str();
    }
  }
  return text;
}

std::string SphereChecker::blockingSummary() const {
  if (blocks_.empty()) return "";
  const Block& most =
      *std::max_element(blocks_.begin(), blocks_.end(),
                        [](const Block& x, const Block& y) { return x.count < y.count; });
  const auto links = robot_.robot().links();
  std::ostringstream out;
  out << links[most.link].name << " and ";
  if (most.other < 0) {
    bool inside = false;
    const std::string near = field_.nearestObject(most.where, &inside);
    out << "the scene";
    if (!near.empty()) out << (inside ? " inside '" : " near '") << near << "'";
  } else {
    out << links[most.other].name;
  }
  out << ": " << most.count << (most.count == 1 ? " time, " : " times, ") << most.depth
      << " m deep";
  return out.str();
}

bool sphereStateValid(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field,
                      const Eigen::VectorXd& q) {
  return SphereChecker(robot, field).valid(q);
}

std::string sphereConflict(const costs::RobotCollisionModel& robot,
                           const geometry::DistanceField& field, const Eigen::VectorXd& q) {
  return SphereChecker(robot, field).conflict(q);
}

}  // namespace cast::planning
