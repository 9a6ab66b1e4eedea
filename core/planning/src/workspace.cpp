#include "cast/planning/workspace.hpp"

#include "cast/robot/kinematics.hpp"

#include <algorithm>
#include <chrono>
#include <set>
#include <stdexcept>

namespace cast::planning {
namespace {

double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

bool sameSupport(const robot::RobotModel& model, int a, int b) {
  const auto sa = model.supportingJoints(a);
  const auto sb = model.supportingJoints(b);
  return std::equal(sa.begin(), sa.end(), sb.begin(), sb.end());
}

}  // namespace

Workspace::Workspace(std::shared_ptr<const robot::RobotModel> robot, robot::RobotSpheres spheres,
                     std::vector<std::pair<int, int>> pairs, std::vector<WorkspaceObject> objects,
                     WorkspaceOptions options, std::shared_ptr<const geometry::DistanceField> field)
    : robot_(std::move(robot)),
      spheres_(std::move(spheres)),
      pairs_(std::move(pairs)),
      options_(std::move(options)),
      certifier_(options_.certifier ? options_.certifier
                                    : std::make_shared<const MeshCertifier>(robot_)) {
  if (&certifier_->robot() != robot_.get()) {
    throw std::invalid_argument("workspace: the certifier is of another robot model");
  }
  std::vector<geometry::FieldObject> field_objects;
  for (WorkspaceObject& object : objects) {
    if (objects_.count(object.id) != 0) {
      throw std::invalid_argument("workspace: duplicate object id '" + object.id + "'");
    }
    trees_[object.id] = std::make_shared<const geometry::MeshBvh>(object.mesh_W, object.id);
    field_objects.push_back({object.id, object.mesh_W});
    const std::string id = object.id;
    objects_.emplace(id, std::move(object));
  }
  if (field != nullptr) {
    std::vector<std::string> ids;
    for (const auto& [id, object] : objects_) ids.push_back(id);
    std::vector<std::string> field_ids = field->objectIds();
    std::sort(field_ids.begin(), field_ids.end());
    if (field_ids != ids) {
      throw std::invalid_argument("workspace: the given field is of other objects");
    }
    field_ = std::move(field);
    return;
  }
  const auto start = std::chrono::steady_clock::now();
  field_ = std::make_shared<const geometry::DistanceField>(
      geometry::DistanceField::build(std::move(field_objects), options_.field));
  field_build_ms_ = msSince(start);
}

double Workspace::addObject(WorkspaceObject object) {
  if (objects_.count(object.id) != 0) {
    throw std::invalid_argument("workspace: object '" + object.id + "' is already in the scene");
  }
  // The tree first: it validates the mesh (finite, within the world bound) before the field
  // spends time on it.
  auto tree = std::make_shared<const geometry::MeshBvh>(object.mesh_W, object.id);
  const auto start = std::chrono::steady_clock::now();
  field_ = std::make_shared<const geometry::DistanceField>(
      field_->withObject({object.id, object.mesh_W}));
  const double ms = msSince(start);
  trees_[object.id] = std::move(tree);
  const std::string id = object.id;
  objects_.emplace(id, std::move(object));
  return ms;
}

double Workspace::removeObject(const std::string& id) {
  object(id);  // throws for an unknown id
  const auto start = std::chrono::steady_clock::now();
  field_ = std::make_shared<const geometry::DistanceField>(field_->withoutObject(id));
  const double ms = msSince(start);
  trees_.erase(id);
  objects_.erase(id);
  return ms;
}

const WorkspaceObject& Workspace::object(const std::string& id) const {
  const auto it = objects_.find(id);
  if (it == objects_.end()) throw std::invalid_argument("unknown object '" + id + "'");
  return it->second;
}

CarriedObject Workspace::pick(const std::string& id, const std::string& link,
                              const Eigen::VectorXd& q,
                              const std::optional<Eigen::Isometry3d>& X_LO) {
  const WorkspaceObject& source = object(id);
  const std::optional<int> link_index = robot_->findLink(link);
  if (!link_index) throw std::invalid_argument("unknown link '" + link + "'");
  if (q.size() != robot_->dof()) {
    throw std::invalid_argument("pick: expected " + std::to_string(robot_->dof()) +
                                " joint values");
  }
  robot::KinematicsWorkspace ws(*robot_);
  robot::forwardKinematics(*robot_, ws, q);
  CarriedObject carried;
  carried.object = id;
  carried.link = *link_index;
  carried.X_LO = X_LO ? *X_LO : ws.X_WL(*link_index).inverse() * source.X_WO;
  const Eigen::Isometry3d X_WO = ws.X_WL(*link_index) * carried.X_LO;  // where it is carried
  carried.mesh_O = geometry::transformed(source.mesh_W, source.X_WO.inverse());
  carried.tree = std::make_shared<const geometry::MeshBvh>(carried.mesh_O, id);
  auto fitted = fitted_.find(id);
  if (fitted == fitted_.end()) {
    fitted =
        fitted_.emplace(id, geometry::fitSpheres(carried.mesh_O, options_.carried_spheres).spheres)
            .first;
  }
  carried.spheres = fitted->second;
  // Links touching the object as it is picked (the gripper around it).
  const auto all = spheres_.spheres();
  for (int l = 0; l < static_cast<int>(robot_->links().size()); ++l) {
    bool touching = false;
    for (const robot::LinkSphere& s : all) {
      if (s.link != l) continue;
      const Eigen::Vector3d c = ws.X_WL(l) * s.sphere.center;
      for (const geometry::Sphere& o : carried.spheres) {
        const Eigen::Vector3d p = X_WO * o.center;
        if ((c - p).norm() < s.sphere.radius + o.radius + options_.touch_margin_m) touching = true;
      }
    }
    if (touching) carried.touching_links.push_back(l);
  }
  removeObject(id);
  return carried;
}

double Workspace::place(const CarriedObject& carried, const Eigen::VectorXd& q) {
  robot::KinematicsWorkspace ws(*robot_);
  robot::forwardKinematics(*robot_, ws, q);
  WorkspaceObject placed{carried.object, {}, ws.X_WL(carried.link) * carried.X_LO};
  placed.mesh_W = geometry::transformed(carried.mesh_O, placed.X_WO);
  return addObject(std::move(placed));
}

MotionScene Workspace::motionScene(std::span<const CarriedObject> carried,
                                   const std::vector<std::string>& groups,
                                   const std::vector<std::string>& allow_contact) const {
  const robot::RobotModel& model = *robot_;
  const std::size_t link_count = model.links().size();
  std::vector<bool> joint_moves(static_cast<std::size_t>(model.dof()), false);
  for (const std::string& name : groups) {
    const robot::Group* group = model.findGroup(name);
    if (group == nullptr) throw std::invalid_argument("unknown group '" + name + "'");
    for (int q : group->q_indices) joint_moves[static_cast<std::size_t>(q)] = true;
  }
  std::vector<bool> moving(link_count, false);
  for (std::size_t l = 0; l < link_count; ++l) {
    for (int q : model.supportingJoints(static_cast<int>(l))) {
      if (joint_moves[static_cast<std::size_t>(q)]) moving[l] = true;
    }
  }

  robot::RobotSpheres spheres = spheres_;
  std::set<std::pair<int, int>> pairs(pairs_.begin(), pairs_.end());
  std::vector<bool> has_spheres(link_count, false);
  for (const robot::LinkSphere& s : spheres_.spheres()) {
    has_spheres[static_cast<std::size_t>(s.link)] = true;
  }
  MotionScene scene;
  for (const CarriedObject& c : carried) {
    spheres = spheres.withAttached(c.link, c.spheres, c.X_LO);
    scene.certify.carried.push_back({c.link, c.X_LO, c.tree});
    if (has_spheres[static_cast<std::size_t>(c.link)]) continue;  // shares the link's pairs
    for (int l = 0; l < static_cast<int>(link_count); ++l) {
      if (l == c.link || !has_spheres[static_cast<std::size_t>(l)] ||
          !model.links()[static_cast<std::size_t>(l)].meetsScene() ||
          sameSupport(model, l, c.link) ||
          std::find(c.touching_links.begin(), c.touching_links.end(), l) !=
              c.touching_links.end()) {
        continue;
      }
      pairs.insert({std::min(l, c.link), std::max(l, c.link)});
    }
  }
  scene.robot = std::make_shared<const costs::RobotCollisionModel>(
      robot_, std::move(spheres), std::vector<std::pair<int, int>>(pairs.begin(), pairs.end()),
      moving);
  scene.field = field_;
  scene.certifier = certifier_;
  scene.cables = options_.cables;
  for (const auto& [id, tree] : trees_) scene.certify.obstacles.push_back(tree);
  scene.certify.allow_contact = allow_contact;
  scene.certify.cables = options_.cables;
  return scene;
}

}  // namespace cast::planning
