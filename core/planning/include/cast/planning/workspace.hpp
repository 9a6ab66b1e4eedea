#pragma once
// The workspace of an assembly: the robot with its sphere model and self-collision pairs, the
// static scene objects with their distance field (updated incrementally as objects are picked and
// placed) and mesh trees, and the certifier's link meshes. It builds the MotionScene of each
// motion:
//  - a carried object's spheres join its link. On a link without spheres of its own (a flange
//    such as robot1_tool0) the object gets self-collision pairs with every link that has spheres,
//    except links rigidly fixed to the carrying link, links that only meet named links (the
//    bridges), and links within `touch_margin_m` of the object when it was picked (the gripper
//    holding it). On a link with spheres the object shares that link's pairs;
//  - links not moved by the motion's groups get no obstacle spheres and are not checked against
//    the static scene (robot::RobotCollisionModel's moving_links): their distances to it cannot
//    change, and a member held on its support must not count as a collision of the other arm.

#include "cast/planning/pipeline.hpp"
#include "cast/robot/robot_spheres.hpp"

#include <Eigen/Geometry>

#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace cast::planning {

struct WorkspaceObject {
  std::string id;
  geometry::TriangleMesh mesh_W;  ///< world frame, metres
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
};

struct CarriedObject {
  std::string object;
  int link = -1;
  Eigen::Isometry3d X_LO = Eigen::Isometry3d::Identity();  ///< object frame in the link frame
  geometry::TriangleMesh mesh_O;                           ///< object frame
  std::shared_ptr<const geometry::MeshBvh> tree;           ///< of mesh_O, named by the object id
  std::vector<geometry::Sphere> spheres;                   ///< object frame
  std::vector<int> touching_links;  ///< within the touch margin at the pick: no self pairs
};

struct WorkspaceOptions {
  geometry::FieldOptions field;
  geometry::SphereFitOptions carried_spheres;  ///< sphere fit of picked objects
  double touch_margin_m = 0.05;                ///< the self-collision epsilon
  /// The robot's mesh certifier, shared between workspaces of one robot when given (it loads
  /// and checks every link mesh: the costly part of a workspace without a field); built when
  /// null. @pre built for the workspace's robot.
  std::shared_ptr<const MeshCertifier> certifier;
  /// The robot's learned cable models (cable::findCableModels; null: none), handed to every
  /// motion scene (MotionScene::cables). @pre of the workspace's robot.
  std::shared_ptr<const cable::CableModels> cables;
};

/// Thread-safety: the const members may be called from any number of threads at once (the server
/// shares one `std::shared_ptr<const Workspace>` per scene revision across requests; they read the
/// immutable field, trees and model and build new scenes). The mutating members (addObject,
/// removeObject, pick, place) need the workspace to themselves: an assembly replays its picks and
/// places on its own copy.
class Workspace {
 public:
  /// Builds the field of `objects`, or takes `field` when given (a field of exactly these
  /// objects, such as one loaded from a cache). @throws geometry::FieldError for bad field
  ///   options, geometry::MeshError for an invalid mesh, std::invalid_argument for duplicate ids
  ///   or a given field of other objects.
  Workspace(std::shared_ptr<const robot::RobotModel> robot, robot::RobotSpheres spheres,
            std::vector<std::pair<int, int>> pairs, std::vector<WorkspaceObject> objects,
            WorkspaceOptions options,
            std::shared_ptr<const geometry::DistanceField> field = nullptr);

  const robot::RobotModel& robot() const { return *robot_; }
  const geometry::DistanceField& field() const { return *field_; }
  const std::shared_ptr<const geometry::DistanceField>& sharedField() const { return field_; }
  /// The robot's cable models (WorkspaceOptions::cables), or null.
  const std::shared_ptr<const cable::CableModels>& cables() const { return options_.cables; }
  double fieldBuildMs() const { return field_build_ms_; }
  bool hasObject(const std::string& id) const { return objects_.count(id) != 0; }
  const WorkspaceObject& object(const std::string& id) const;
  /// The static objects, by id.
  const std::map<std::string, WorkspaceObject>& objects() const { return objects_; }

  /// Adds a static object (incremental field update); returns the update time in ms.
  /// @throws std::invalid_argument for a duplicate id, geometry::MeshError for an invalid mesh.
  double addObject(WorkspaceObject object);
  /// Removes static object `id` (incremental field update); returns the update time in ms.
  /// @throws std::invalid_argument for an unknown id.
  double removeObject(const std::string& id);

  /// Takes static object `id` out of the scene (incremental field update) and attaches it to
  /// `link`: at X_LO (object frame in the link frame) when given, else where it is relative to
  /// the link at configuration q. @throws std::invalid_argument for an unknown object or link.
  CarriedObject pick(const std::string& id, const std::string& link, const Eigen::VectorXd& q,
                     const std::optional<Eigen::Isometry3d>& X_LO = std::nullopt);
  /// Releases a carried object where it is at q: it joins the static scene (incremental field
  /// update). Returns the update time in ms. @throws std::invalid_argument for a duplicate id.
  double place(const CarriedObject& carried, const Eigen::VectorXd& q);

  /// The scene of a motion of `groups` carrying `carried`, touching only `allow_contact`.
  /// @throws std::invalid_argument for an unknown group.
  MotionScene motionScene(std::span<const CarriedObject> carried,
                          const std::vector<std::string>& groups,
                          const std::vector<std::string>& allow_contact) const;

 private:
  std::shared_ptr<const robot::RobotModel> robot_;
  robot::RobotSpheres spheres_;
  std::vector<std::pair<int, int>> pairs_;
  WorkspaceOptions options_;
  std::map<std::string, WorkspaceObject> objects_;
  std::map<std::string, std::shared_ptr<const geometry::MeshBvh>> trees_;  // world frame
  std::map<std::string, std::vector<geometry::Sphere>> fitted_;  // carried spheres by object id
  std::shared_ptr<const geometry::DistanceField> field_;
  std::shared_ptr<const MeshCertifier> certifier_;
  double field_build_ms_ = 0.0;
};

}  // namespace cast::planning
