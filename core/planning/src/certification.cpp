#include "cast/planning/certification.hpp"

#include "reach.hpp"

#include "cast/robot/robot_spheres.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <span>
#include <sstream>
#include <stdexcept>
#include <tuple>

namespace cast::planning {
namespace {

// A rigid piece of the robot: a link's collision mesh or a carried object.
struct Body {
  int link = -1;
  const geometry::MeshBvh* mesh = nullptr;
  Eigen::Isometry3d X_LB = Eigen::Isometry3d::Identity();
  double extent = 0.0;  // farthest point from the link origin
  const std::string* name = nullptr;
  Eigen::Vector3d centre_L = Eigen::Vector3d::Zero();  // bounding sphere, in the link frame
  double radius = 0.0;
  std::size_t id = 0;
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

Certificate MeshCertifier::certify(const costs::RobotCollisionModel& robot,
                                   const CertifyScene& scene, const TimedTrajectory& trajectory,
                                   const CertifyOptions& options) const {
  const robot::RobotModel& model = *robot_;
  if (&robot.robot() != robot_.get()) {
    throw std::invalid_argument("certify: the collision model is of another robot");
  }
  const std::size_t link_count = model.links().size();
  Certificate out;
  const auto& samples = trajectory.samples;
  if (samples.empty()) return out;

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

  // Bodies, grouped by link.
  std::vector<std::vector<Body>> bodies(link_count);
  std::vector<double> link_extent(link_count, 0.0);
  auto add = [&](Body body) {
    body.extent = extentAbout(body.mesh->localBounds(), body.X_LB);
    body.centre_L = body.X_LB * body.mesh->localBounds().center();
    body.radius = 0.5 * body.mesh->localBounds().diagonal().norm();
    const auto l = static_cast<std::size_t>(body.link);
    link_extent[l] = std::max(link_extent[l], body.extent);
    bodies[l].push_back(body);
  };
  for (std::size_t l = 0; l < link_count; ++l) {
    const auto& mesh = link_meshes_[l];
    if (mesh && !allowed(scene.allow_contact, mesh->name())) {
      add({static_cast<int>(l), mesh.get(), Eigen::Isometry3d::Identity(), 0.0, &mesh->name()});
    }
  }
  for (const CarriedMesh& carried : scene.carried) {
    if (carried.link < 0 || static_cast<std::size_t>(carried.link) >= link_count || !carried.mesh) {
      throw std::invalid_argument("certify: a carried mesh needs a link of the robot and a mesh");
    }
    if (allowed(scene.allow_contact, carried.mesh->name())) continue;
    add({carried.link, carried.mesh.get(), carried.X_LO, 0.0, &carried.mesh->name()});
  }
  // Self pairs: the motion's, and the non-adjacent pairs of one arm.
  // (link a, link b, whether only the meshes check it: reported as `arm`, not `self`)
  std::vector<std::tuple<int, int, bool>> pairs;
  for (const auto& pair : robot.pairs()) {
    pairs.emplace_back(std::min(pair.link_a, pair.link_b), std::max(pair.link_a, pair.link_b),
                       false);
  }
  for (const auto& [a, b] : arm_pairs_) {
    const bool seen = std::any_of(pairs.begin(), pairs.end(), [&](const auto& p) {
      return std::get<0>(p) == a && std::get<1>(p) == b;
    });
    if (!seen) pairs.emplace_back(a, b, true);
  }
  std::vector<const geometry::MeshBvh*> obstacles;
  for (const auto& o : scene.obstacles) {
    if (!allowed(scene.allow_contact, o->name())) obstacles.push_back(o.get());
  }
  const std::vector<double> reach = internal::reachAlongTree(model, link_extent);

  robot::KinematicsWorkspace ws(model);
  geometry::DistanceOptions bounded;
  bounded.distance_bound = options.report_limit_m;
  auto note = [&](MeshClearance& best, double d, double t, const std::string& body,
                  const std::string& other) {
    if (d < best.distance_m) best = {d, t, body, other};
  };
  auto fail = [&](double t, const std::string& body, const std::string& other) {
    if (!out.collision_free) return;
    out.collision_free = false;
    std::ostringstream text;
    text << "t = " << t << " s: " << body << " touches '" << other << "'";
    if (out.violation.empty()) out.violation = text.str();
  };
  // Temporal coherence: only the minimum of each category is reported, so a distance d found
  // when the robot had travelled M (the running sum of the point-motion bounds) is still at least
  // d - (M_now - M) (one body moving) or d - 2 (M_now - M) (two): while that exceeds the minimum
  // so far, the exact distance is not needed (and cannot be a contact).
  std::size_t body_count = 0;
  for (auto& link_bodies : bodies) {
    for (Body& body : link_bodies) body.id = body_count++;
  }
  struct Last {
    double distance = -1.0;  // none yet
    double travelled = 0.0;
  };
  const std::size_t targets = obstacles.size() + 1;  // and the floor
  std::vector<Last> last_obstacle(body_count * targets);
  std::vector<Last> last_pair(body_count * body_count);
  double travelled = 0.0;
  auto skip = [&](const Last& last, double factor, const MeshClearance& best) {
    return last.distance >= 0.0 &&
           last.distance - factor * (travelled - last.travelled) > best.distance_m;
  };
  auto check = [&](const Eigen::VectorXd& q, double t) {
    ++out.configurations;
    robot::forwardKinematics(model, ws, q);
    for (std::size_t l = 0; l < link_count; ++l) {
      if (!link_moves[l]) continue;
      for (const Body& body : bodies[l]) {
        const Eigen::Isometry3d X = ws.X_WL(body.link) * body.X_LB;
        Last& floor_last = last_obstacle[body.id * targets + obstacles.size()];
        if (!skip(floor_last, 1.0, out.obstacle)) {
          const auto floor = geometry::planeDistance(*body.mesh, X, geometry::Plane::floor());
          note(out.obstacle, std::max(floor.signed_distance, 0.0), t, *body.name, "floor");
          if (floor.in_collision()) fail(t, *body.name, "floor");
          floor_last = {std::max(floor.signed_distance, 0.0), travelled};
        }
        const Eigen::Vector3d centre = ws.X_WL(body.link) * body.centre_L;
        for (std::size_t o = 0; o < obstacles.size(); ++o) {
          const geometry::MeshBvh* object = obstacles[o];
          Last& last = last_obstacle[body.id * targets + o];
          if (skip(last, 1.0, out.obstacle)) continue;
          // Broad phase: farther than the report limit needs no exact distance.
          const double apart = object->localBounds().exteriorDistance(centre) - body.radius;
          if (apart >= options.report_limit_m) {
            note(out.obstacle, options.report_limit_m, t, *body.name, object->name());
            last = {apart, travelled};
            continue;
          }
          const auto r = geometry::meshDistance(*body.mesh, X, *object,
                                                Eigen::Isometry3d::Identity(), bounded);
          note(out.obstacle, r.distance, t, *body.name, object->name());
          if (r.in_collision) fail(t, *body.name, object->name());
          last = {r.distance, travelled};
        }
      }
    }
    for (const auto& [link_a, link_b, arm_only] : pairs) {
      MeshClearance& category = arm_only ? out.arm : out.self;
      const auto a = static_cast<std::size_t>(link_a);
      const auto b = static_cast<std::size_t>(link_b);
      if (!link_moves[a] && !link_moves[b]) continue;
      for (const Body& body_a : bodies[a]) {
        for (const Body& body_b : bodies[b]) {
          Last& last = last_pair[body_a.id * body_count + body_b.id];
          if (skip(last, 2.0, category)) continue;
          const double apart =
              (ws.X_WL(link_a) * body_a.centre_L - ws.X_WL(link_b) * body_b.centre_L).norm() -
              body_a.radius - body_b.radius;
          if (apart >= options.report_limit_m) {
            note(category, options.report_limit_m, t, *body_a.name, *body_b.name);
            last = {apart, travelled};
            continue;
          }
          const auto r =
              geometry::meshDistance(*body_a.mesh, ws.X_WL(link_a) * body_a.X_LB, *body_b.mesh,
                                     ws.X_WL(link_b) * body_b.X_LB, bounded);
          note(category, r.distance, t, *body_a.name, *body_b.name);
          if (r.in_collision) fail(t, *body_a.name, *body_b.name);
          last = {r.distance, travelled};
        }
      }
    }
  };
  for (std::size_t k = 0; k < samples.size(); ++k) {
    if (k == 0) {
      check(samples[0].q, samples[0].t);
      continue;
    }
    const Eigen::VectorXd delta = samples[k].q - samples[k - 1].q;
    double motion = 0.0;  // bound on the largest point motion between the two samples
    for (int q = 0; q < model.dof(); ++q) {
      motion += std::abs(delta[q]) * reach[static_cast<std::size_t>(q)];
    }
    const int steps = std::max(1, static_cast<int>(std::ceil(motion / options.max_step_m)));
    for (int s = 1; s <= steps; ++s) {
      const double f = static_cast<double>(s) / steps;
      travelled += motion / steps;
      check(samples[k - 1].q + f * delta, samples[k - 1].t + f * (samples[k].t - samples[k - 1].t));
    }
  }

  // Limits at every sample (what the controller receives).
  for (const TimedSample& s : samples) {
    for (int q = 0; q < model.dof() && out.within_limits; ++q) {
      const robot::Joint& joint = model.actuatedJoint(q);
      const double slack = 1.0 + options.limit_tolerance;
      std::ostringstream text;
      text << "t = " << s.t << " s: " << joint.name << ' ';
      if (s.q[q] < joint.limits.lower - 1e-9 || s.q[q] > joint.limits.upper + 1e-9) {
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
  return out;
}

}  // namespace cast::planning
