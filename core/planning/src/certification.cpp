#include "cast/planning/certification.hpp"

#include "cast/robot/robot_spheres.hpp"

#include <cmath>
#include <sstream>

namespace cast::planning {

MeshCertifier::MeshCertifier(
    std::shared_ptr<const costs::RobotCollisionModel> robot,
    const std::vector<std::pair<std::string, geometry::TriangleMesh>>& objects)
    : robot_(std::move(robot)) {
  const robot::RobotModel& model = robot_->robot();
  link_meshes_.resize(model.links().size());
  for (int link = 0; link < static_cast<int>(model.links().size()); ++link) {
    if (model.links()[link].collision_meshes.empty() || model.supportingJoints(link).empty()) {
      continue;
    }
    link_meshes_[link] = std::make_unique<geometry::MeshBvh>(robot::linkCollisionMesh(model, link),
                                                             model.links()[link].name);
    moving_links_.push_back(link);
  }
  for (const auto& [id, mesh] : objects)
    objects_.push_back(std::make_unique<geometry::MeshBvh>(mesh, id));
  // How far a robot point can be from a revolute joint's axis: along the tree from the joint,
  // the joint offsets plus the farthest vertex of a link from its own origin.
  std::vector<double> extent(model.links().size(), 0.0);  // mesh extent about the link origin
  for (int link : moving_links_) {
    const auto& box = link_meshes_[link]->localBounds();
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3d c((corner & 1) ? box.max().x() : box.min().x(),
                              (corner & 2) ? box.max().y() : box.min().y(),
                              (corner & 4) ? box.max().z() : box.min().z());
      extent[link] = std::max(extent[link], c.norm());
    }
  }
  reach_.assign(model.dof(), 1.0);  // prismatic joints: 1 m per m
  for (int q = 0; q < model.dof(); ++q) {
    const robot::Joint& joint = model.actuatedJoint(q);
    if (joint.type == robot::JointType::kPrismatic) continue;
    // Depth-first over the subtree of the joint's child link, with the distance travelled.
    double reach = 0.0;
    std::vector<std::pair<int, double>> stack{{joint.child_link, 0.0}};
    while (!stack.empty()) {
      const auto [link, travelled] = stack.back();
      stack.pop_back();
      reach = std::max(reach, travelled + extent[link]);
      for (const robot::Joint& child : model.joints()) {
        if (child.parent_link == link) {
          stack.emplace_back(child.child_link, travelled + child.X_PJ.translation().norm());
        }
      }
    }
    reach_[q] = reach;
  }
  // Broad phase: a bounding sphere of every moving link's mesh about its origin.
  bound_radius_ = extent;
}

Certificate MeshCertifier::certify(const TimedTrajectory& trajectory,
                                   const CertifyOptions& options) const {
  const robot::RobotModel& model = robot_->robot();
  Certificate out;
  robot::KinematicsWorkspace ws(model);
  geometry::DistanceOptions bounded;
  bounded.distance_bound = options.report_limit_m;
  auto note = [&](MeshClearance& best, double d, double t, int link, const std::string& other) {
    if (d < best.distance_m) best = {d, t, model.links()[link].name, other};
  };
  auto fail = [&](double t, int link, const std::string& other) {
    if (!out.collision_free) return;
    out.collision_free = false;
    std::ostringstream text;
    text << "t = " << t << " s: " << model.links()[link].name << " touches '" << other << "'";
    out.violation = text.str();
  };
  auto check = [&](const Eigen::VectorXd& q, double t) {
    ++out.configurations;
    robot::forwardKinematics(model, ws, q);
    for (int link : moving_links_) {
      const Eigen::Isometry3d& X = ws.X_WL(link);
      const auto floor = geometry::planeDistance(*link_meshes_[link], X, geometry::Plane::floor());
      note(out.obstacle, std::max(floor.signed_distance, 0.0), t, link, "floor");
      if (floor.in_collision()) fail(t, link, "floor");
      for (const auto& object : objects_) {
        // Broad phase: farther than the report limit needs no exact distance.
        if (object->localBounds().exteriorDistance(X.translation()) - bound_radius_[link] >=
            options.report_limit_m) {
          note(out.obstacle, options.report_limit_m, t, link, object->name());
          continue;
        }
        const auto r = geometry::meshDistance(*link_meshes_[link], X, *object,
                                              Eigen::Isometry3d::Identity(), bounded);
        note(out.obstacle, r.distance, t, link, object->name());
        if (r.in_collision) fail(t, link, object->name());
      }
    }
    for (const auto& pair : robot_->pairs()) {
      const auto r =
          geometry::meshDistance(*link_meshes_[pair.link_a], ws.X_WL(pair.link_a),
                                 *link_meshes_[pair.link_b], ws.X_WL(pair.link_b), bounded);
      note(out.self, r.distance, t, pair.link_a, model.links()[pair.link_b].name);
      if (r.in_collision) fail(t, pair.link_a, model.links()[pair.link_b].name);
    }
  };
  const auto& samples = trajectory.samples;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    if (k == 0) {
      check(samples[0].q, samples[0].t);
      continue;
    }
    const Eigen::VectorXd delta = samples[k].q - samples[k - 1].q;
    double motion = 0.0;  // bound on the largest point motion between the two samples
    for (int q = 0; q < model.dof(); ++q) motion += std::abs(delta[q]) * reach_[q];
    const int steps = std::max(1, static_cast<int>(std::ceil(motion / options.max_step_m)));
    for (int s = 1; s <= steps; ++s) {
      const double f = static_cast<double>(s) / steps;
      check(samples[k - 1].q + f * delta, samples[k - 1].t + f * (samples[k].t - samples[k - 1].t));
    }
  }
  return out;
}

}  // namespace cast::planning
