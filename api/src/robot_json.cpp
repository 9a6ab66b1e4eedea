#include "cast/api/robot_json.hpp"

#include "cast/api/frame_json.hpp"

#include <nlohmann/json.hpp>

#include <string>

namespace cast::api {

nlohmann::json robotJson(const robot::RobotModel& model) {
  nlohmann::json joints = nlohmann::json::array();
  for (int i = 0; i < model.dof(); ++i) {
    const robot::Joint& joint = model.actuatedJoint(i);
    joints.push_back({{"name", joint.name},
                      {"type", std::string(robot::jointTypeName(joint.type))},
                      {"lower", joint.limits.lower},
                      {"upper", joint.limits.upper},
                      {"velocity", joint.limits.velocity},
                      {"acceleration", joint.limits.acceleration}});
  }
  nlohmann::json groups = nlohmann::json::object();
  for (const robot::Group& group : model.groups()) {
    nlohmann::json names = nlohmann::json::array();
    for (int q : group.q_indices) names.push_back(model.actuatedJoint(q).name);
    groups[group.name] = std::move(names);
  }
  nlohmann::json links = nlohmann::json::array();
  for (const robot::Link& link : model.links()) links.push_back(link.name);
  nlohmann::json tools = nlohmann::json::object();
  for (const robot::Tool& tool : model.tools()) {
    if (tools.contains(tool.group)) continue;  // the group's default tool is its first
    tools[tool.group] = {{"name", tool.name},
                         {"link", model.links()[tool.link].name},
                         {"tcp", frameJson(tool.X_LT)}};
  }
  nlohmann::json cables = nlohmann::json::array();
  for (const robot::Cable& cable : model.cables()) {
    nlohmann::json inputs = nlohmann::json::array();
    for (int q : cable.inputs) inputs.push_back(model.actuatedJoint(q).name);
    const auto attachment = [&](int link, const Eigen::Vector3d& p) {
      return nlohmann::json{{"link", model.links()[link].name}, {"point", {p.x(), p.y(), p.z()}}};
    };
    cables.push_back(
        {{"name", cable.name},
         {"group", cable.group},
         {"model", cable.model == robot::Cable::Model::kCurve ? "curve" : "envelope"},
         {"attach", {attachment(cable.link_a, cable.p_a), attachment(cable.link_b, cable.p_b)}},
         {"frame", model.links()[cable.frame_link].name},
         {"inputs", std::move(inputs)},
         {"rest_length_m", cable.rest_length_m},
         {"radius_m", cable.radius_m},
         {"mass_per_m_kg", cable.mass_per_m_kg},
         {"bending_stiffness_Nm2", cable.bending_stiffness_Nm2}});
  }
  // SRDF group states, per group: {"home": {"joint_1": 0, ...}}.
  nlohmann::json states = nlohmann::json::object();
  for (const robot::NamedState& state : model.namedStates()) {
    nlohmann::json values = nlohmann::json::object();
    for (const auto& [q, value] : state.values) values[model.actuatedJoint(q).name] = value;
    states[state.group][state.name] = std::move(values);
  }
  nlohmann::json disabled = nlohmann::json::array();
  for (const robot::DisabledCollision& d : model.disabledCollisions()) {
    disabled.push_back({model.links()[d.a].name, model.links()[d.b].name, d.reason});
  }
  return {{"id", model.name()},
          {"dof", model.dof()},
          {"joints", std::move(joints)},
          {"groups", std::move(groups)},
          {"links", std::move(links)},
          {"tools", std::move(tools)},
          {"cables", std::move(cables)},
          {"group_states", std::move(states)},
          {"disabled_collisions", std::move(disabled)}};
}

nlohmann::json linkPosesJson(const robot::RobotModel& model, const robot::KinematicsWorkspace& ws,
                             std::span<const int> links) {
  nlohmann::json poses = nlohmann::json::object();
  for (int link : links) {
    const Eigen::Isometry3d& X_WL = ws.X_WL(link);
    poses[model.links()[link].name] = {{"matrix", matrixJson(X_WL)}, {"frame", frameJson(X_WL)}};
  }
  return {{"links", std::move(poses)}};
}

nlohmann::json drawingMeshJson(const geometry::TriangleMesh& mesh) {
  nlohmann::json vertices = nlohmann::json::array();
  for (const Eigen::Vector3d& v : mesh.vertices) vertices.push_back({v.x(), v.y(), v.z()});
  nlohmann::json faces = nlohmann::json::array();
  for (const auto& t : mesh.triangles) faces.push_back({t[0], t[1], t[2]});
  return {{"vertices", std::move(vertices)}, {"faces", std::move(faces)}};
}

nlohmann::json spheresJson(const robot::RobotModel& model, const robot::RobotSpheres& spheres,
                           const robot::KinematicsWorkspace& ws) {
  nlohmann::json list = nlohmann::json::array();
  for (const robot::LinkSphere& s : spheres.spheres()) {
    const Eigen::Vector3d c = ws.X_WL(s.link) * s.sphere.center;
    list.push_back({{"link", model.links()[s.link].name},
                    {"center", {c.x(), c.y(), c.z()}},
                    {"radius", s.sphere.radius}});
  }
  return {{"spheres", std::move(list)}};
}

namespace {

nlohmann::json summaryJson(const robot::SphereModelReport& r) {
  return {{"count", r.count},
          {"coverage", r.min_coverage},
          {"links_outside_bound", r.links_outside_bound},
          {"protrusion_mean_m", r.protrusion_mean_m},
          {"protrusion_p95_m", r.protrusion_p95_m},
          {"protrusion_max_m", r.protrusion_max_m}};
}

}  // namespace

nlohmann::json sphereReportJson(const robot::RobotModel& model,
                                const robot::RobotSpheres& spheres) {
  nlohmann::json links = nlohmann::json::object();
  for (const robot::LinkSphereReport& r : spheres.linkReports()) {
    links[model.links()[r.link].name] = {{"count", r.quality.count},
                                         {"coverage", r.quality.coverage},
                                         {"protrusion_mean_m", r.quality.protrusion_mean_m},
                                         {"protrusion_p95_m", r.quality.protrusion_p95_m},
                                         {"protrusion_max_m", r.quality.protrusion_max_m},
                                         {"within_bound", r.quality.within_bound}};
  }
  return {{"links", std::move(links)},
          {"total", summaryJson(spheres.report())},
          {"obstacle_facing", summaryJson(spheres.obstacleFacingReport())}};
}

}  // namespace cast::api
