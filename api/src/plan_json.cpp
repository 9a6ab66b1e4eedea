#include "cast/api/plan_json.hpp"

#include "cast/api/compas_mesh.hpp"
#include "cast/api/frame_json.hpp"
#include "cast/api/json_parse.hpp"
#include "cast/api/json_path.hpp"
#include "cast/api/trajectory_formats.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <set>

namespace cast::api {
namespace {

using json = nlohmann::json;

[[noreturn]] void invalid(const std::string& path, const std::string& message) {
  throw ApiError(ErrorCode::kInvalidRequest, path, message);
}

const json* member(const json& object, const char* key) {
  const auto it = object.find(key);
  return it == object.end() ? nullptr : &*it;
}

double finiteNumber(const json& value, const std::string& path) {
  if (!value.is_number() || !std::isfinite(value.get<double>())) {
    invalid(path, "expected a finite number");
  }
  return value.get<double>();
}

int integerIn(const json& value, const std::string& path, int lo, int hi) {
  if (!value.is_number_integer() || value.get<long long>() < lo || value.get<long long>() > hi) {
    invalid(path,
            "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return static_cast<int>(value.get<long long>());
}

const std::string& stringOf(const json& value, const std::string& path) {
  if (!value.is_string() || value.get_ref<const std::string&>().empty()) {
    invalid(path, "expected a non-empty string");
  }
  return value.get_ref<const std::string&>();
}

json clearanceJson(const planning::MeshClearance& c) {
  return {{"distance_m", c.distance_m}, {"time_s", c.time_s}, {"link", c.link}, {"other", c.other}};
}

// The cable's closest approach: `link` is the cable, `branch` its branch (1-based; null for an
// enveloped cable); all null when no cable is checked.
json cableClearanceJson(const planning::MeshClearance& c) {
  json out = clearanceJson(c);
  out["branch"] = c.branch > 0 ? json(c.branch) : json(nullptr);
  return out;
}

}  // namespace

Eigen::VectorXd configurationFromJson(const json& value, const std::string& path,
                                      const robot::RobotModel& model,
                                      std::span<const int> q_indices) {
  const CompasData data =
      compasData(value, path, {"compas_robots/Configuration", "compas.robots/Configuration"},
                 "a configuration {\"joint_values\": [...], \"joint_names\"?: [...]}");
  const json* values = member(*data.data, "joint_values");
  const std::string values_path = jsonPointerChild(data.path, "joint_values");
  if (values == nullptr) invalid(values_path, "is required");
  if (!values->is_array()) invalid(values_path, "expected an array of joint values");
  const std::size_t n = q_indices.size();
  if (values->size() != n) {
    invalid(values_path, "expected " + std::to_string(n) + " joint values, got " +
                             std::to_string(values->size()));
  }
  Eigen::VectorXd q(static_cast<Eigen::Index>(n));
  const json* names = member(*data.data, "joint_names");
  const bool named = names != nullptr && !(names->is_array() && names->empty());
  if (!named) {
    for (std::size_t i = 0; i < n; ++i) {
      q[static_cast<Eigen::Index>(i)] =
          finiteNumber(values->at(i), jsonPointerChild(values_path, i));
    }
    return q;
  }
  const std::string names_path = jsonPointerChild(data.path, "joint_names");
  if (!names->is_array() || names->size() != n) {
    invalid(names_path, "expected " + std::to_string(n) + " joint names, one per value");
  }
  std::vector<bool> seen(n, false);
  for (std::size_t i = 0; i < n; ++i) {
    const std::string name_path = jsonPointerChild(names_path, i);
    const std::string& name = stringOf(names->at(i), name_path);
    const std::optional<int> joint = model.findJoint(name);
    std::size_t slot = n;
    if (joint) {
      const int qi = model.joints()[static_cast<std::size_t>(*joint)].q_index;
      for (std::size_t k = 0; k < n; ++k) {
        if (q_indices[k] == qi) slot = k;
      }
    }
    if (slot == n) invalid(name_path, "'" + name + "' is not one of the expected joints");
    if (seen[slot]) invalid(name_path, "joint '" + name + "' is given twice");
    seen[slot] = true;
    q[static_cast<Eigen::Index>(slot)] =
        finiteNumber(values->at(i), jsonPointerChild(values_path, i));
  }
  return q;
}

std::map<std::string, planning::GroupGoal> goalFromJson(const json& value, const std::string& path,
                                                        const robot::RobotModel& model) {
  if (!value.is_object()) invalid(path, "expected an object of group goals or a configuration");
  std::map<std::string, planning::GroupGoal> goals;
  if (value.contains("joint_values") || value.contains("dtype")) {  // one full configuration
    std::vector<int> all(static_cast<std::size_t>(model.dof()));
    for (int i = 0; i < model.dof(); ++i) all[static_cast<std::size_t>(i)] = i;
    const Eigen::VectorXd q = configurationFromJson(value, path, model, all);
    for (const robot::Group& group : model.groups()) {
      Eigen::VectorXd part(static_cast<Eigen::Index>(group.q_indices.size()));
      for (std::size_t i = 0; i < group.q_indices.size(); ++i) {
        part[static_cast<Eigen::Index>(i)] = q[group.q_indices[i]];
      }
      goals[group.name].configuration = part;
    }
    return goals;
  }
  if (value.empty()) invalid(path, "expected at least one group goal");
  for (const auto& [name, target] : value.items()) {
    const std::string group_path = jsonPointerChild(path, name);
    const robot::Group* group = model.findGroup(name);
    if (group == nullptr) {
      throw ApiError(ErrorCode::kInvalidGroupName, group_path, "unknown group '" + name + "'");
    }
    if (!target.is_object()) invalid(group_path, "expected {\"frame\"} or {\"configuration\"}");
    const json* frame = member(target, "frame");
    const json* configuration = member(target, "configuration");
    if ((frame == nullptr) == (configuration == nullptr)) {
      invalid(group_path, "expected exactly one of \"frame\" and \"configuration\"");
    }
    planning::GroupGoal goal;
    if (frame != nullptr) {
      if (const json* tool = member(target, "tool")) {
        const std::string tool_path = jsonPointerChild(group_path, "tool");
        const robot::Tool* own = model.findToolOfGroup(name);
        if (own == nullptr || stringOf(*tool, tool_path) != own->name) {
          invalid(tool_path, "expected the group's tool" +
                                 (own != nullptr ? " '" + own->name + "'" : std::string()));
        }
      }
      if (model.findToolOfGroup(name) == nullptr) {
        invalid(jsonPointerChild(group_path, "frame"), "group '" + name + "' has no tool");
      }
      goal.tcp_frame = compasFrameFromJson(*frame, jsonPointerChild(group_path, "frame"));
      if (const json* ranges = member(target, "joint_ranges")) {
        const std::string ranges_path = jsonPointerChild(group_path, "joint_ranges");
        if (!ranges->is_object()) invalid(ranges_path, "expected {joint name: [lower, upper]}");
        for (const auto& [joint, range] : ranges->items()) {
          const std::string range_path = jsonPointerChild(ranges_path, joint);
          const std::optional<int> index = model.findJoint(joint);
          const int q = index ? model.joints()[static_cast<std::size_t>(*index)].q_index : -1;
          if (q < 0 || std::find(group->q_indices.begin(), group->q_indices.end(), q) ==
                           group->q_indices.end()) {
            invalid(range_path, "'" + joint + "' is not an actuated joint of group '" + name + "'");
          }
          const robot::JointLimits& limits = model.actuatedJoint(q).limits;
          if (!range.is_array() || range.size() != 2 || !range[0].is_number() ||
              !range[1].is_number() || !(range[0].get<double>() <= range[1].get<double>()) ||
              range[1].get<double>() < limits.lower || range[0].get<double>() > limits.upper) {
            invalid(range_path,
                    "expected [lower, upper] with lower <= upper, meeting the joint's "
                    "limits [" +
                        std::to_string(limits.lower) + ", " + std::to_string(limits.upper) + "]");
          }
          goal.joint_bounds[q] = {std::max(limits.lower, range[0].get<double>()),
                                  std::min(limits.upper, range[1].get<double>())};
        }
      }
    } else {
      if (member(target, "joint_ranges") != nullptr) {
        invalid(jsonPointerChild(group_path, "joint_ranges"),
                "only a frame goal takes joint ranges");
      }
      goal.configuration = configurationFromJson(
          *configuration, jsonPointerChild(group_path, "configuration"), model, group->q_indices);
    }
    goals[name] = goal;
  }
  // Groups may share joints (two arms on one bridge's x axis): their configurations must agree.
  std::map<int, std::pair<double, std::string>> given;  // stacked index -> value, group
  for (const auto& [name, goal] : goals) {
    if (!goal.configuration) continue;
    const robot::Group& group = *model.findGroup(name);
    for (std::size_t i = 0; i < group.q_indices.size(); ++i) {
      const double v = (*goal.configuration)[static_cast<Eigen::Index>(i)];
      const auto [it, first] = given.emplace(group.q_indices[i], std::make_pair(v, name));
      if (!first && std::abs(it->second.first - v) > 1e-9) {
        invalid(jsonPointerChild(jsonPointerChild(path, name), "configuration"),
                "joint '" + model.actuatedJoint(group.q_indices[i]).name + "' is " +
                    std::to_string(v) + " here but " + std::to_string(it->second.first) +
                    " in the goal of group '" + it->second.second + "', which shares it");
      }
    }
  }
  return goals;
}

SceneReference sceneReferenceFromJson(const json& request, const SceneLimits& limits) {
  if (!request.is_object()) invalid("", "expected a plan request object");
  const json* scene = member(request, "scene");
  if (scene == nullptr) invalid("/scene", "is required (a scene id or an inline scene)");
  SceneReference out;
  if (scene->is_string()) {
    out.id = stringOf(*scene, "/scene");
    if (const json* revision = member(request, "revision")) {
      out.revision = integerIn(*revision, "/revision", 1, 2147483647);
    }
    return out;
  }
  if (!scene->is_object()) invalid("/scene", "expected a scene id or an inline scene");
  out.inline_scene = sceneFromJson(*scene, "/scene", limits);
  return out;
}

PlanRequest planRequestFromJson(const json& request, const robot::RobotModel& model,
                                const std::vector<std::string>& object_ids) {
  if (!request.is_object()) invalid("", "expected a plan request object");
  rejectUnknownFields(request, "",
                      {"scene", "revision", "start", "goal", "attached", "options", "async"});
  PlanRequest out;
  const json* start = member(request, "start");
  if (start == nullptr) invalid("/start", "is required (a configuration)");
  std::vector<int> all(static_cast<std::size_t>(model.dof()));
  for (int i = 0; i < model.dof(); ++i) all[static_cast<std::size_t>(i)] = i;
  out.start = configurationFromJson(*start, "/start", model, all);
  const json* goal = member(request, "goal");
  if (goal == nullptr) invalid("/goal", "is required");
  out.goal = goalFromJson(*goal, "/goal", model);
  if (const json* attached = member(request, "attached")) {
    if (!attached->is_array()) invalid("/attached", "expected an array");
    std::set<std::string> seen;
    for (std::size_t i = 0; i < attached->size(); ++i) {
      const std::string p = jsonPointerChild("/attached", i);
      const json& a = attached->at(i);
      if (!a.is_object()) invalid(p, "expected {\"object\", \"link\", \"frame\"?}");
      AttachRequest r;
      const json* object = member(a, "object");
      if (object == nullptr) invalid(jsonPointerChild(p, "object"), "is required");
      r.object = stringOf(*object, jsonPointerChild(p, "object"));
      if (std::find(object_ids.begin(), object_ids.end(), r.object) == object_ids.end()) {
        throw ApiError(ErrorCode::kInvalidObjectName, jsonPointerChild(p, "object"),
                       "the scene has no object '" + r.object + "'");
      }
      if (!seen.insert(r.object).second) {
        invalid(jsonPointerChild(p, "object"), "'" + r.object + "' is attached twice");
      }
      const json* link = member(a, "link");
      if (link == nullptr) invalid(jsonPointerChild(p, "link"), "is required");
      r.link = stringOf(*link, jsonPointerChild(p, "link"));
      if (!model.findLink(r.link)) {
        throw ApiError(ErrorCode::kInvalidLinkName, jsonPointerChild(p, "link"),
                       "the robot has no link '" + r.link + "'");
      }
      if (const json* frame = member(a, "frame")) {
        r.X_LO = compasFrameFromJson(*frame, jsonPointerChild(p, "frame"));
      }
      out.attached.push_back(std::move(r));
    }
  }
  if (const json* options = member(request, "options")) {
    out.options = planOptionsFromJson(*options, "/options");
  }
  if (const json* async = member(request, "async")) {
    if (!async->is_boolean()) invalid("/async", "expected true or false");
    out.async = async->get<bool>();
  }
  return out;
}

ErrorCode planErrorCode(planning::PlanStatus status) {
  switch (status) {
    case planning::PlanStatus::kInvalidMotionPlan: return ErrorCode::kInvalidMotionPlan;
    case planning::PlanStatus::kTimedOut: return ErrorCode::kTimedOut;
    case planning::PlanStatus::kPreempted: return ErrorCode::kPreempted;
    case planning::PlanStatus::kStartStateInCollision: return ErrorCode::kStartStateInCollision;
    case planning::PlanStatus::kGoalInCollision: return ErrorCode::kGoalInCollision;
    case planning::PlanStatus::kNoIkSolution: return ErrorCode::kNoIkSolution;
    case planning::PlanStatus::kSucceeded:
    case planning::PlanStatus::kPlanningFailed: break;
  }
  return ErrorCode::kPlanningFailed;
}

json planResultJson(const robot::RobotModel& model, const planning::PlanResult& result) {
  const auto& t = result.timing;
  const json timing = {{"ik", t.ik_ms},
                       {"seed", t.seed_ms},
                       {"optimize", t.optimize_ms},
                       {"certify", t.certify_ms},
                       {"total", t.total_ms}};
  if (result.status != planning::PlanStatus::kSucceeded) {
    const ErrorCode code = planErrorCode(result.status);
    json failed = {{"status", "failed"},
                   {"error",
                    {{"code", static_cast<int>(code)},
                     {"name", errorName(code)},
                     {"message", result.message},
                     {"source", "planner"}}},
                   {"timing_ms", timing}};
    if (result.goal.size() > 0) failed["goal"] = {{"joint_values", jointVectorJson(result.goal)}};
    return failed;
  }
  const planning::Certificate& c = result.certificate;
  return {{"status", "succeeded"},
          {"trajectory", compasFabTrajectoryJson(model, result.trajectory, t.total_ms / 1000.0)},
          {"duration_s", result.trajectory.duration_s},
          {"goal", {{"joint_values", jointVectorJson(result.goal)}}},
          {"timing_ms", timing},
          {"clearance_m",
           {{"obstacle", result.sphere_clearance.obstacle_m},
            {"self", result.sphere_clearance.self_m}}},
          {"mesh_clearance_m",
           {{"obstacle", c.obstacle.distance_m},
            {"self", c.self.distance_m},
            {"arm", c.arm.distance_m},
            {"cable", c.cable.distance_m},
            {"envelope", c.envelope.distance_m}}},
          {"mesh_clearance_tolerance_m", c.tolerance_m},
          {"closest",
           {{"obstacle", clearanceJson(c.obstacle)},
            {"self", clearanceJson(c.self)},
            {"arm", clearanceJson(c.arm)},
            {"cable", cableClearanceJson(c.cable)},
            {"envelope", clearanceJson(c.envelope)}}},
          {"limits",
           {{"velocity_usage", result.trajectory.velocity_usage},
            {"acceleration_usage", result.trajectory.acceleration_usage}}},
          {"iterations", result.iterations},
          {"costs",
           {{"initial", result.initial_costs.byTerm()}, {"final", result.final_costs.byTerm()}}},
          {"certified_configurations", c.configurations},
          {"warnings", result.warnings}};
}

}  // namespace cast::api
