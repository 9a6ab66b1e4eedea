#pragma once
// Certifying a timed trajectory on the exact meshes (FCL), independently of the optimizer's
// spheres and field: configurations are checked densely — between consecutive samples the joints
// are interpolated in sub-steps so that no point of the robot moves more than `max_step_m` — for
//  - obstacle clearance: every moving link's collision mesh against every scene object and the
//    floor;
//  - self clearance: the robot's self-collision link pairs (across the arms, bridge against
//    bridge, the reachable pairs of one arm) on their meshes.
// Reports the minimum of each with where it occurs; any contact makes the trajectory fail.

#include "cast/costs/collision_model.hpp"
#include "cast/geometry/exact_distance.hpp"
#include "cast/planning/time_parameterization.hpp"

#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace cast::planning {

struct CertifyOptions {
  double max_step_m = 0.01;  ///< largest motion of any robot point between checks
  /// Clearances beyond this are reported as this (bounding spheres and FCL stop early): the
  /// figures that matter are the small ones.
  double report_limit_m = 0.5;
};

struct MeshClearance {
  double distance_m = std::numeric_limits<double>::infinity();
  double time_s = 0.0;
  std::string link;   ///< robot link
  std::string other;  ///< scene object, "floor", or the other link
};

struct Certificate {
  bool collision_free = true;
  MeshClearance obstacle;
  MeshClearance self;
  std::string violation;  ///< "t = 1.24 s: robot1_gripper touches 'table'" when not free
  std::size_t configurations = 0;
};

/// The meshes of a robot and a scene, built once per scene revision.
class MeshCertifier {
 public:
  /// Scene objects are world-frame meshes. @throws geometry::MeshError for an invalid mesh.
  MeshCertifier(std::shared_ptr<const costs::RobotCollisionModel> robot,
                const std::vector<std::pair<std::string, geometry::TriangleMesh>>& objects);

  Certificate certify(const TimedTrajectory& trajectory, const CertifyOptions& options = {}) const;

 private:
  std::shared_ptr<const costs::RobotCollisionModel> robot_;
  std::vector<int> moving_links_;
  std::vector<std::unique_ptr<geometry::MeshBvh>> link_meshes_;  // by link index (or null)
  std::vector<std::unique_ptr<geometry::MeshBvh>> objects_;
  std::vector<double> reach_;  // per stacked joint: how far a robot point can be from its axis
  std::vector<double> bound_radius_;  // per link: its mesh's extent about the link origin
};

}  // namespace cast::planning
