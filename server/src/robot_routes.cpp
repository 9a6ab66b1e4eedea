#include "robot_routes.hpp"

#include "cast/api/robot_json.hpp"
#include "cast/api/text_list.hpp"
#include "cast/cable/cable_model.hpp"
#include "cast/robot/kinematics.hpp"
#include "cast/robot/robot_spheres.hpp"

#include <charconv>
#include <cmath>
#include <sstream>
#include <vector>

namespace cast::server {

namespace {

constexpr const char* kJointValuesPath = "/query/joint_values";
// Points per predicted branch in the preview: 4 cm apart along bar_lab's 0.58 m forearm run.
constexpr int kCurvePoints = 16;

}  // namespace

Reply getRobotMeshes(RobotCatalog& catalog, const std::string& id,
                     const std::optional<std::string>& links,
                     const std::optional<std::string>& geometry) {
  const auto model = catalog.model(id);
  const std::string kind = geometry.value_or("collision");
  if (kind != "collision" && kind != "visual") {
    throw api::ApiError(api::ErrorCode::kInvalidRequest, "/query/geometry",
                        "expected \"collision\" or \"visual\", got '" + kind.substr(0, 64) + "'");
  }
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
        api::drawingMeshJson(kind == "visual" ? robot::linkVisualMesh(*model, link)
                                              : robot::linkCollisionMesh(*model, link));
  }
  return {200, {{"geometry", kind}, {"links", std::move(meshes)}}};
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

namespace {

// The joint_values parameter, all zeros when absent, each value within its joint's limits.
Eigen::VectorXd configurationParameter(const robot::RobotModel& model,
                                       const std::optional<std::string>& joint_values) {
  const Eigen::VectorXd q = joint_values ? parseJointValuesParameter(*joint_values, model.dof())
                                         : Eigen::VectorXd::Zero(model.dof());
  for (int i = 0; i < model.dof(); ++i) {
    const robot::Joint& joint = model.actuatedJoint(i);
    if (q[i] < joint.limits.lower || q[i] > joint.limits.upper) {
      std::ostringstream message;
      message << "joint '" << joint.name << "' takes values in [" << joint.limits.lower << ", "
              << joint.limits.upper << "], got " << q[i];
      throw api::ApiError(api::ErrorCode::kInvalidRequest,
                          std::string(kJointValuesPath) + "/" + std::to_string(i), message.str());
    }
  }
  return q;
}

nlohmann::json pointsJson(const Eigen::Matrix3Xd& points) {
  nlohmann::json list = nlohmann::json::array();
  for (Eigen::Index k = 0; k < points.cols(); ++k) {
    list.push_back({points(0, k), points(1, k), points(2, k)});
  }
  return list;
}

}  // namespace

Reply getRobotSpheres(RobotCatalog& catalog, const std::string& id,
                      const std::optional<std::string>& joint_values) {
  const auto model = catalog.model(id);
  const Eigen::VectorXd q = configurationParameter(*model, joint_values);
  const auto spheres = catalog.spheres(id);
  robot::KinematicsWorkspace ws(*model);
  robot::forwardKinematics(*model, ws, q);
  return {200, api::spheresJson(*model, *spheres, ws)};
}

Reply getRobotCable(RobotCatalog& catalog, const std::string& id,
                    const std::optional<std::string>& joint_values) {
  const auto model = catalog.model(id);
  const Eigen::VectorXd q = configurationParameter(*model, joint_values);
  const auto curves = catalog.cableModels(id);
  const auto envelopes = catalog.envelopes(id);
  robot::KinematicsWorkspace ws(*model);
  robot::forwardKinematics(*model, ws, q);
  nlohmann::json cables = nlohmann::json::array();
  std::size_t next_envelope = 0;
  for (std::size_t c = 0; c < model->cables().size(); ++c) {
    const robot::Cable& cable = model->cables()[c];
    nlohmann::json entry = {
        {"name", cable.name},
        {"group", cable.group},
        {"frame", model->links()[static_cast<std::size_t>(cable.frame_link)].name},
        {"radius_m", cable.radius_m}};
    if (cable.model == robot::Cable::Model::kEnvelope) {
      entry["model"] = "envelope";
      nlohmann::json spheres = nlohmann::json::array();
      // loadCableEnvelopes keeps cables() order, so the k-th envelope cable is the k-th envelope.
      const cable::CableEnvelope& envelope = envelopes->at(next_envelope++);
      // The bin of this configuration's joint-6 sector and gravity, seen from the frame link.
      const Eigen::Vector3d g_F =
          ws.X_WL(cable.frame_link).linear().transpose() * Eigen::Vector3d(0.0, 0.0, -1.0);
      for (const geometry::Sphere& s : envelope.spheresFor(g_F, q[cable.inputs.back()])) {
        const Eigen::Vector3d p_W = ws.X_WL(cable.frame_link) * s.center;
        spheres.push_back({{"center", {p_W.x(), p_W.y(), p_W.z()}}, {"radius", s.radius}});
      }
      entry["spheres"] = std::move(spheres);
      cables.push_back(std::move(entry));
      continue;
    }
    entry["model"] = "curve";
    const cable::CableModel* learned = curves ? curves->curves[c].get() : nullptr;
    entry["learned"] = learned != nullptr;
    nlohmann::json branches = nlohmann::json::array();
    if (learned != nullptr) {
      cable::MlpWorkspace mlp;
      for (int b = 0; b < learned->branches(); ++b) {
        branches.push_back({{"points", pointsJson(cable::predictedCurve(*learned, cable, ws, q, b,
                                                                        kCurvePoints, mlp))}});
      }
      entry["test_p99_m"] = learned->figures().test_p99_m;
    }
    entry["branches"] = std::move(branches);
    cables.push_back(std::move(entry));
  }
  nlohmann::json values = nlohmann::json::array();
  for (int i = 0; i < model->dof(); ++i) values.push_back(q[i]);
  return {200, {{"joint_values", std::move(values)}, {"cables", std::move(cables)}}};
}

}  // namespace cast::server
