#include "robot_routes.hpp"

#include "cast/api/robot_json.hpp"
#include "cast/api/text_list.hpp"
#include "cast/robot/kinematics.hpp"
#include "cast/robot/robot_spheres.hpp"

#include <charconv>
#include <cmath>
#include <sstream>
#include <vector>

namespace cast::server {

namespace {

constexpr const char* kJointValuesPath = "/query/joint_values";

}  // namespace

Reply listRobots(RobotCatalog& catalog) {
  nlohmann::json robots = nlohmann::json::array();
  for (const std::string& id : catalog.ids()) {
    const nlohmann::json full = api::robotJson(*catalog.model(id));
    robots.push_back(
        {{"id", full.at("id")}, {"dof", full.at("dof")}, {"groups", full.at("groups")}});
  }
  return {200, {{"robots", std::move(robots)}}};
}

Reply getRobot(RobotCatalog& catalog, const std::string& id) {
  nlohmann::json body = api::robotJson(*catalog.model(id));
  body["spheres"] = {{"count", catalog.spheres(id)->spheres().size()}};
  return {200, std::move(body)};
}

Reply getRobotMeshes(RobotCatalog& catalog, const std::string& id,
                     const std::optional<std::string>& links) {
  const auto model = catalog.model(id);
  std::vector<int> selected;
  if (links) {
    std::stringstream list(*links);
    for (std::string name; std::getline(list, name, ',');) {
      const std::optional<int> link = model->findLink(name);
      if (!link || model->links()[*link].collision_meshes.empty()) {
        throw api::ApiError(api::ErrorCode::kInvalidRequest, "/query/links",
                            (link ? "link '" + name + "' of " + id + " has no collision mesh"
                                  : "unknown link '" + name.substr(0, 64) + "' of " + id));
      }
      selected.push_back(*link);
    }
  } else {
    for (std::size_t l = 0; l < model->links().size(); ++l) {
      if (!model->links()[l].collision_meshes.empty()) selected.push_back(static_cast<int>(l));
    }
  }
  nlohmann::json meshes = nlohmann::json::object();
  for (int link : selected) {
    meshes[model->links()[link].name] =
        api::drawingMeshJson(robot::linkCollisionMesh(*model, link));
  }
  return {200, {{"links", std::move(meshes)}}};
}

Eigen::VectorXd parseJointValuesParameter(const std::string& text, int dof) {
  const std::vector<std::string> items =
      text.empty() ? std::vector<std::string>() : api::splitCommas(text);
  if (static_cast<int>(items.size()) != dof) {
    throw api::ApiError(
        api::ErrorCode::kInvalidRequest, kJointValuesPath,
        "expected " + std::to_string(dof) + " joint values, got " + std::to_string(items.size()));
  }
  Eigen::VectorXd q(dof);
  for (int i = 0; i < dof; ++i) {
    const std::optional<double> value = api::finiteNumber(items[i]);
    if (!value) {
      throw api::ApiError(api::ErrorCode::kInvalidRequest,
                          std::string(kJointValuesPath) + "/" + std::to_string(i),
                          "expected a finite number, got '" + items[i] + "'");
    }
    q[i] = *value;
  }
  return q;
}

Reply getRobotSpheres(RobotCatalog& catalog, const std::string& id,
                      const std::optional<std::string>& joint_values) {
  const auto model = catalog.model(id);
  const Eigen::VectorXd q = joint_values ? parseJointValuesParameter(*joint_values, model->dof())
                                         : Eigen::VectorXd::Zero(model->dof());
  for (int i = 0; i < model->dof(); ++i) {
    const robot::Joint& joint = model->actuatedJoint(i);
    if (q[i] < joint.limits.lower || q[i] > joint.limits.upper) {
      std::ostringstream message;
      message << "joint '" << joint.name << "' takes values in [" << joint.limits.lower << ", "
              << joint.limits.upper << "], got " << q[i];
      throw api::ApiError(api::ErrorCode::kInvalidRequest,
                          std::string(kJointValuesPath) + "/" + std::to_string(i), message.str());
    }
  }
  const auto spheres = catalog.spheres(id);
  robot::KinematicsWorkspace ws(*model);
  robot::forwardKinematics(*model, ws, q);
  return {200, api::spheresJson(*model, *spheres, ws)};
}

}  // namespace cast::server
