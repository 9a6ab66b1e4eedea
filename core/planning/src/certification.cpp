#include "cast/planning/certification.hpp"

#include "cast/cable/cable_model.hpp"
#include "cast/robot/motion_bounds.hpp"
#include "cast/robot/robot_spheres.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <iterator>
#include <limits>
#include <queue>
#include <span>
#include <sstream>
#include <stdexcept>
#include <tuple>

namespace cast::planning {
namespace {

// What the floor is called in clearances and violations.
const std::string kFloorName = "floor";

// A rigid piece of the robot: a link's collision mesh or a carried object.
struct Body {
  int link = -1;
  const geometry::MeshBvh* mesh = nullptr;
  Eigen::Isometry3d X_LB = Eigen::Isometry3d::Identity();
  double extent = 0.0;  // farthest point from the link origin
  const std::string* name = nullptr;
  Eigen::Vector3d centre_L = Eigen::Vector3d::Zero();  // bounding sphere, in the link frame
  double radius = 0.0;
};

double extentAbout(const Eigen::AlignedBox3d& box, const Eigen::Isometry3d& X_LB) {
  double extent = 0.0;
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d c((corner & 1) ? box.max().x() : box.min().x(),
                            (corner & 2) ? box.max().y() : box.min().y(),
                            (corner & 4) ? box.max().z() : box.min().z());
    extent = std::max(extent, (X_LB * c).norm());
  }
  return extent;
}

bool allowed(const std::vector<std::string>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

// The exact distance of two placed bodies, or of a body and a scene obstacle (other null),
// bounded as meshDistance.
geometry::MeshDistanceResult bodyDistance(const Body& a, const Eigen::Isometry3d& X_WA,
                                          const Body* other, const Eigen::Isometry3d& X_WO,
                                          const geometry::MeshBvh* obstacle, double bound) {
  geometry::DistanceOptions bounded;
  bounded.distance_bound = bound;
  if (other != nullptr) return geometry::meshDistance(*a.mesh, X_WA, *other->mesh, X_WO, bounded);
  return geometry::meshDistance(*a.mesh, X_WA, *obstacle, Eigen::Isometry3d::Identity(), bounded);
}

// A body's signed height above the floor, with its lowest point and that point on the floor.
geometry::PlaneDistanceResult floorDistance(const Body& body, const Eigen::Isometry3d& X_WB) {
  return geometry::planeDistance(*body.mesh, X_WB, geometry::Plane::floor());
}

// Positions, velocities and accelerations at every sample (what the controller receives).
// How many samples (dense configurations) the limit check (densification) covers between two
// looks at the termination.
constexpr std::size_t kLimitChecksPerLook = 1024;
constexpr std::size_t kSamplesPerLook = 256;

bool stopRequested(const CertifyOptions& options, Certificate& out);

void checkLimits(const robot::RobotModel& model, const std::vector<TimedSample>& samples,
                 const CertifyOptions& options, Certificate& out) {
  const double slack = 1.0 + options.limit_tolerance;
  for (std::size_t k = 0; k < samples.size() && out.within_limits; ++k) {
    if (k % kLimitChecksPerLook == 0 && stopRequested(options, out)) return;
    const TimedSample& s = samples[k];
    for (int q = 0; q < model.dof() && out.within_limits; ++q) {
      const robot::Joint& joint = model.actuatedJoint(q);
      const bool outside = s.q[q] < joint.limits.lower - 1e-9 || s.q[q] > joint.limits.upper + 1e-9;
      if (!outside && std::abs(s.qd[q]) <= slack * joint.limits.velocity &&
          std::abs(s.qdd[q]) <= slack * joint.limits.acceleration) {
        continue;
      }
      std::ostringstream text;
      text << "t = " << s.t << " s: " << joint.name << ' ';
      if (outside) {
        text << "position " << s.q[q] << " is outside [" << joint.limits.lower << ", "
             << joint.limits.upper << "]";
      } else if (std::abs(s.qd[q]) > slack * joint.limits.velocity) {
        text << "velocity " << std::abs(s.qd[q]) << " exceeds the limit " << joint.limits.velocity;
      } else if (std::abs(s.qdd[q]) > slack * joint.limits.acceleration) {
        text << "acceleration " << std::abs(s.qdd[q]) << " exceeds the limit "
             << joint.limits.acceleration;
      } else {
        continue;
      }
      out.within_limits = false;
      if (out.violation.empty()) out.violation = text.str();
    }
  }
}

}  // namespace

MeshCertifier::MeshCertifier(std::shared_ptr<const robot::RobotModel> robot)
    : robot_(std::move(robot)) {
  const robot::RobotModel& model = *robot_;
  link_meshes_.resize(model.links().size());
  for (int link = 0; link < static_cast<int>(model.links().size()); ++link) {
    if (model.links()[link].collision_meshes.empty() || model.supportingJoints(link).empty()) {
      continue;
    }
    link_meshes_[link] = std::make_shared<const geometry::MeshBvh>(
        robot::linkCollisionMesh(model, link), model.links()[link].name);
  }
  // Links of one arm (every supporting joint in one group) more than one actuated joint apart.
  auto groupOf = [&](int link) -> const robot::Group* {
    for (const robot::Group& group : model.groups()) {
      bool inside = !model.supportingJoints(link).empty();
      for (int q : model.supportingJoints(link)) {
        if (std::find(group.q_indices.begin(), group.q_indices.end(), q) == group.q_indices.end()) {
          inside = false;
        }
      }
      if (inside) return &group;
    }
    return nullptr;
  };
  // Pairs whose meshes touch at the reference pose (joints at zero, clamped into the limits)
  // touch by design, like a Z column sliding through its cart up to the bridge: left out.
  robot::KinematicsWorkspace ws(model);
  robot::forwardKinematics(model, ws,
                           Eigen::VectorXd::Zero(model.dof())
                               .cwiseMax(model.lowerLimits())
                               .cwiseMin(model.upperLimits()));
  const int link_count = static_cast<int>(model.links().size());
  for (int a = 0; a < link_count; ++a) {
    for (int b = a + 1; b < link_count; ++b) {
      if (!link_meshes_[a] || !link_meshes_[b] || groupOf(a) == nullptr ||
          groupOf(a) != groupOf(b)) {
        continue;
      }
      const auto sa = model.supportingJoints(a);
      const auto sb = model.supportingJoints(b);
      std::vector<int> between;
      std::set_symmetric_difference(sa.begin(), sa.end(), sb.begin(), sb.end(),
                                    std::back_inserter(between));
      if (between.size() <= 1) continue;
      // The gantry's own links (bridge, cart, Z column) slide along each other by design.
      auto turns = [&](std::span<const int> support) {
        return std::any_of(support.begin(), support.end(), [&](int q) {
          return model.actuatedJoint(q).type != robot::JointType::kPrismatic;
        });
      };
      if (!turns(sa) && !turns(sb)) continue;
      if (geometry::meshDistance(*link_meshes_[a], ws.X_WL(a), *link_meshes_[b], ws.X_WL(b))
              .in_collision) {
        continue;
      }
      arm_pairs_.emplace_back(a, b);
    }
  }
}

std::string MeshCertifier::armContact(const Eigen::VectorXd& q) const {
  const robot::RobotModel& model = *robot_;
  robot::KinematicsWorkspace ws(model);
  robot::forwardKinematics(model, ws, q);
  geometry::DistanceOptions contact_only;
  contact_only.distance_bound = 1e-3;
  for (const auto& [a, b] : arm_pairs_) {
    if (geometry::meshDistance(*link_meshes_[a], ws.X_WL(a), *link_meshes_[b], ws.X_WL(b),
                               contact_only)
            .in_collision) {
      return model.links()[a].name + " touches '" + model.links()[b].name + "'";
    }
  }
  return "";
}

namespace {

// True once the certificate has ended or its termination says stop; then notes why.
bool stopRequested(const CertifyOptions& options, Certificate& out) {
  using Ended = Certificate::Ended;
  if (out.ended != Ended::kComplete) return true;
  if (options.termination.cancelled()) {
    out.ended = Ended::kCancelled;
  } else if (options.termination.pastDeadline()) {
    out.ended = Ended::kAtDeadline;
  } else {
    return false;
  }
  if (out.violation.empty()) {
    out.violation = std::string("certification stopped at ") +
                    (out.ended == Ended::kCancelled ? "a cancel" : "the time limit") + " after " +
                    std::to_string(out.exact_queries) + " exact distances";
  }
  return true;
}

// The dense configurations of a trajectory: between consecutive samples the joints are
// interpolated in sub-steps so that no body moves more than max_step_m.
struct DenseConfigurations {
  std::vector<Eigen::VectorXd> q;
  std::vector<double> t;
  std::vector<Eigen::VectorXd>
      travel;  // per configuration: each joint's |dq| summed from the start

  std::size_t size() const { return q.size(); }
};

// Stops (part-way) once the termination says so, noted in `certificate`.
DenseConfigurations densify(const std::vector<TimedSample>& samples,
                            const robot::MotionBounds& bounds, const std::vector<int>& body_links,
                            const CertifyOptions& options, Certificate& certificate) {
  const double max_step = options.max_step_m;
  DenseConfigurations out;
  out.q.push_back(samples.front().q);
  out.t.push_back(samples.front().t);
  out.travel.push_back(Eigen::VectorXd::Zero(samples.front().q.size()));
  for (std::size_t k = 1; k < samples.size(); ++k) {
    if (k % kSamplesPerLook == 0 && stopRequested(options, certificate)) return out;
    const Eigen::VectorXd delta = samples[k].q - samples[k - 1].q;
    double motion = 0.0;
    for (int link : body_links) motion = std::max(motion, bounds.link(link, delta));
    const int steps = std::max(1, static_cast<int>(std::ceil(motion / max_step)));
    const Eigen::VectorXd step = delta.cwiseAbs() / steps;
    for (int s = 1; s <= steps; ++s) {
      const double f = static_cast<double>(s) / steps;
      out.q.push_back(samples[k - 1].q + f * delta);
      out.t.push_back(samples[k - 1].t + f * (samples[k].t - samples[k - 1].t));
      out.travel.push_back(out.travel.back() + step);
    }
  }
  return out;
}

// One distance the certificate bounds along the trajectory: a body against a scene obstacle,
// the floor, or another body.
struct Query {
  const Body* body = nullptr;
  const Body* other = nullptr;                  // a self pair
  const geometry::MeshBvh* obstacle = nullptr;  // a scene object; neither: the floor
  MeshClearance* category = nullptr;
};

// The search for each category's minimum over the dense configurations (branch and bound on the
// configuration index). A query's distance at configuration k is d_k; between i < j it is at
// least max(d_i - m, d_j - m') for the motion bounds m, m' of that query's bodies from i and to
// j, so over the whole interval at least (d_i + d_j - m_ij) / 2 (m_ij: the bound from i to j).
// An interval whose lower bound is positive and at least its category's minimum so far less the
// tolerance can neither touch nor lower that minimum by more than the tolerance, and is dropped;
// any other is split at its middle configuration, down to neighbours. Intervals are taken lowest
// lower bound first, so the minima are found early and prune the rest. A distance is computed
// exactly (FCL) only up to what its intervals need to be dropped: beyond that it is a lower bound.
class Search {
 public:
  Search(const robot::RobotModel& model, const robot::MotionBounds& bounds,
         const DenseConfigurations& dense, const CertifyOptions& options, Certificate& out)
      : model_(model), bounds_(bounds), dense_(dense), options_(options), out_(out), ws_(model) {}

  void add(Query query) { queries_.push_back(query); }
  /// The time of the earliest contact found (meaningful once the certificate has one).
  double firstContactTime() const { return first_contact_t_; }

  void run() {
    const std::size_t last = dense_.size() - 1;
    std::vector<double> first(queries_.size());
    for (std::size_t i = 0; i < queries_.size(); ++i) {
      if (stopping()) return;
      // Enough for the whole trajectory to be dropped at once if both ends are that far.
      const Query& query = queries_[i];
      first[i] = distance(i, 0, dropBelow(query) + 0.5 * motion(query, 0, last));
    }
    if (last == 0) return;
    for (std::size_t i = 0; i < queries_.size(); ++i) {
      if (stopping()) return;
      const Query& query = queries_[i];
      const double m = motion(query, 0, last);
      const double d_last = distance(i, last, 2.0 * dropBelow(query) + m - first[i]);
      push({i, 0, last, first[i], d_last, 0.0});
    }
    while (!open_.empty()) {
      if (stopping()) return;
      const Interval interval = open_.top();
      open_.pop();
      if (dropped(interval)) continue;
      const Query& query = queries_[interval.query];
      const std::size_t middle = (interval.from + interval.to) / 2;
      // Enough for both halves to be dropped.
      const double floor = 2.0 * dropBelow(query);
      const double wanted = std::max(floor + motion(query, interval.from, middle) - interval.d_from,
                                     floor + motion(query, middle, interval.to) - interval.d_to);
      const double d = distance(interval.query, middle, wanted);
      push({interval.query, interval.from, middle, interval.d_from, d, 0.0});
      push({interval.query, middle, interval.to, d, interval.d_to, 0.0});
    }
  }

 private:
  struct Interval {
    std::size_t query, from, to;
    double d_from, d_to;  // lower bounds of the distance at both ends
    double lower;         // ... and over the whole interval
    bool operator<(const Interval& other) const { return lower > other.lower; }  // min-heap
  };

  // True once the deadline has passed or a cancel came (then noted in the certificate). Looked at
  // every 16 steps, each at most one exact distance (well under a millisecond).
  bool stopping() {
    if (out_.ended != Certificate::Ended::kComplete) return true;
    if ((++steps_ & 15u) != 0) return false;
    return stopRequested(options_, out_);
  }

  // Clearances beyond the report limit are reported as the limit.
  double minimum(const Query& query) const {
    return std::min(options_.report_limit_m, query.category->distance_m);
  }
  // At or above this (and above zero) a distance cannot touch or lower its category's minimum by
  // more than the tolerance.
  double dropBelow(const Query& query) const {
    return std::max(kContact_m, minimum(query) - options_.tolerance_m);
  }

  double motion(const Query& query, std::size_t from, std::size_t to) const {
    const Eigen::VectorXd delta = dense_.travel[to] - dense_.travel[from];
    const int link = query.body->link;
    if (query.other == nullptr) return bounds_.link(link, delta);
    return bounds_.pair(link, query.other->link, delta);
  }

  bool dropped(const Interval& interval) const {
    return interval.to - interval.from <= 1 ||
           interval.lower >= dropBelow(queries_[interval.query]);
  }

  void push(Interval interval) {
    const double m = motion(queries_[interval.query], interval.from, interval.to);
    interval.lower = 0.5 * (interval.d_from + interval.d_to - m);
    if (!dropped(interval)) open_.push(interval);
  }

  void kinematicsAt(std::size_t k) {
    if (ws_at_ == k) return;
    robot::forwardKinematics(model_, ws_, dense_.q[k]);
    ws_at_ = k;
  }

  // A lower bound of the query's distance at configuration k: exact when below the category's
  // minimum or below `wanted` (what the caller's intervals need), else at least the larger of the
  // two. Notes the category's minimum and any contact.
  double distance(std::size_t index, std::size_t k, double wanted) {
    const Query& query = queries_[index];
    kinematicsAt(k);
    const Body& body = *query.body;
    const Eigen::Isometry3d X_WB = ws_.X_WL(body.link) * body.X_LB;
    if (query.other == nullptr && query.obstacle == nullptr) {
      const auto floor = floorDistance(body, X_WB);
      const double d = std::max(floor.signed_distance, 0.0);
      note(query, std::min(d, options_.report_limit_m), floor.in_collision(), k);
      return d;
    }
    // Below the minimum a distance is noted; below `wanted` it lets intervals be dropped. FCL
    // prunes every bounding-volume pair farther apart than the bound (its cost grows with it).
    const double bound = std::max({minimum(query), wanted, kContact_m});
    const Eigen::Vector3d centre = ws_.X_WL(body.link) * body.centre_L;
    // Broad phase: bounding spheres (boxes) apart by at least the bound.
    const double apart =
        query.other != nullptr
            ? (centre - ws_.X_WL(query.other->link) * query.other->centre_L).norm() - body.radius -
                  query.other->radius
            : query.obstacle->localBounds().exteriorDistance(centre) - body.radius;
    if (apart >= bound) {
      if (apart >= options_.report_limit_m) note(query, options_.report_limit_m, false, k);
      return apart;
    }
    const Eigen::Isometry3d X_WO =
        query.other != nullptr ? Eigen::Isometry3d(ws_.X_WL(query.other->link) * query.other->X_LB)
                               : Eigen::Isometry3d::Identity();
    const auto r = bodyDistance(body, X_WB, query.other, X_WO, query.obstacle, bound);
    ++out_.exact_queries;
    // Beyond the bound the distance is at least the minimum: it is not noted, unless it is past
    // the report limit.
    if (!r.beyond_bound || r.distance >= options_.report_limit_m) {
      note(query, std::min(r.distance, options_.report_limit_m), r.in_collision, k);
    }
    return r.distance;
  }

  void note(const Query& query, double distance, bool contact, std::size_t k) {
    const std::string& name = *query.body->name;
    const std::string& other = query.other != nullptr      ? *query.other->name
                               : query.obstacle != nullptr ? query.obstacle->name()
                                                           : kFloorName;
    const double t = dense_.t[k];
    MeshClearance& best = *query.category;
    if (distance < best.distance_m) best = {distance, t, name, other};
    // The earliest contact found names the violation.
    if (contact && (out_.collision_free || t < first_contact_t_)) {
      out_.collision_free = false;
      first_contact_t_ = t;
      std::ostringstream text;
      text << "t = " << t << " s: " << name << " touches '" << other << "'";
      out_.violation = text.str();
    }
  }

  // FCL's bound must be positive; a distance below this counts as contact.
  static constexpr double kContact_m = 1e-6;
  const robot::RobotModel& model_;
  const robot::MotionBounds& bounds_;
  const DenseConfigurations& dense_;
  const CertifyOptions& options_;
  Certificate& out_;
  robot::KinematicsWorkspace ws_;
  std::size_t ws_at_ = static_cast<std::size_t>(-1);
  std::vector<Query> queries_;
  std::priority_queue<Interval> open_;
  double first_contact_t_ = 0.0;
  unsigned steps_ = 0;
};

// The body pairs a trajectory's certificate checks. Obstacles: every body of a link that moves
// in the trajectory against the floor and every scene obstacle. Self: the motion's pairs, then the
// non-adjacent pairs of one arm that only the meshes check, unless both links stand still.
// Bodies named in allow_contact are left out.
enum class Category { kObstacle, kSelf, kArm };
struct PairQuery {
  const Body* body = nullptr;
  const Body* other = nullptr;                  // a self pair
  const geometry::MeshBvh* obstacle = nullptr;  // a scene object; neither: the floor
  Category category = Category::kObstacle;
};
struct CheckedPairs {
  std::vector<Body> bodies;
  std::vector<double> link_extent;  // by link: its bodies' farthest point from its origin
  std::vector<PairQuery> queries;   // point into `bodies` (kept in place once built)
  std::vector<bool> joint_moves;    // by actuated joint
  std::vector<bool> link_moves;     // by link
  std::vector<const geometry::MeshBvh*> obstacles;  // the scene's, less allow_contact
};

CheckedPairs checkedPairs(const robot::RobotModel& model,
                          const std::vector<std::shared_ptr<const geometry::MeshBvh>>& link_meshes,
                          const std::vector<std::pair<int, int>>& arm_pairs,
                          const costs::RobotCollisionModel& robot, const CertifyScene& scene,
                          const std::vector<TimedSample>& samples) {
  const std::size_t link_count = model.links().size();
  // Which joints, and so which links, move.
  std::vector<bool> joint_moves(static_cast<std::size_t>(model.dof()), false);
  for (const TimedSample& s : samples) {
    for (int q = 0; q < model.dof(); ++q) {
      if (std::abs(s.q[q] - samples.front().q[q]) > 1e-9) {
        joint_moves[static_cast<std::size_t>(q)] = true;
      }
    }
  }
  std::vector<bool> link_moves(link_count, false);
  for (std::size_t l = 0; l < link_count; ++l) {
    for (int q : model.supportingJoints(static_cast<int>(l))) {
      if (joint_moves[static_cast<std::size_t>(q)]) link_moves[l] = true;
    }
  }

  // Bodies: link meshes and carried objects, with their extents about their link's origin.
  CheckedPairs out;
  out.joint_moves = joint_moves;
  out.link_moves = link_moves;
  std::vector<Body>& bodies = out.bodies;
  out.link_extent.assign(link_count, 0.0);
  auto add = [&](int link, const geometry::MeshBvh* mesh, const Eigen::Isometry3d& X_LB) {
    Body body{link, mesh, X_LB, extentAbout(mesh->localBounds(), X_LB), &mesh->name()};
    body.centre_L = X_LB * mesh->localBounds().center();
    body.radius = 0.5 * mesh->localBounds().diagonal().norm();
    out.link_extent[static_cast<std::size_t>(link)] =
        std::max(out.link_extent[static_cast<std::size_t>(link)], body.extent);
    bodies.push_back(body);
  };
  for (std::size_t l = 0; l < link_count; ++l) {
    const auto& mesh = link_meshes[l];
    if (mesh && !allowed(scene.allow_contact, mesh->name())) {
      add(static_cast<int>(l), mesh.get(), Eigen::Isometry3d::Identity());
    }
  }
  for (const CarriedMesh& carried : scene.carried) {
    if (carried.link < 0 || static_cast<std::size_t>(carried.link) >= link_count || !carried.mesh) {
      throw std::invalid_argument("certify: a carried mesh needs a link of the robot and a mesh");
    }
    if (allowed(scene.allow_contact, carried.mesh->name())) continue;
    add(carried.link, carried.mesh.get(), carried.X_LO);
  }
  std::vector<const geometry::MeshBvh*>& obstacles = out.obstacles;
  for (const auto& o : scene.obstacles) {
    if (!allowed(scene.allow_contact, o->name())) obstacles.push_back(o.get());
  }
  for (const Body& body : bodies) {
    if (!link_moves[static_cast<std::size_t>(body.link)]) continue;
    // A link the SRDF keeps out of the world (Link::meets_scene) is checked against links only;
    // its carried objects are not its mesh and are checked.
    if (body.mesh == link_meshes[static_cast<std::size_t>(body.link)].get() &&
        !model.links()[static_cast<std::size_t>(body.link)].meets_scene) {
      continue;
    }
    out.queries.push_back({&body, nullptr, nullptr, Category::kObstacle});  // the floor
    for (const geometry::MeshBvh* o : obstacles) {
      out.queries.push_back({&body, nullptr, o, Category::kObstacle});
    }
  }
  // Pairs of two links that stand still cannot change.
  std::vector<std::pair<int, int>> self;
  for (const auto& pair : robot.pairs()) {
    self.emplace_back(std::min(pair.link_a, pair.link_b), std::max(pair.link_a, pair.link_b));
  }
  auto addPair = [&](int a, int b, Category category) {
    if (!link_moves[static_cast<std::size_t>(a)] && !link_moves[static_cast<std::size_t>(b)]) {
      return;
    }
    for (const Body& body_a : bodies) {
      if (body_a.link != a) continue;
      for (const Body& body_b : bodies) {
        if (body_b.link != b) continue;
        out.queries.push_back({&body_a, &body_b, nullptr, category});
      }
    }
  };
  for (const auto& [a, b] : self) addPair(a, b, Category::kSelf);
  for (const auto& [a, b] : arm_pairs) {
    if (std::find(self.begin(), self.end(), std::make_pair(a, b)) == self.end()) {
      addPair(a, b, Category::kArm);
    }
  }
  return out;
}

// ---- Cables: tubes of the learned curves and envelope spheres, at every dense configuration.

// A cable the certificate checks, with what it is checked against.
struct CheckedCable {
  const robot::Cable* cable = nullptr;
  const cable::CableModel* model = nullptr;        // a learned curve, or
  const cable::CableEnvelope* envelope = nullptr;  // an envelope
  double tube_radius = 0.0;         // a curve's: the hose radius + its model's test_p99_m
  bool against_scene = false;       // the cable's arm moves: the scene and the floor
  std::vector<const Body*> others;  // other arms' bodies and the gantry's, that can change

  int branches() const { return model != nullptr ? model->branches() : 1; }
};

// Whether `link` is on the arm that holds `cable` off itself: turned by a revolute joint of the
// cable's group (its bridge, cart and base, moved by prismatic joints only, are not).
bool onOwnArm(const robot::RobotModel& model, const robot::Group& group, int link) {
  for (int q : model.supportingJoints(link)) {
    if (model.actuatedJoint(q).type != robot::JointType::kPrismatic &&
        std::find(group.q_indices.begin(), group.q_indices.end(), q) != group.q_indices.end()) {
      return true;
    }
  }
  return false;
}

std::vector<CheckedCable> checkedCables(const robot::RobotModel& model, const CertifyScene& scene,
                                        const CheckedPairs& pairs) {
  std::vector<CheckedCable> out;
  if (!scene.cables) return out;
  const auto& cables = model.cables();
  const cable::CableModels& models = *scene.cables;
  if (models.curves.size() != cables.size() ||
      (!models.envelopes.empty() && models.envelopes.size() != cables.size())) {
    throw std::invalid_argument("certify: expected cable models for " +
                                std::to_string(cables.size()) + " cables of " + model.name() +
                                ", got " + std::to_string(models.curves.size()) + " curves and " +
                                std::to_string(models.envelopes.size()) + " envelopes");
  }
  auto add = [&](const robot::Cable& c, CheckedCable checked) {
    if (allowed(scene.allow_contact, c.name)) return;
    const auto group = std::find_if(model.groups().begin(), model.groups().end(),
                                    [&](const robot::Group& g) { return g.name == c.group; });
    if (group == model.groups().end()) {
      throw std::invalid_argument("certify: cable '" + c.name + "' names no group of " +
                                  model.name());
    }
    checked.cable = &c;
    bool moves = false;
    for (int link : {c.frame_link, c.link_a, c.link_b}) {
      moves = moves || pairs.link_moves[static_cast<std::size_t>(link)];
    }
    checked.against_scene = moves;
    for (const Body& body : pairs.bodies) {
      if (onOwnArm(model, *group, body.link)) continue;
      if (moves || pairs.link_moves[static_cast<std::size_t>(body.link)]) {
        checked.others.push_back(&body);
      }
    }
    if (checked.against_scene || !checked.others.empty()) out.push_back(std::move(checked));
  };
  for (std::size_t i = 0; i < cables.size(); ++i) {
    const robot::Cable& c = cables[i];
    const cable::CableModel* curve = models.curves[i].get();
    const cable::CableEnvelope* envelope =
        models.envelopes.empty() ? nullptr : models.envelopes[i].get();
    if (curve != nullptr) {
      if (c.model != robot::Cable::Model::kCurve || curve->inputNames().size() != c.inputs.size()) {
        throw std::invalid_argument("certify: the learned model of cable '" + c.name +
                                    "' does not fit it (a curve cable with " +
                                    std::to_string(c.inputs.size()) + " inputs)");
      }
      CheckedCable checked;
      checked.model = curve;
      checked.tube_radius = c.radius_m + curve->figures().test_p99_m;
      add(c, std::move(checked));
    }
    if (envelope != nullptr) {
      if (c.model != robot::Cable::Model::kEnvelope || envelope->cable != c.name ||
          envelope->link != model.links()[static_cast<std::size_t>(c.frame_link)].name) {
        throw std::invalid_argument("certify: envelope '" + envelope->cable + "' on link '" +
                                    envelope->link + "' is not that of cable '" + c.name + "'");
      }
      CheckedCable checked;
      checked.envelope = envelope;
      add(c, std::move(checked));
    }
  }
  return out;
}

// The balls (world frame) that contain `checked`'s hose at the configuration whose kinematics
// `ws` holds: a curve branch's tube (see "The cable tube" in the header; `branch` 0-based) or
// the envelope spheres of the bin of its last input's sector and of gravity seen from its frame
// link.
void cableBalls(const CheckedCable& checked, int branch, const robot::KinematicsWorkspace& ws,
                const Eigen::VectorXd& q, cable::MlpWorkspace& mlp,
                std::vector<geometry::Sphere>& balls) {
  balls.clear();
  const Eigen::Isometry3d& X_WF = ws.X_WL(checked.cable->frame_link);
  if (checked.envelope != nullptr) {
    const Eigen::Vector3d gravity_F = X_WF.linear().transpose() * Eigen::Vector3d(0.0, 0.0, -1.0);
    const double q6 = q[checked.cable->inputs.back()];
    for (const geometry::Sphere& sphere : checked.envelope->spheresFor(gravity_F, q6)) {
      balls.push_back({X_WF * sphere.center, sphere.radius});
    }
    return;
  }
  constexpr int kPieces = MeshCertifier::kCableSpheres - 1;
  constexpr int kRefine = MeshCertifier::kCableRefine;
  const Eigen::Matrix3Xd fine = cable::predictedCurve(*checked.model, *checked.cable, ws, q, branch,
                                                      kPieces * kRefine + 1, mlp);
  std::array<double, kPieces> arc{};
  for (int p = 0; p < kPieces; ++p) {
    for (int r = 0; r < kRefine; ++r) {
      arc[p] += (fine.col(p * kRefine + r + 1) - fine.col(p * kRefine + r)).norm();
    }
  }
  for (int k = 0; k <= kPieces; ++k) {
    const double longer = std::max(k > 0 ? arc[k - 1] : 0.0, k < kPieces ? arc[k] : 0.0);
    balls.push_back({fine.col(k * kRefine), checked.tube_radius + 0.5 * longer});
  }
}

// The nearest object to a cable's balls, when nearer than the bound it was looked for within.
struct CableGap {
  double distance_m = std::numeric_limits<double>::infinity();  // 0: contact
  const std::string* other = nullptr;
  Eigen::Vector3d p_W_cable = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d p_W_other = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
};

// The nearest of `checked`'s targets to `balls` closer than `bound` (> 0), exactly (each ball's
// distance, geometry::sphereMeshDistance, after its cable's bounding ball and then its own are
// tested against each target's bounding box or ball); a gap with no `other` when none is.
// `exact` counts the mesh distances; stop() is asked before each and ends the search (the gap so
// far is returned).
template <typename Stop>
CableGap nearestToCable(const CheckedCable& checked, const std::vector<geometry::Sphere>& balls,
                        const robot::KinematicsWorkspace& ws,
                        const std::vector<const geometry::MeshBvh*>& obstacles, double bound,
                        std::size_t& exact, Stop&& stop) {
  CableGap best;
  if (balls.empty()) return best;
  Eigen::AlignedBox3d box;
  for (const geometry::Sphere& ball : balls) box.extend(ball.center);
  const Eigen::Vector3d centre = box.center();
  double reach = 0.0;  // the cable's bounding ball about `centre`
  for (const geometry::Sphere& ball : balls) {
    reach = std::max(reach, (ball.center - centre).norm() + ball.radius);
  }
  auto keep = [&](const geometry::MeshDistanceResult& r, const std::string& name) {
    if (r.beyond_bound || !(r.distance < bound)) return;
    bound = std::max(r.in_collision ? 0.0 : r.distance, 0.0);
    best = {bound, &name, r.p_WA, r.p_WB};
  };
  auto against = [&](const geometry::MeshBvh& mesh, const Eigen::Isometry3d& X_WM,
                     const std::string& name, auto&& apart) {
    if (apart(centre) - reach >= bound) return true;
    for (const geometry::Sphere& ball : balls) {
      if (bound <= 0.0) return true;
      if (apart(ball.center) - ball.radius >= bound) continue;
      if (stop()) return false;
      geometry::DistanceOptions bounded;
      bounded.distance_bound = bound;
      ++exact;
      keep(geometry::sphereMeshDistance(ball.center, ball.radius, mesh, X_WM, bounded), name);
    }
    return true;
  };
  if (checked.against_scene) {
    const geometry::Plane floor = geometry::Plane::floor();
    for (const geometry::Sphere& ball : balls) {
      const double height = floor.normal.dot(ball.center) - floor.offset - ball.radius;
      if (height < bound) {
        bound = std::max(height, 0.0);
        const Eigen::Vector3d low = ball.center - ball.radius * floor.normal;
        best = {bound, &kFloorName, low, low - height * floor.normal};
      }
    }
    for (const geometry::MeshBvh* mesh : obstacles) {
      const auto apart = [&](const Eigen::Vector3d& p) {
        return mesh->localBounds().exteriorDistance(p);
      };
      if (!against(*mesh, Eigen::Isometry3d::Identity(), mesh->name(), apart)) return best;
    }
  }
  for (const Body* body : checked.others) {
    const Eigen::Isometry3d& X_WL = ws.X_WL(body->link);
    const Eigen::Vector3d body_centre = X_WL * body->centre_L;
    const auto apart = [&](const Eigen::Vector3d& p) {
      return (p - body_centre).norm() - body->radius;
    };
    if (!against(*body->mesh, Eigen::Isometry3d(X_WL * body->X_LB), *body->name, apart)) {
      return best;
    }
  }
  return best;
}

// The cable clearance over the dense configurations, into out.cable; a contact fails the
// certificate (its violation, if earlier than the search's contact `search_contact_t`). Every
// configuration is checked (the hose changes shape with the network, no motion bound is used);
// the pass ends at the first contact (the minimum is then 0) or when stopped.
// Frames (of 20 ms) a simulated loop may take to rest: from a nearby configuration's shapes it
// rests in a few; a jammed start (left out) would run to the cap.
constexpr int kLoopFrames = 400;

// The balls (world frame) of the tool loop `checked`'s rest shapes at the configuration in `ws`
// (q its joints): every particle of every start's shape (jammed starts left out) as a ball of
// the hose radius plus the envelope's margin. `followed` holds each start's shape (in the frame
// link) of the previous configuration when not empty, to start from, and gets this one's.
void simulatedLoopBalls(const robot::RobotModel& model, const robot::RobotSpheres& spheres,
                        const CheckedCable& checked, const robot::KinematicsWorkspace& ws,
                        const Eigen::VectorXd& q, std::vector<Eigen::Matrix3Xd>& followed,
                        std::vector<geometry::Sphere>& balls) {
  balls.clear();
  const robot::Cable& c = *checked.cable;
  const cable::CableEnvelope& e = *checked.envelope;
  const int index = static_cast<int>(&c - model.cables().data());
  const Eigen::Isometry3d& X_WF = ws.X_WL(c.frame_link);
  const Eigen::Vector3d gravity_F = X_WF.linear().transpose() * Eigen::Vector3d(0.0, 0.0, -1.0);
  cable::XpbdSettings settings;
  if (e.figures.particles >= 2) settings.particles = e.figures.particles;
  settings.max_frames = kLoopFrames;
  const int starts = std::clamp(e.figures.starts, 1, 3);
  const bool follow = static_cast<int>(followed.size()) == starts;
  followed = cable::envelopeRestShapes(model, spheres, index, {q[c.inputs.back()]}, {gravity_F},
                                       settings, starts, 1, nullptr, follow ? &followed : nullptr);
  const double radius = e.radius_m + e.figures.margin_m;
  for (const Eigen::Matrix3Xd& shape : followed) {
    for (Eigen::Index k = 0; k < shape.cols(); ++k) balls.push_back({X_WF * shape.col(k), radius});
  }
}

void certifyCables(const robot::RobotModel& model, const robot::RobotSpheres& spheres,
                   const std::vector<CheckedCable>& cables,
                   const std::vector<const geometry::MeshBvh*>& obstacles,
                   const DenseConfigurations& dense, const CertifyOptions& options,
                   double search_contact_t, Certificate& out) {
  if (cables.empty()) return;
  constexpr double kContact_m = 1e-6;
  robot::KinematicsWorkspace ws(model);
  cable::MlpWorkspace mlp;
  std::vector<geometry::Sphere> balls;
  // Per cable: the loop's shapes at the last simulated configuration, followed while the bin
  // keeps touching at consecutive configurations.
  std::vector<std::vector<Eigen::Matrix3Xd>> followed(cables.size());
  std::vector<std::size_t> simulated_at(cables.size(), dense.size());
  unsigned steps = 0;
  auto stop = [&] { return (++steps & 15u) == 0 && stopRequested(options, out); };
  for (std::size_t k = 0; k < dense.size(); ++k) {
    if (stopRequested(options, out)) return;
    robot::forwardKinematics(model, ws, dense.q[k]);
    for (std::size_t i = 0; i < cables.size(); ++i) {
      const CheckedCable& checked = cables[i];
      for (int branch = 0; branch < checked.branches(); ++branch) {
        cableBalls(checked, branch, ws, dense.q[k], mlp, balls);
        const MeshClearance& running = checked.model != nullptr ? out.cable : out.envelope;
        const double bound =
            std::max(std::min(running.distance_m, options.report_limit_m), kContact_m);
        CableGap gap =
            nearestToCable(checked, balls, ws, obstacles, bound, out.exact_queries, stop);
        if (out.ended != Certificate::Ended::kComplete) return;
        if (checked.envelope != nullptr && gap.other != nullptr && gap.distance_m <= 0.0) {
          // The bin touches: the loop's own rest shapes here decide, followed from the previous
          // configuration's when that was simulated too.
          if (simulated_at[i] + 1 != k) followed[i].clear();
          simulatedLoopBalls(model, spheres, checked, ws, dense.q[k], followed[i], balls);
          simulated_at[i] = k;
          ++out.loop_simulations;
          gap = nearestToCable(checked, balls, ws, obstacles, options.report_limit_m,
                               out.exact_queries, stop);
          if (out.ended != Certificate::Ended::kComplete) return;
          if (gap.other == nullptr) continue;
        }
        if (gap.other == nullptr) continue;
        const int shown = checked.model != nullptr ? branch + 1 : 0;
        MeshClearance& category = checked.model != nullptr ? out.cable : out.envelope;
        if (gap.distance_m < category.distance_m) {
          category = {gap.distance_m, dense.t[k], checked.cable->name, *gap.other, shown};
        }
        if (gap.distance_m > 0.0) continue;
        const double t = dense.t[k];
        std::ostringstream text;
        text << "t = " << t << " s: " << checked.cable->name;
        if (shown > 0) text << " (branch " << shown << ")";
        text << " touches '" << *gap.other << "'";
        if (!options.cable_contact_fails) {
          if (out.cable_contact.empty()) out.cable_contact = text.str();
          continue;  // reported: the other cables are still measured
        }
        if (out.collision_free || t < search_contact_t) out.violation = text.str();
        out.collision_free = false;
        return;
      }
    }
  }
  out.cable.distance_m = std::min(out.cable.distance_m, options.report_limit_m);
  out.envelope.distance_m = std::min(out.envelope.distance_m, options.report_limit_m);
}

}  // namespace

Certificate MeshCertifier::certify(const costs::RobotCollisionModel& robot,
                                   const CertifyScene& scene, const TimedTrajectory& trajectory,
                                   const CertifyOptions& options) const {
  const robot::RobotModel& model = *robot_;
  if (&robot.robot() != robot_.get()) {
    throw std::invalid_argument("certify: the collision model is of another robot");
  }
  if (!(options.max_step_m > 0.0) || !(options.tolerance_m >= 0.0) ||
      !(options.report_limit_m > 0.0)) {
    throw std::invalid_argument(
        "certify: max_step_m and report_limit_m must be positive and "
        "tolerance_m >= 0, got max_step_m " +
        std::to_string(options.max_step_m) + ", report_limit_m " +
        std::to_string(options.report_limit_m) + ", tolerance_m " +
        std::to_string(options.tolerance_m));
  }
  Certificate out;
  out.tolerance_m = options.tolerance_m;
  const auto& samples = trajectory.samples;
  if (samples.empty()) return out;

  const CheckedPairs pairs = checkedPairs(model, link_meshes_, arm_pairs_, robot, scene, samples);
  const std::vector<CheckedCable> cables = checkedCables(model, scene, pairs);
  const robot::MotionBounds bounds(model, pairs.link_extent);
  std::vector<int> body_links;
  for (const Body& body : pairs.bodies) body_links.push_back(body.link);
  if (stopRequested(options, out)) return out;
  const DenseConfigurations dense = densify(samples, bounds, body_links, options, out);
  out.configurations = dense.size();
  if (out.ended != Certificate::Ended::kComplete) return out;
  Search search(model, bounds, dense, options, out);
  for (const PairQuery& q : pairs.queries) {
    MeshClearance* category = q.category == Category::kObstacle ? &out.obstacle
                              : q.category == Category::kSelf   ? &out.self
                                                                : &out.arm;
    search.add({q.body, q.other, q.obstacle, category});
  }
  search.run();
  certifyCables(model, robot.spheres(), cables, pairs.obstacles, dense, options,
                search.firstContactTime(), out);
  checkLimits(model, samples, options, out);
  return out;
}

std::vector<ConfigurationClearance> MeshCertifier::clearances(
    const costs::RobotCollisionModel& robot, const CertifyScene& scene,
    const TimedTrajectory& trajectory, std::span<const Eigen::VectorXd> configurations,
    double report_limit_m) const {
  const robot::RobotModel& model = *robot_;
  if (&robot.robot() != robot_.get()) {
    throw std::invalid_argument("clearances: the collision model is of another robot");
  }
  if (!(report_limit_m > 0.0)) {
    throw std::invalid_argument("clearances: report_limit_m must be positive, got " +
                                std::to_string(report_limit_m));
  }
  std::vector<ConfigurationClearance> out(configurations.size());
  if (trajectory.samples.empty()) return out;
  const CheckedPairs pairs =
      checkedPairs(model, link_meshes_, arm_pairs_, robot, scene, trajectory.samples);
  const std::vector<CheckedCable> cables = checkedCables(model, scene, pairs);
  robot::KinematicsWorkspace ws(model);
  cable::MlpWorkspace mlp;
  std::vector<geometry::Sphere> balls;
  std::size_t exact = 0;
  for (std::size_t k = 0; k < configurations.size(); ++k) {
    if (configurations[k].size() != model.dof()) {
      throw std::invalid_argument("clearances: configuration " + std::to_string(k) + " has " +
                                  std::to_string(configurations[k].size()) +
                                  " joint values, expected " + std::to_string(model.dof()));
    }
    robot::forwardKinematics(model, ws, configurations[k]);
    ConfigurationClearance& at = out[k];
    for (const PairQuery& q : pairs.queries) {
      ClosestPair& best = q.category == Category::kObstacle ? at.obstacle
                          : q.category == Category::kSelf   ? at.self
                                                            : at.arm;
      const Body& body = *q.body;
      const Eigen::Isometry3d X_WB = ws.X_WL(body.link) * body.X_LB;
      const std::string& other_name = q.other != nullptr      ? *q.other->name
                                      : q.obstacle != nullptr ? q.obstacle->name()
                                                              : kFloorName;
      const double bound = std::min(best.distance_m, report_limit_m);
      if (!(bound > 0.0)) continue;  // a contact already: nothing is closer
      if (q.other == nullptr && q.obstacle == nullptr) {
        const auto floor = floorDistance(body, X_WB);
        const double d = std::max(floor.signed_distance, 0.0);
        if (d < bound) best = {d, *body.name, other_name, 0, floor.p_WA, floor.p_WP};
        continue;
      }
      // Bounding spheres (boxes) at least `bound` apart cannot give the minimum.
      const Eigen::Vector3d centre = ws.X_WL(body.link) * body.centre_L;
      const double apart = q.other != nullptr
                               ? (centre - ws.X_WL(q.other->link) * q.other->centre_L).norm() -
                                     body.radius - q.other->radius
                               : q.obstacle->localBounds().exteriorDistance(centre) - body.radius;
      if (apart >= bound) continue;
      const Eigen::Isometry3d X_WO = q.other != nullptr
                                         ? Eigen::Isometry3d(ws.X_WL(q.other->link) * q.other->X_LB)
                                         : Eigen::Isometry3d::Identity();
      const auto r = bodyDistance(body, X_WB, q.other, X_WO, q.obstacle, bound);
      if (r.beyond_bound) continue;
      const double d = r.in_collision ? 0.0 : r.distance;
      if (d < bound) best = {d, *body.name, other_name, 0, r.p_WA, r.p_WB};
    }
    for (const CheckedCable& checked : cables) {
      for (int branch = 0; branch < checked.branches(); ++branch) {
        const double bound = std::min(at.cable.distance_m, report_limit_m);
        if (!(bound > 0.0)) break;
        cableBalls(checked, branch, ws, configurations[k], mlp, balls);
        CableGap gap =
            nearestToCable(checked, balls, ws, pairs.obstacles, bound, exact, [] { return false; });
        if (checked.envelope != nullptr && gap.other != nullptr && gap.distance_m <= 0.0) {
          // As the certificate: where the bin touches, the loop simulated there decides.
          std::vector<Eigen::Matrix3Xd> fresh;
          simulatedLoopBalls(model, robot.spheres(), checked, ws, configurations[k], fresh, balls);
          gap = nearestToCable(checked, balls, ws, pairs.obstacles, bound, exact,
                               [] { return false; });
        }
        if (gap.other == nullptr) continue;
        at.cable = {gap.distance_m, checked.cable->name,
                    *gap.other,     checked.model != nullptr ? branch + 1 : 0,
                    gap.p_W_cable,  gap.p_W_other};
      }
    }
    for (ClosestPair* pair : {&at.obstacle, &at.self, &at.arm}) {
      pair->distance_m = std::min(pair->distance_m, report_limit_m);
    }
    // Infinite when no cable is checked.
    if (!cables.empty()) at.cable.distance_m = std::min(at.cable.distance_m, report_limit_m);
  }
  return out;
}

}  // namespace cast::planning
