#pragma once
// The sphere model of a robot: conservative spheres fitted to every moving link's collision
// meshes (geometry/sphere_model.hpp), each fixed in its link's frame, plus spheres of objects a
// link carries. The planner's obstacle and self-collision costs read only these spheres.
//
// Quality, not count: every link's spheres meet SphereOptions::bound (protrusion p95 <= 5 cm,
// max <= 10 cm): the tightest fit of at most preferred_link_spheres (16) when that meets it (arm
// links, tools), else the tightest of 32, 64, ... spheres that does (long rails, beams, carts,
// large castings: the count grows with the size), up to SphereOptions::max_link_spheres. A link
// with a <cast> budget (<spheres link="bridge1" budget="8"/>) gets the tightest fit within its
// budget, and if that is outside the bound it says so (SphereQuality::within_bound).
// Fixed links (no actuated joint between them and the root) get no spheres: they never move
// relative to the workspace and belong in the scene if anything can reach them.

#include "cast/geometry/sphere_model.hpp"
#include "cast/robot/robot_model.hpp"

#include <Eigen/Geometry>

#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace cast::robot {

struct LinkSphere {
  int link = -1;
  geometry::Sphere sphere;  ///< centre in the link frame
};

struct SphereOptions {
  geometry::ProtrusionBound bound;
  int preferred_link_spheres = 16;
  int max_link_spheres = 512;         ///< cap for a link without a <cast> budget
  double target_protrusion_m = 0.03;  ///< no point fitting tighter than this
  double dense_spacing_m = 0.006;
  int threads = 0;  ///< 0: all hardware threads; results do not depend on it
  /// Called after each link's fit with the links fitted and to fit (one call at a time, from
  /// any of the fitting threads); not part of the result or its cache key.
  std::function<void(int fitted, int links)> progress;
};

struct LinkSphereReport {
  int link = -1;
  geometry::SphereQuality quality;
};

/// Figures over a set of links: counts, the worst coverage, protrusion pooled over the links'
/// union boundaries.
struct SphereModelReport {
  int count = 0;
  double min_coverage = 1.0;
  int links_outside_bound = 0;  ///< links whose cap kept them outside SphereOptions::bound
  double protrusion_mean_m = 0.0;
  double protrusion_p95_m = 0.0;
  double protrusion_max_m = 0.0;
};

class RobotSpheres {
 public:
  RobotSpheres(std::vector<LinkSphere> spheres, std::vector<LinkSphereReport> links,
               SphereModelReport total, SphereModelReport obstacle_facing);

  /// All spheres, grouped by link in link order.
  std::span<const LinkSphere> spheres() const { return spheres_; }
  std::span<const LinkSphereReport> linkReports() const { return links_; }
  /// Every link.
  const SphereModelReport& report() const { return total_; }
  /// The links that can meet the scene (Link::meetsScene()): arms, tools, gantry carts and
  /// columns of bar_lab, without the bridges.
  const SphereModelReport& obstacleFacingReport() const { return obstacle_facing_; }

  /// This model plus spheres of an object carried by `link`, given in the object's frame and
  /// placed by X_LO (object frame in the link frame).
  RobotSpheres withAttached(int link, const std::vector<geometry::Sphere>& object_spheres,
                            const Eigen::Isometry3d& X_LO) const;

 private:
  std::vector<LinkSphere> spheres_;
  std::vector<LinkSphereReport> links_;
  SphereModelReport total_;
  SphereModelReport obstacle_facing_;
};

/// The collision meshes of `link` merged into one mesh in the link frame (scale and origin
/// applied). @throws geometry::MeshError naming the mesh file.
geometry::TriangleMesh linkCollisionMesh(const RobotModel& model, int link);
/// The same for drawing: the link's visual meshes, or its collision meshes when it has none.
geometry::TriangleMesh linkVisualMesh(const RobotModel& model, int link);

/// Fits spheres to every moving link with collision meshes (deterministic, parallel over links).
/// @throws geometry::MeshError when a collision mesh cannot be read.
RobotSpheres fitRobotSpheres(const RobotModel& model, const SphereOptions& options = {});

}  // namespace cast::robot
