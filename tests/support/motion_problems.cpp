#include "support/motion_problems.hpp"

#include "cast/robot/kinematics.hpp"
#include "cast/robot/robot_spheres.hpp"
#include "support/collision_fixture.hpp"
#include "support/meshes.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>

namespace cast::testing {

// ---------------------------------------------------------------------------------------------
// The independent dense mesh check.

namespace {

// The group whose joint moves `link` last (the nearest supporting joint), or -1.
int groupOfLink(const robot::RobotModel& model, int link) {
  const int joint = model.supportingJoints(link).back();
  for (std::size_t g = 0; g < model.groups().size(); ++g) {
    const std::vector<int>& q = model.groups()[g].q_indices;
    if (std::find(q.begin(), q.end(), joint) != q.end()) return static_cast<int>(g);
  }
  return -1;
}

bool revolute(const robot::Joint& joint) {
  return joint.type == robot::JointType::kRevolute || joint.type == robot::JointType::kContinuous;
}

}  // namespace

DenseMeshCheck::DenseMeshCheck(std::shared_ptr<const robot::RobotModel> robot,
                               const std::vector<NamedMesh>& obstacles, double max_step_m)
    : robot_(std::move(robot)), max_step_m_(max_step_m) {
  if (!(max_step_m > 0.0)) {
    std::ostringstream message;
    message << "DenseMeshCheck: max_step_m must be > 0, got " << max_step_m;
    throw std::invalid_argument(message.str());
  }
  const robot::RobotModel& model = *robot_;
  std::vector<double> extent(model.links().size(), 0.0);  // farthest mesh point from the origin
  for (int l = 0; l < static_cast<int>(model.links().size()); ++l) {
    const robot::Link& link = model.links()[l];
    // Links without an actuated joint above them never move: they are part of the cell.
    if (link.collision_meshes.empty() || model.supportingJoints(l).empty()) continue;
    const geometry::TriangleMesh mesh = robot::linkCollisionMesh(model, l);
    const Eigen::Vector3d centre_L = geometry::bounds(mesh).center();
    double radius = 0.0;
    for (const Eigen::Vector3d& v : mesh.vertices) {
      radius = std::max(radius, (v - centre_L).norm());
      extent[l] = std::max(extent[l], v.norm());
    }
    bodies_.push_back({l, groupOfLink(model, l), link.name, geometry::MeshBvh(mesh, link.name),
                       centre_L, radius});
  }
  for (const auto& [name, mesh] : obstacles) {
    obstacles_.push_back({name, geometry::MeshBvh(mesh, name), geometry::bounds(mesh)});
  }
  // R: from each body's link up to the root, the offsets between the link and each revolute
  // joint above it (a prismatic joint adds its travel) plus the link's extent.
  for (const Body& body : bodies_) {
    double offsets = 0.0;
    for (int l = body.link; model.links()[l].parent_joint >= 0;) {
      const robot::Joint& joint = model.joints()[model.links()[l].parent_joint];
      if (revolute(joint))
        revolute_lever_m_ = std::max(revolute_lever_m_, offsets + extent[body.link]);
      offsets += joint.X_PJ.translation().norm();
      if (joint.type == robot::JointType::kPrismatic) {
        offsets += std::max(std::abs(joint.limits.lower), std::abs(joint.limits.upper));
      }
      l = joint.parent_link;
    }
  }
  levers_.resize(model.dof());
  for (int j = 0; j < model.dof(); ++j) {
    levers_[j] = revolute(model.actuatedJoint(j)) ? revolute_lever_m_ : 1.0;
  }
}

std::string DenseMeshCheck::contactAt(const Eigen::VectorXd& q) const {
  robot::KinematicsWorkspace ws(*robot_);
  return contactAt(q, ws);
}

std::string DenseMeshCheck::contactAt(const Eigen::VectorXd& q,
                                      robot::KinematicsWorkspace& ws) const {
  robot::forwardKinematics(*robot_, ws, q);
  geometry::DistanceOptions contact_only;  // all that matters here is whether they touch
  contact_only.distance_bound = 0.005;
  for (const Body& body : bodies_) {
    const Eigen::Isometry3d& X_WL = ws.X_WL(body.link);
    const Eigen::Vector3d centre_W = X_WL * body.centre_L;
    if (centre_W.z() <= body.radius &&
        geometry::planeDistance(body.mesh, X_WL, geometry::Plane::floor()).in_collision()) {
      return body.name + " / floor";
    }
    for (const Obstacle& obstacle : obstacles_) {
      if (obstacle.box_W.exteriorDistance(centre_W) > body.radius) continue;
      if (geometry::meshDistance(body.mesh, X_WL, obstacle.mesh, Eigen::Isometry3d::Identity(),
                                 contact_only)
              .in_collision) {
        return body.name + " / " + obstacle.name;
      }
    }
  }
  for (std::size_t a = 0; a < bodies_.size(); ++a) {
    for (std::size_t b = a + 1; b < bodies_.size(); ++b) {
      const Body& A = bodies_[a];
      const Body& B = bodies_[b];
      if (A.group == B.group) continue;
      const Eigen::Isometry3d& X_WA = ws.X_WL(A.link);
      const Eigen::Isometry3d& X_WB = ws.X_WL(B.link);
      if ((X_WA * A.centre_L - X_WB * B.centre_L).norm() > A.radius + B.radius) continue;
      if (geometry::meshDistance(A.mesh, X_WA, B.mesh, X_WB, contact_only).in_collision) {
        return A.name + " / " + B.name;
      }
    }
  }
  return "";
}

std::string DenseMeshCheck::firstContact(const planning::TimedTrajectory& trajectory) const {
  robot::KinematicsWorkspace ws(*robot_);
  const auto at = [](double t, const std::string& contact) {
    char time[32];
    std::snprintf(time, sizeof time, "t = %.2f s: ", t);
    return time + contact;
  };
  const auto& samples = trajectory.samples;
  if (samples.empty()) return "";
  if (std::string contact = contactAt(samples.front().q, ws); !contact.empty()) {
    return at(samples.front().t, contact);
  }
  Eigen::VectorXd q(robot_->dof());
  for (std::size_t k = 1; k < samples.size(); ++k) {
    const Eigen::VectorXd delta = samples[k].q - samples[k - 1].q;
    const double travel_m = levers_.dot(delta.cwiseAbs());
    const int steps = std::max(1, static_cast<int>(std::ceil(travel_m / max_step_m_)));
    for (int s = 1; s <= steps; ++s) {
      const double f = static_cast<double>(s) / steps;
      q = samples[k - 1].q + f * delta;
      if (std::string contact = contactAt(q, ws); !contact.empty()) {
        return at(samples[k - 1].t + f * (samples[k].t - samples[k - 1].t), contact);
      }
    }
  }
  return "";
}

// ---------------------------------------------------------------------------------------------
// Scenes.

namespace {

constexpr double kFieldCellM = 0.03;
constexpr double kRegionMarginM = 0.3;
constexpr double kRegionTopM = 3.0;
constexpr std::size_t kMaxFieldNodes = 10'000'000;
// Where furniture stands: clear of the cell's ends, so that every bridge can also park beyond it.
const Eigen::AlignedBox2d kObstacleArea(Eigen::Vector2d(2.5, 0.5), Eigen::Vector2d(11.5, 6.8));

double uniform(std::mt19937& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

int uniformInt(std::mt19937& rng, int lo, int hi) {
  return std::uniform_int_distribution<int>(lo, hi)(rng);
}

bool coin(std::mt19937& rng) {
  return uniformInt(rng, 0, 1) == 1;
}

double randomSide(std::mt19937& rng) {
  return coin(rng) ? 1.0 : -1.0;
}

void appendBox(geometry::TriangleMesh& mesh, const Eigen::Vector3d& size,
               const Eigen::Vector3d& centre) {
  const geometry::TriangleMesh box = placedBox(size, centre);
  const int offset = static_cast<int>(mesh.vertices.size());
  mesh.vertices.insert(mesh.vertices.end(), box.vertices.begin(), box.vertices.end());
  for (const auto& t : box.triangles) {
    mesh.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  }
}

// A quarter-turn yaw about z followed by a translation: maps boxes to boxes.
Eigen::Isometry3d quarterTurns(int turns, const Eigen::Vector2d& centre) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translate(Eigen::Vector3d(centre.x(), centre.y(), 0.0));
  X.rotate(Eigen::AngleAxisd(turns * std::numbers::pi / 2, Eigen::Vector3d::UnitZ()));
  return X;
}

// A scene as its generator leaves it: obstacles, reach targets and the floor space taken.
struct SceneDraft {
  std::vector<NamedMesh> obstacles;
  std::vector<ReachTarget> targets;
  std::vector<Eigen::AlignedBox2d> footprints;

  // A centre in the obstacle area for a footprint of `size` (x, y) at least `gap` from every
  // footprint taken so far, which it then takes; nullopt when 200 tries find none.
  std::optional<Eigen::Vector2d> place(std::mt19937& rng, const Eigen::Vector2d& size, double gap) {
    for (int attempt = 0; attempt < 200; ++attempt) {
      const Eigen::Vector2d centre(uniform(rng, kObstacleArea.min().x() + size.x() / 2,
                                           kObstacleArea.max().x() - size.x() / 2),
                                   uniform(rng, kObstacleArea.min().y() + size.y() / 2,
                                           kObstacleArea.max().y() - size.y() / 2));
      const Eigen::AlignedBox2d footprint(centre - size / 2, centre + size / 2);
      const bool apart = std::none_of(footprints.begin(), footprints.end(), [&](const auto& other) {
        return other.exteriorDistance(footprint) < gap;
      });
      if (!apart) continue;
      footprints.push_back(footprint);
      return centre;
    }
    return std::nullopt;
  }

  // A target with the TCP a random 0.04-0.25 m before surface point p_W along approach z_W.
  void approach(std::mt19937& rng, const Eigen::Vector3d& p_W, const Eigen::Vector3d& z_W) {
    targets.push_back({p_W - uniform(rng, 0.04, 0.25) * z_W, z_W});
  }

  // Placed by X_WL: obstacle `name` built in a local frame, its targets likewise.
  void add(const std::string& name, const geometry::TriangleMesh& mesh_L,
           const std::vector<ReachTarget>& targets_L, const Eigen::Isometry3d& X_WL) {
    obstacles.push_back({name, geometry::transformed(mesh_L, X_WL)});
    for (const ReachTarget& t : targets_L) {
      targets.push_back({X_WL * t.p_WT, X_WL.linear() * t.z_WT});
    }
  }
};

const Eigen::Vector3d kDown = -Eigen::Vector3d::UnitZ();

void tables(std::mt19937& rng, SceneDraft& scene) {
  constexpr double kTop = 0.04, kLeg = 0.06;
  const int count = uniformInt(rng, 2, 3);
  for (int t = 1; t <= count; ++t) {
    const double length = uniform(rng, 1.2, 2.4), width = uniform(rng, 0.7, 1.2);
    const double height = uniform(rng, 0.72, 0.95);
    const bool along_x = coin(rng);
    const Eigen::Vector2d size =
        along_x ? Eigen::Vector2d(length, width) : Eigen::Vector2d(width, length);
    const std::optional<Eigen::Vector2d> c = scene.place(rng, size, 1.0);
    if (!c) continue;
    const std::string name = "table_" + std::to_string(t);
    geometry::TriangleMesh table;
    appendBox(table, {size.x(), size.y(), kTop}, {c->x(), c->y(), height - kTop / 2});
    for (double sx : {-1.0, 1.0}) {
      for (double sy : {-1.0, 1.0}) {
        appendBox(table, {kLeg, kLeg, height - kTop},
                  {c->x() + sx * (size.x() / 2 - 0.08), c->y() + sy * (size.y() / 2 - 0.08),
                   (height - kTop) / 2});
      }
    }
    scene.obstacles.push_back({name, table});
    for (int k = 0; k < 3; ++k) {
      scene.approach(rng,
                     {c->x() + uniform(rng, -0.4, 0.4) * size.x(),
                      c->y() + uniform(rng, -0.4, 0.4) * size.y(), height},
                     kDown);
    }
    // Timber parts lying along the table.
    const Eigen::Vector2d along = along_x ? Eigen::Vector2d::UnitX() : Eigen::Vector2d::UnitY();
    const Eigen::Vector2d across = along_x ? Eigen::Vector2d::UnitY() : Eigen::Vector2d::UnitX();
    const int parts = uniformInt(rng, 1, 3);
    for (int p = 1; p <= parts; ++p) {
      const double part_length = uniform(rng, 0.3, std::min(1.2, length - 0.2));
      const double part_width = uniform(rng, 0.06, 0.14), part_height = uniform(rng, 0.06, 0.14);
      const Eigen::Vector2d centre =
          *c + along * uniform(rng, -0.5, 0.5) * (length - part_length - 0.1) +
          across * uniform(rng, -0.5, 0.5) * (width - part_width - 0.1);
      const Eigen::Vector2d part_size = along * part_length + across * part_width;
      scene.obstacles.push_back({name + "_part_" + std::to_string(p),
                                 placedBox({part_size.x(), part_size.y(), part_height},
                                           {centre.x(), centre.y(), height + part_height / 2})});
      for (int k = 0; k < 2; ++k) {
        const Eigen::Vector2d on = centre + along * uniform(rng, -0.4, 0.4) * part_length;
        scene.approach(rng, {on.x(), on.y(), height + part_height}, kDown);
      }
    }
  }
}

// Racks built with their width along x, open towards -y, back panel at +y; turned by a random
// quarter turn.
void shelves(std::mt19937& rng, SceneDraft& scene) {
  constexpr double kSide = 0.04, kBack = 0.02, kBoard = 0.03;
  const int count = uniformInt(rng, 2, 3);
  for (int r = 1; r <= count; ++r) {
    const double width = uniform(rng, 1.2, 2.0), depth = uniform(rng, 0.4, 0.6);
    const double height = uniform(rng, 1.5, 2.1);
    const int boards = uniformInt(rng, 3, 5);
    const int turns = uniformInt(rng, 0, 3);
    const Eigen::Vector2d size =
        turns % 2 == 0 ? Eigen::Vector2d(width, depth) : Eigen::Vector2d(depth, width);
    const std::optional<Eigen::Vector2d> c = scene.place(rng, size, 1.2);
    if (!c) continue;
    geometry::TriangleMesh rack;
    std::vector<ReachTarget> targets;
    for (double side : {-1.0, 1.0}) {
      appendBox(rack, {kSide, depth, height}, {side * (width - kSide) / 2, 0.0, height / 2});
    }
    appendBox(rack, {width - 2 * kSide, kBack, height}, {0.0, (depth - kBack) / 2, height / 2});
    const double bottom = uniform(rng, 0.1, 0.3);
    const double spacing = (height - kBoard - bottom) / (boards - 1);
    for (int b = 0; b < boards; ++b) {
      const double z = bottom + b * spacing + kBoard / 2;
      appendBox(rack, {width - 2 * kSide, depth - kBack, kBoard}, {0.0, -kBack / 2, z});
      if (b + 1 == boards) break;
      // Into the compartment above this board, towards the back panel.
      for (int k = 0; k < 2; ++k) {
        const double inset = uniform(rng, 0.04, 0.3);  // TCP before the back panel
        targets.push_back(
            {{uniform(rng, -0.5, 0.5) * (width - 0.5), depth / 2 - kBack - inset, z + spacing / 2},
             Eigen::Vector3d::UnitY()});
      }
    }
    targets.push_back(
        {{uniform(rng, -0.4, 0.4) * width, 0.0, height + uniform(rng, 0.04, 0.25)}, kDown});
    scene.add("shelf_" + std::to_string(r), rack, targets, quarterTurns(turns, *c));
  }
}

// Frames built across x (posts at +-x, the opening in the plane y = 0); turned by 0 or a
// quarter turn.
void portals(std::mt19937& rng, SceneDraft& scene) {
  const int count = uniformInt(rng, 2, 3);
  for (int p = 1; p <= count; ++p) {
    const double opening = uniform(rng, 1.6, 3.0), clear = uniform(rng, 1.6, 2.3);
    const double post = uniform(rng, 0.15, 0.25), lintel = uniform(rng, 0.2, 0.3);
    const int turns = uniformInt(rng, 0, 1);
    const double span = opening + 2 * post;
    const Eigen::Vector2d size =
        turns == 0 ? Eigen::Vector2d(span, post) : Eigen::Vector2d(post, span);
    const std::optional<Eigen::Vector2d> c = scene.place(rng, size, 1.5);
    if (!c) continue;
    geometry::TriangleMesh frame;
    for (double side : {-1.0, 1.0}) {
      appendBox(frame, {post, post, clear}, {side * (opening + post) / 2, 0.0, clear / 2});
    }
    appendBox(frame, {span, post, lintel}, {0.0, 0.0, clear + lintel / 2});
    std::vector<ReachTarget> targets;
    for (int k = 0; k < 3; ++k) {  // reaching through the opening, from either side
      targets.push_back({{uniform(rng, -0.5, 0.5) * (opening - 0.6), uniform(rng, -0.2, 0.2),
                          uniform(rng, 0.5, clear - 0.35)},
                         randomSide(rng) * Eigen::Vector3d::UnitY()});
    }
    targets.push_back(
        {{uniform(rng, -0.5, 0.5) * opening, 0.0, clear + lintel + uniform(rng, 0.04, 0.25)},
         kDown});
    scene.add("portal_" + std::to_string(p), frame, targets, quarterTurns(turns, *c));
  }
}

// One wall across the cell (along y) with one or two openings; its segments are the obstacles.
void wall(std::mt19937& rng, SceneDraft& scene) {
  const double x = uniform(rng, 6.0, 8.0), thickness = uniform(rng, 0.1, 0.2);
  const double height = uniform(rng, 1.2, 2.2);
  constexpr double kFrom = 0.0, kTo = 7.3;
  // Openings [y0, y1]: one anywhere, or one in each half of the wall.
  std::vector<std::pair<double, double>> openings;
  const int count = uniformInt(rng, 1, 2);
  for (int o = 0; o < count; ++o) {
    const double width = uniform(rng, 1.2, 2.0);
    const double lo = kFrom + 0.5 + o * (kTo - kFrom) / count;
    const double hi = kFrom + (o + 1) * (kTo - kFrom) / count - 0.5 - width;
    const double y0 = uniform(rng, lo, std::max(lo, hi));
    openings.push_back({y0, y0 + width});
  }
  double from = kFrom;
  int segment = 0;
  for (std::size_t o = 0; o <= openings.size(); ++o) {
    const double to = o < openings.size() ? openings[o].first : kTo;
    const double length = to - from;
    scene.obstacles.push_back(
        {"wall_" + std::to_string(++segment),
         placedBox({thickness, length, height}, {x, from + length / 2, height / 2})});
    for (int k = 0; k < 2; ++k) {
      const double y = uniform(rng, from + 0.1, to - 0.1);
      scene.approach(rng, {x, y, height}, kDown);
      const double side = randomSide(rng);  // towards a face from its side
      scene.approach(rng, {x + side * thickness / 2, y, uniform(rng, 0.3, height - 0.2)},
                     -side * Eigen::Vector3d::UnitX());
    }
    if (o < openings.size()) from = openings[o].second;
  }
  for (const auto& [y0, y1] : openings) {
    for (int k = 0; k < 3; ++k) {
      scene.targets.push_back({{x + uniform(rng, -0.3, 0.3), uniform(rng, y0 + 0.35, y1 - 0.35),
                                uniform(rng, 0.4, 1.4)},
                               randomSide(rng) * Eigen::Vector3d::UnitX()});
    }
  }
}

// Building columns on a grid (spacing 3.0-4.5 m along x, 2.5-4.0 m along y, randomly offset),
// each grid point taken with probability 0.75.
void pillars(std::mt19937& rng, SceneDraft& scene) {
  const Eigen::Vector2d spacing(uniform(rng, 3.0, 4.5), uniform(rng, 2.5, 4.0));
  const Eigen::Vector2d size = Eigen::Vector2d::Constant(uniform(rng, 0.3, 0.5));
  const double height = uniform(rng, 4.0, 4.5);  // below the gantry carts (z 4.9)
  const Eigen::Vector2d first =
      kObstacleArea.min() + size / 2 +
      spacing.cwiseProduct(Eigen::Vector2d(uniform(rng, 0.0, 0.5), uniform(rng, 0.0, 0.5)));
  const Eigen::Vector2d last = kObstacleArea.max() - size / 2;
  const auto count = [&](int axis) {  // grid lines from first to last
    return static_cast<int>(std::floor((last[axis] - first[axis]) / spacing[axis])) + 1;
  };
  int pillar = 0;
  for (int i = 0; i < count(0); ++i) {
    for (int j = 0; j < count(1); ++j) {
      const double x = first.x() + i * spacing.x(), y = first.y() + j * spacing.y();
      if (uniform(rng, 0.0, 1.0) >= 0.75) continue;
      scene.obstacles.push_back({"pillar_" + std::to_string(++pillar),
                                 placedBox({size.x(), size.y(), height}, {x, y, height / 2})});
      for (int k = 0; k < 2; ++k) {  // beside a face normal to x or to y
        const int axis = uniformInt(rng, 0, 1);
        const double side = randomSide(rng);
        Eigen::Vector3d p_W(x, y, uniform(rng, 0.4, 2.2));
        p_W[axis] += side * size[axis] / 2;
        p_W[1 - axis] += uniform(rng, -0.4, 0.4) * size[1 - axis];
        scene.approach(rng, p_W, -side * Eigen::Vector3d::Unit(axis));
      }
    }
  }
}

void clutter(std::mt19937& rng, SceneDraft& scene) {
  const int count = uniformInt(rng, 12, 24);
  int crate = 0;
  for (int n = 0; n < count; ++n) {
    const Eigen::Vector2d size(uniform(rng, 0.25, 0.8), uniform(rng, 0.25, 0.8));
    double top = uniform(rng, 0.2, 1.0);
    const std::optional<Eigen::Vector2d> c = scene.place(rng, size, 0.15);
    if (!c) continue;
    scene.obstacles.push_back({"crate_" + std::to_string(++crate),
                               placedBox({size.x(), size.y(), top}, {c->x(), c->y(), top / 2})});
    if (uniform(rng, 0.0, 1.0) < 0.3) {  // a smaller crate stacked on it
      const Eigen::Vector2d upper(uniform(rng, 0.2, size.x()), uniform(rng, 0.2, size.y()));
      const double height = uniform(rng, 0.2, 0.5);
      const Eigen::Vector2d shift =
          (size - upper)
              .cwiseProduct(Eigen::Vector2d(uniform(rng, -0.5, 0.5), uniform(rng, -0.5, 0.5)));
      scene.obstacles.push_back(
          {"crate_" + std::to_string(++crate),
           placedBox({upper.x(), upper.y(), height},
                     {c->x() + shift.x(), c->y() + shift.y(), top + height / 2})});
      top += height;
    }
    scene.approach(rng, {c->x(), c->y(), top}, kDown);
    if (coin(rng)) {
      const int axis = uniformInt(rng, 0, 1);
      const double side = randomSide(rng);
      Eigen::Vector3d p_W(c->x(), c->y(), uniform(rng, 0.1, 0.9) * top);
      p_W[axis] += side * size[axis] / 2;
      scene.approach(rng, p_W, -side * Eigen::Vector3d::Unit(axis));
    }
  }
}

using SceneGenerator = std::function<void(std::mt19937&, SceneDraft&)>;

const std::vector<std::pair<std::string, SceneGenerator>>& generators() {
  static const std::vector<std::pair<std::string, SceneGenerator>> all = {
      {"tables", tables}, {"shelves", shelves}, {"portals", portals},
      {"wall", wall},     {"pillars", pillars}, {"clutter", clutter}};
  return all;
}

const std::shared_ptr<const planning::MeshCertifier>& barLabCertifier() {
  static const auto certifier = std::make_shared<const planning::MeshCertifier>(barLab());
  return certifier;
}

ProblemScene buildScene(std::string name, const SceneGenerator& generate, std::mt19937& rng) {
  SceneDraft draft;
  generate(rng, draft);
  ProblemScene scene;
  scene.name = std::move(name);
  scene.obstacles = std::move(draft.obstacles);
  scene.targets = std::move(draft.targets);
  for (const auto& [id, mesh] : scene.obstacles) scene.region.extend(geometry::bounds(mesh));
  scene.region.min() -= Eigen::Vector3d(kRegionMarginM, kRegionMarginM, 0.0);
  scene.region.max() += Eigen::Vector3d::Constant(kRegionMarginM);
  scene.region.min().z() = 0.0;
  scene.region.max().z() = std::min(scene.region.max().z(), kRegionTopM);

  std::vector<planning::WorkspaceObject> objects;
  for (const auto& [id, mesh] : scene.obstacles) objects.push_back({id, mesh});
  planning::WorkspaceOptions options;
  options.field.cell_m = kFieldCellM;
  options.field.region = scene.region;
  options.field.max_nodes = kMaxFieldNodes;
  options.certifier = barLabCertifier();
  scene.workspace = std::make_unique<planning::Workspace>(barLab(), barLabSpheres(), barLabPairs(),
                                                          std::move(objects), options);
  scene.whole_robot = scene.workspace->motionScene({}, {"robot1", "robot2"}, {});
  scene.check = std::make_unique<DenseMeshCheck>(barLab(), scene.obstacles);
  return scene;
}

// ---------------------------------------------------------------------------------------------
// Problems.

constexpr double kBridgeGapM = 1.5;  // bridge2 at least this far beyond bridge1
constexpr double kLongMoveM = 4.0;   // a long gantry move: some bridge travels farther
constexpr double kReachShare = 0.6;  // the share of arm ends that are reach configurations
constexpr int kMaxDraws = 3000;
// The arm hanging with its tool pointing down (joints 2 + 3 + 5 = -pi/2).
constexpr std::array<double, 6> kHanging = {0.0, 0.3, -0.4, 0.0, -1.4708, 0.0};

int bridgeOf(const robot::Group& group) {
  return group.q_indices[0];
}

// Damped least squares on the 6-D TCP pose error over the joints of `group` (the others fixed),
// clamped to the joint limits. True once within 2 mm and 0.01 rad of X_WT. Not the planner's IK:
// the problems must not depend on the code they benchmark.
bool reachTcp(const robot::RobotModel& model, robot::KinematicsWorkspace& ws,
              const robot::Tool& tool, const robot::Group& group, const Eigen::Isometry3d& X_WT,
              Eigen::VectorXd& q) {
  constexpr int kIterations = 150;
  constexpr double kDamping = 0.05, kMaxStep = 0.3;
  const Eigen::VectorXd lower = model.lowerLimits(), upper = model.upperLimits();
  const auto n = static_cast<Eigen::Index>(group.q_indices.size());
  Eigen::Matrix<double, 6, Eigen::Dynamic> J_WL(6, model.dof());
  Eigen::Matrix<double, 6, Eigen::Dynamic> J_WT(6, n);  // [angular; TCP linear], group columns
  for (int iteration = 0; iteration < kIterations; ++iteration) {
    robot::forwardKinematics(model, ws, q);
    const Eigen::Isometry3d& X_WL = ws.X_WL(tool.link);
    const Eigen::Isometry3d X_WT_now = X_WL * tool.X_LT;
    const Eigen::AngleAxisd turn(X_WT.linear() * X_WT_now.linear().transpose());
    Eigen::Matrix<double, 6, 1> error;
    error << turn.angle() * turn.axis(), X_WT.translation() - X_WT_now.translation();
    if (error.head<3>().norm() < 0.01 && error.tail<3>().norm() < 0.002) return true;
    robot::frameJacobian(model, ws, tool.link, J_WL);
    const Eigen::Vector3d p_LT_W = X_WT_now.translation() - X_WL.translation();
    for (Eigen::Index c = 0; c < n; ++c) {
      const auto column = J_WL.col(group.q_indices[c]);
      J_WT.col(c) << column.head<3>(), column.tail<3>() + column.head<3>().cross(p_LT_W);
    }
    const Eigen::Matrix<double, 6, 6> damped =
        J_WT * J_WT.transpose() + kDamping * kDamping * Eigen::Matrix<double, 6, 6>::Identity();
    const Eigen::VectorXd step = J_WT.transpose() * damped.ldlt().solve(error);
    const double scale = std::min(1.0, kMaxStep / step.cwiseAbs().maxCoeff());
    for (Eigen::Index c = 0; c < n; ++c) {
      const int j = group.q_indices[c];
      q[j] = std::clamp(q[j] + scale * step[c], lower[j], upper[j]);
    }
  }
  return false;
}

// Draws the configurations of one problem's arms in one scene.
class ArmSampler {
 public:
  ArmSampler(const ProblemScene& scene, std::mt19937& rng)
      : scene_(scene), model_(scene.workspace->robot()), ws_(model_), rng_(rng) {}

  // Sets the joints of `group` in q to a reach configuration (when `reach` and the scene has
  // targets) or a random one, with its bridge in [x_lo, x_hi]. False when the draw misses (the
  // TCP pose was not reached, or the bridge is out of range); q may then be changed.
  bool draw(const robot::Group& group, bool reach, double x_lo, double x_hi, Eigen::VectorXd& q) {
    if (x_lo > x_hi) return false;
    if (!reach || scene_.targets.empty()) {
      hangingArm(group, 0.8, q);
      const robot::JointLimits& y = model_.actuatedJoint(group.q_indices[1]).limits;
      const robot::JointLimits& z = model_.actuatedJoint(group.q_indices[2]).limits;
      q[bridgeOf(group)] = uniform(rng_, x_lo, x_hi);
      q[group.q_indices[1]] = uniform(rng_, y.lower, y.upper);
      q[group.q_indices[2]] = uniform(rng_, z.lower, z.upper);
      return true;
    }
    const ReachTarget& target = scene_.targets[static_cast<std::size_t>(
        uniformInt(rng_, 0, static_cast<int>(scene_.targets.size()) - 1))];
    const Eigen::Isometry3d X_WT = tcpPose(target);
    // Seed: an arm pose with its gantry placed so that its TCP lands on the target.
    hangingArm(group, 0.4, q);
    for (int axis = 0; axis < 3; ++axis) q[group.q_indices[axis]] = 0.0;
    const robot::Tool& tool = *model_.findToolOfGroup(group.name);
    robot::forwardKinematics(model_, ws_, q);
    const Eigen::Vector3d p_WT_zero = (ws_.X_WL(tool.link) * tool.X_LT).translation();
    for (int axis = 0; axis < 3; ++axis) {
      const int j = group.q_indices[axis];
      const robot::JointLimits& limits = model_.actuatedJoint(j).limits;
      q[j] = std::clamp(X_WT.translation()[axis] - p_WT_zero[axis], limits.lower, limits.upper);
    }
    return reachTcp(model_, ws_, tool, group, X_WT, q) && q[bridgeOf(group)] >= x_lo &&
           q[bridgeOf(group)] <= x_hi;
  }

 private:
  // The arm joints of `group` around the hanging pose: joint 1 anywhere, the others within
  // +-spread (rad) of it.
  void hangingArm(const robot::Group& group, double spread, Eigen::VectorXd& q) {
    for (int a = 0; a < 6; ++a) {
      const int j = group.q_indices[static_cast<std::size_t>(3 + a)];
      const robot::JointLimits& limits = model_.actuatedJoint(j).limits;
      const double value =
          a == 0 ? uniform(rng_, limits.lower, limits.upper)
                 : kHanging[static_cast<std::size_t>(a)] + uniform(rng_, -spread, spread);
      q[j] = std::clamp(value, limits.lower, limits.upper);
    }
  }

  // The target's TCP position and approach, with a random turn about the approach.
  Eigen::Isometry3d tcpPose(const ReachTarget& target) {
    const Eigen::Vector3d& z = target.z_WT;
    const Eigen::Vector3d any =
        std::abs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    const Eigen::Vector3d x =
        Eigen::AngleAxisd(uniform(rng_, -std::numbers::pi, std::numbers::pi), z) *
        z.cross(any).normalized();
    Eigen::Isometry3d X_WT = Eigen::Isometry3d::Identity();
    X_WT.linear() << x, z.cross(x), z;
    X_WT.translation() = target.p_WT;
    return X_WT;
  }

  const ProblemScene& scene_;
  const robot::RobotModel& model_;
  robot::KinematicsWorkspace ws_;
  std::mt19937& rng_;
};

// Problem `index` of the family in `scene` (see the header for the pattern).
MotionProblem drawProblem(const ProblemScene& scene, std::size_t scene_index, int index,
                          std::mt19937& rng) {
  const robot::RobotModel& model = scene.workspace->robot();
  const robot::Group& robot1 = *model.findGroup("robot1");
  const robot::Group& robot2 = *model.findGroup("robot2");
  const int x1 = bridgeOf(robot1), x2 = bridgeOf(robot2);
  const double x1_max = model.actuatedJoint(x1).limits.upper;
  const double x2_max = model.actuatedJoint(x2).limits.upper;
  static const std::vector<std::string> kMoves[3] = {{"robot1"}, {"robot2"}, {"robot1", "robot2"}};
  MotionProblem problem;
  char suffix[16];
  std::snprintf(suffix, sizeof suffix, "/%02d", index);
  problem.name = scene.name + suffix;
  problem.scene = scene_index;
  problem.groups = kMoves[index % 3];
  const bool moves1 = problem.groups.front() == "robot1";
  const bool moves2 = problem.groups.back() == "robot2";
  const bool must_be_long = (index / 3) % 2 == 0;
  // The kind of each arm's start and goal, kept for 250 draws: redrawing only what failed keeps
  // the share of reach ends (which miss more often than random ones), and a new choice now and
  // then gets past kinds this scene cannot satisfy (two reach ends more than 4 m apart).
  std::array<bool, 2> reach_start{}, reach_goal{};
  ArmSampler sampler(scene, rng);
  for (int draw = 0; draw < kMaxDraws; ++draw) {
    if (draw % 250 == 0) {
      for (std::array<bool, 2>* kinds : {&reach_start, &reach_goal}) {
        for (bool& reach : *kinds) reach = uniform(rng, 0.0, 1.0) < kReachShare;
      }
    }
    Eigen::VectorXd start = Eigen::VectorXd::Zero(model.dof());
    if (!sampler.draw(robot1, reach_start[0], 0.0, x1_max, start) ||
        !sampler.draw(robot2, reach_start[1], start[x1] + kBridgeGapM, x2_max, start) ||
        !scene.valid(start)) {
      continue;
    }
    // robot1 first: when robot2 moves too, it is placed beyond robot1's goal.
    Eigen::VectorXd goal = start;
    const double x1_limit = moves2 ? x1_max : std::min(x1_max, goal[x2] - kBridgeGapM);
    const bool drawn =
        (!moves1 || sampler.draw(robot1, reach_goal[0], 0.0, x1_limit, goal)) &&
        (!moves2 || sampler.draw(robot2, reach_goal[1], goal[x1] + kBridgeGapM, x2_max, goal));
    if (!drawn) continue;
    const double travel = std::max(std::abs(goal[x1] - start[x1]), std::abs(goal[x2] - start[x2]));
    if ((must_be_long && travel <= kLongMoveM) || !scene.valid(goal)) continue;
    problem.start = std::move(start);
    problem.goal = std::move(goal);
    problem.long_move = travel > kLongMoveM;
    return problem;
  }
  throw std::runtime_error("generateFamily: no valid problem " + problem.name + " in " +
                           std::to_string(kMaxDraws) + " draws");
}

}  // namespace

bool ProblemScene::valid(const Eigen::VectorXd& q) const {
  const robot::RobotModel& model = workspace->robot();
  const int x1 = bridgeOf(*model.findGroup("robot1"));
  const int x2 = bridgeOf(*model.findGroup("robot2"));
  return model.withinLimits(q) && q[x2] >= q[x1] + kBridgeGapM &&
         planning::sphereStateValid(*whole_robot.robot, *whole_robot.field, q) &&
         whole_robot.certifier->armContact(q).empty() && check->contactAt(q).empty();
}

std::map<std::string, planning::GroupGoal> MotionProblem::groupGoals(
    const robot::RobotModel& model) const {
  std::map<std::string, planning::GroupGoal> goals;
  for (const std::string& group : groups) {
    const std::vector<int>& q = model.findGroup(group)->q_indices;
    Eigen::VectorXd values(static_cast<Eigen::Index>(q.size()));
    for (std::size_t i = 0; i < q.size(); ++i) values[static_cast<Eigen::Index>(i)] = goal[q[i]];
    goals[group] = planning::GroupGoal::toConfiguration(values);
  }
  return goals;
}

std::vector<int> MotionProblem::joints(const robot::RobotModel& model) const {
  std::vector<int> out;
  for (const std::string& group : groups) {
    const std::vector<int>& q = model.findGroup(group)->q_indices;
    out.insert(out.end(), q.begin(), q.end());
  }
  std::sort(out.begin(), out.end());
  return out;
}

const std::vector<std::string>& motionFamilies() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const auto& [name, generate] : generators()) out.push_back(name);
    return out;
  }();
  return names;
}

ProblemFamily generateFamily(const std::string& family, const ProblemOptions& options) {
  const auto& all = generators();
  const auto it = std::find_if(all.begin(), all.end(),
                               [&](const auto& entry) { return entry.first == family; });
  if (it == all.end()) {
    std::string known;
    for (const std::string& name : motionFamilies()) known += (known.empty() ? "" : ", ") + name;
    throw std::invalid_argument("generateFamily: unknown family '" + family +
                                "' (expected one of " + known + ")");
  }
  if (options.scenes < 1 || options.problems < 1) {
    throw std::invalid_argument("generateFamily: expected scenes >= 1 and problems >= 1, got " +
                                std::to_string(options.scenes) + " and " +
                                std::to_string(options.problems));
  }
  const auto family_index = static_cast<unsigned>(it - all.begin());
  ProblemFamily out;
  out.name = family;
  for (int s = 0; s < options.scenes; ++s) {
    std::seed_seq seed{options.seed, family_index, static_cast<unsigned>(s)};
    std::mt19937 rng(seed);
    out.scenes.push_back(buildScene(family + "_" + std::to_string(s), it->second, rng));
  }
  for (int k = 0; k < options.problems; ++k) {
    const auto scene = static_cast<std::size_t>(k % options.scenes);
    // One more word than a scene's seed: problem and scene streams never coincide.
    std::seed_seq seed{options.seed, family_index, static_cast<unsigned>(scene),
                       static_cast<unsigned>(k), 1u};
    std::mt19937 rng(seed);
    out.problems.push_back(drawProblem(out.scenes[scene], scene, k, rng));
  }
  return out;
}

}  // namespace cast::testing
