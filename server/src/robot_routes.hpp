#pragma once
// The robot resources of API.md: GET /v1/robots, /v1/robots/{id}, /v1/robots/{id}/spheres.

#include "cast/server/robot_catalog.hpp"
#include "reply.hpp"

#include <Eigen/Core>

#include <optional>
#include <string>

namespace cast::server {

/// {"robots": [{"id", "dof", "groups"}]}.
Reply listRobots(RobotCatalog& catalog);

/// api::robotJson plus "spheres": {"count"}. @throws api::ApiError kNotFound.
Reply getRobot(RobotCatalog& catalog, const std::string& id);

/// {"spheres": [{"link", "center", "radius"}]} in the world frame at `joint_values` ("v1,...,vN"
/// in stacked order; all zeros when absent). @throws api::ApiError kNotFound, kInvalidRequest
/// with path "/query/joint_values" (wrong count) or "/query/joint_values/<i>" (value i, from 0,
/// is not a finite number).
Reply getRobotSpheres(RobotCatalog& catalog, const std::string& id,
                      const std::optional<std::string>& joint_values);

/// Parses the joint_values query parameter. @throws as getRobotSpheres.
Eigen::VectorXd parseJointValuesParameter(const std::string& text, int dof);

}  // namespace cast::server
