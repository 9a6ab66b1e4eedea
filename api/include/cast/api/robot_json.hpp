#pragma once
// A robot model and its kinematics as JSON (the shapes of API.md's robot resources and of the
// `cast robot show` / `cast fk` commands).

#include "cast/robot/kinematics.hpp"
#include "cast/robot/robot_model.hpp"
#include "cast/robot/robot_spheres.hpp"

#include <nlohmann/json_fwd.hpp>

#include <span>

namespace cast::api {

/// {"id", "dof", "joints": [{"name","type","lower","upper","velocity","acceleration"}] (stacked
/// order), "groups": {name: [joint names]}, "links": [names], "tools": {group: {"name", "link",
/// "tcp": Frame in the link's frame}}, "cables": [{"name", "group", "model": "curve" | "envelope", "attach": [{"link",
/// "point"}, {...}], "frame", "inputs": [joint names], "rest_length_m", "radius_m",
/// "mass_per_m_kg", "bending_stiffness_Nm2"}]}.
nlohmann::json robotJson(const robot::RobotModel& model);

/// {"links": {name: {"matrix": 4x4, "frame": Frame}}} in the world frame for the given link
/// indices, as left in `ws` by forwardKinematics.
nlohmann::json linkPosesJson(const robot::RobotModel& model, const robot::KinematicsWorkspace& ws,
                             std::span<const int> links);

/// {"vertices": [[x, y, z]], "faces": [[i, j, k]]}: a mesh for drawing (its own frame, m).
nlohmann::json drawingMeshJson(const geometry::TriangleMesh& mesh);

/// {"spheres": [{"link", "center": [x,y,z], "radius"}]} in the world frame at the poses in `ws`
/// (API.md's GET /v1/robots/{id}/spheres).
nlohmann::json spheresJson(const robot::RobotModel& model, const robot::RobotSpheres& spheres,
                           const robot::KinematicsWorkspace& ws);

/// {"links": {name: {"count", "coverage", "protrusion_mean_m", "protrusion_p95_m",
/// "protrusion_max_m"}}, "total": {...}, "obstacle_facing": {...}}: the sphere-model quality.
nlohmann::json sphereReportJson(const robot::RobotModel& model, const robot::RobotSpheres& spheres);

}  // namespace cast::api
