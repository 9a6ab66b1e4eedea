#pragma once
// The drawing resources of API.md's robots: GET /v1/robots/{id}/spheres, /v1/robots/{id}/cable,
// /v1/robots/{id}/meshes (the robots themselves: robot_service.hpp).

#include "cast/server/robot_catalog.hpp"
#include "reply.hpp"

#include <Eigen/Core>

#include <optional>
#include <string>

namespace cast::server {

/// {"spheres": [{"link", "center", "radius"}]} in the world frame at `joint_values` ("v1,...,vN"
/// in stacked order; all zeros when absent). @throws api::ApiError kNotFound, kInvalidRequest
/// with path "/query/joint_values" (wrong count) or "/query/joint_values/<i>" (value i, from 0,
/// is not a finite number).
Reply getRobotSpheres(RobotCatalog& catalog, const std::string& id,
                      const std::optional<std::string>& joint_values);

/// {"joint_values": [...], "cables": [...]}: each cable of the robot at `joint_values` (as
/// getRobotSpheres), world frame, metres: {"name", "group", "frame", "radius_m", "model"}, plus
/// for a curve cable "learned" (whether the robot ships its model) and "branches": [{"points":
/// [[x, y, z]] from the first attachment to the second}] (empty when not learned) with the
/// model's "test_p99_m"; for an envelope cable "spheres": [{"center", "radius"}].
/// @throws as getRobotSpheres, cable::CableFileError for broken cable files.
Reply getRobotCable(RobotCatalog& catalog, const std::string& id,
                    const std::optional<std::string>& joint_values);

/// {"geometry", "links": {name: {"vertices": [[x, y, z]], "faces": [[i, j, k]]}}}: the collision
/// mesh of each link that has one (or of the links named in `links`, "a,b"), in the link's own
/// frame (m, scale and origin applied; pose it with /v1/plans/{id}/poses); with `geometry`
/// "visual", each link's visual meshes instead, its collision meshes where it has none.
/// @throws api::ApiError kNotFound, kInvalidRequest at "/query/links" for an unknown link or one
/// without meshes, at "/query/geometry" for another value than "collision" or "visual".
Reply getRobotMeshes(RobotCatalog& catalog, const std::string& id,
                     const std::optional<std::string>& links,
                     const std::optional<std::string>& geometry);

/// Parses the joint_values query parameter. @throws as getRobotSpheres.
Eigen::VectorXd parseJointValuesParameter(const std::string& text, int dof);

}  // namespace cast::server
