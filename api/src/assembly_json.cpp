#include "cast/api/assembly_json.hpp"

#include "cast/api/json_path.hpp"
#include "cast/api/plan_json.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <set>

namespace cast::api {
namespace {

using json = nlohmann::json;

[[noreturn]] void invalid(const std::string& path, const std::string& message) {
  throw ApiError(ErrorCode::kInvalidRequest, path, message);
}

const json& required(const json& object, const std::string& path, const char* key,
                     const char* what) {
  if (!object.is_object() || !object.contains(key)) {
    invalid(jsonPointerChild(path, key), std::string("is required (") + what + ")");
  }
  return object.at(key);
}

std::string nonEmptyString(const json& value, const std::string& path) {
  if (!value.is_string() || value.get_ref<const std::string&>().empty()) {
    invalid(path, "expected a non-empty string");
  }
  return value.get<std::string>();
}

std::string objectId(const json& value, const std::string& path,
                     const std::vector<std::string>& object_ids) {
  std::string id = nonEmptyString(value, path);
  if (std::find(object_ids.begin(), object_ids.end(), id) == object_ids.end()) {
    throw ApiError(ErrorCode::kInvalidObjectName, path, "the scene has no object '" + id + "'");
  }
  return id;
}

planning::ScriptedMove scriptedFromJson(const json& value, const std::string& path,
                                        const robot::RobotModel& model) {
  if (!value.is_object()) invalid(path, "expected {\"group\", \"joint\", \"delta\"}");
  planning::ScriptedMove move;
  const std::string group_path = jsonPointerChild(path, "group");
  move.group = nonEmptyString(required(value, path, "group", "a group name"), group_path);
  const robot::Group* group = model.findGroup(move.group);
  if (group == nullptr) {
    throw ApiError(ErrorCode::kInvalidGroupName, group_path, "unknown group '" + move.group + "'");
  }
  const std::string joint_path = jsonPointerChild(path, "joint");
  const std::string joint =
      nonEmptyString(required(value, path, "joint", "a joint name"), joint_path);
  const std::optional<int> index = model.findJoint(joint);
  const int q = index ? model.joints()[static_cast<std::size_t>(*index)].q_index : -1;
  if (q < 0 ||
      std::find(group->q_indices.begin(), group->q_indices.end(), q) == group->q_indices.end()) {
    invalid(joint_path, "'" + joint + "' is not an actuated joint of group '" + move.group + "'");
  }
  move.joint = q;
  const std::string delta_path = jsonPointerChild(path, "delta");
  const json& delta = required(value, path, "delta", "a number");
  if (!delta.is_number() || !std::isfinite(delta.get<double>()) || delta.get<double>() == 0.0 ||
      std::abs(delta.get<double>()) > 0.5) {
    invalid(delta_path, "expected a non-zero number of at most 0.5 (m or rad)");
  }
  move.delta = delta.get<double>();
  return move;
}

json withoutTrajectory(json plan) {
  plan.erase("trajectory");
  return plan;
}

}  // namespace

Scene assemblySceneFromJson(const json& value, const SceneLimits& limits) {
  return sceneFromJson(value, "", limits, {"start", "options", "steps"});
}

planning::AssemblyTask assemblyTaskFromJson(const json& value, const robot::RobotModel& model,
                                            const std::vector<std::string>& object_ids) {
  planning::AssemblyTask task;
  std::vector<int> all(static_cast<std::size_t>(model.dof()));
  for (int i = 0; i < model.dof(); ++i) all[static_cast<std::size_t>(i)] = i;
  task.start =
      configurationFromJson(required(value, "", "start", "a configuration"), "/start", model, all);
  if (value.contains("options"))
    task.options = planOptionsFromJson(value.at("options"), "/options");
  const json& steps = required(value, "", "steps", "a list of steps");
  if (!steps.is_array() || steps.empty()) invalid("/steps", "expected a non-empty list of steps");
  std::set<std::string> carried;
  for (std::size_t s = 0; s < steps.size(); ++s) {
    const std::string step_path = jsonPointerChild("/steps", s);
    const json& step = steps.at(s);
    if (!step.is_object()) invalid(step_path, "expected {\"name\", \"maneuvers\", \"place\"?}");
    planning::AssemblyStep out;
    out.name = nonEmptyString(required(step, step_path, "name", "a string"),
                              jsonPointerChild(step_path, "name"));
    const std::string maneuvers_path = jsonPointerChild(step_path, "maneuvers");
    const json& maneuvers = required(step, step_path, "maneuvers", "a list of maneuvers");
    if (!maneuvers.is_array() || maneuvers.empty()) {
      invalid(maneuvers_path, "expected a non-empty list of maneuvers");
    }
    for (std::size_t m = 0; m < maneuvers.size(); ++m) {
      const std::string p = jsonPointerChild(maneuvers_path, m);
      const json& maneuver = maneuvers.at(m);
      if (!maneuver.is_object()) invalid(p, "expected a maneuver object");
      planning::Maneuver man;
      man.name =
          nonEmptyString(required(maneuver, p, "name", "a string"), jsonPointerChild(p, "name"));
      const bool has_goal = maneuver.contains("goal");
      const bool has_script = maneuver.contains("scripted");
      if (has_goal == has_script) invalid(p, "expected exactly one of \"goal\" and \"scripted\"");
      if (has_goal) {
        man.goal = goalFromJson(maneuver.at("goal"), jsonPointerChild(p, "goal"), model);
      } else {
        man.scripted =
            scriptedFromJson(maneuver.at("scripted"), jsonPointerChild(p, "scripted"), model);
      }
      if (maneuver.contains("pick")) {
        const std::string pick_path = jsonPointerChild(p, "pick");
        const json& pick = maneuver.at("pick");
        planning::Pick out_pick;
        out_pick.object = objectId(required(pick, pick_path, "object", "an object id"),
                                   jsonPointerChild(pick_path, "object"), object_ids);
        const std::string link_path = jsonPointerChild(pick_path, "link");
        out_pick.link = nonEmptyString(required(pick, pick_path, "link", "a link name"), link_path);
        if (!model.findLink(out_pick.link)) {
          throw ApiError(ErrorCode::kInvalidLinkName, link_path,
                         "the robot has no link '" + out_pick.link + "'");
        }
        if (!carried.insert(out_pick.object).second) {
          invalid(jsonPointerChild(pick_path, "object"),
                  "'" + out_pick.object + "' is already carried");
        }
        man.pick = out_pick;
      }
      if (maneuver.contains("allow_contact")) {
        const std::string allow_path = jsonPointerChild(p, "allow_contact");
        const json& allow = maneuver.at("allow_contact");
        if (!allow.is_array()) invalid(allow_path, "expected a list of object ids");
        for (std::size_t i = 0; i < allow.size(); ++i) {
          man.allow_contact.push_back(
              objectId(allow.at(i), jsonPointerChild(allow_path, i), object_ids));
        }
      }
      out.maneuvers.push_back(std::move(man));
    }
    if (step.contains("place")) {
      const std::string place_path = jsonPointerChild(step_path, "place");
      const json& place = step.at("place");
      if (!place.is_array()) invalid(place_path, "expected a list of object ids");
      for (std::size_t i = 0; i < place.size(); ++i) {
        const std::string id = objectId(place.at(i), jsonPointerChild(place_path, i), object_ids);
        if (carried.erase(id) == 0) {
          invalid(jsonPointerChild(place_path, i), "'" + id + "' is not carried at this step");
        }
        out.place.push_back(id);
      }
    }
    task.steps.push_back(std::move(out));
  }
  return task;
}

json assemblyResultJson(const robot::RobotModel& model, const planning::AssemblyTask& task,
                        const planning::AssemblyResult& result) {
  json maneuvers = json::array();
  for (const planning::ManeuverResult& m : result.maneuvers) {
    json entry = withoutTrajectory(planResultJson(model, m.plan));
    entry["step"] = task.steps[m.step].name;
    entry["name"] = m.name;
    entry["kind"] = m.scripted ? "scripted" : "planned";
    maneuvers.push_back(std::move(entry));
  }
  json steps = json::array();
  for (const planning::StepSummary& s : result.steps) {
    steps.push_back(
        {{"name", s.name},
         {"planned", s.planned},
         {"scripted", s.scripted},
         {"rrt_init_ms", s.rrt_init_ms},
         {"offline_generation_s", s.offline_generation_s},
         {"clearance_m",
          {{"sphere", {{"obstacle", s.sphere_obstacle_m}, {"self", s.sphere_self_m}}},
           {"mesh",
            {{"obstacle", s.mesh_obstacle_m},
             {"self", s.mesh_self_m},
             {"cable", std::isnan(s.mesh_cable_m) ? json(nullptr) : json(s.mesh_cable_m)}}}}},
         {"place_update_ms", s.place_update_ms}});
  }
  json final_q = json::array();
  for (Eigen::Index i = 0; i < result.final_configuration.size(); ++i) {
    final_q.push_back(result.final_configuration[i]);
  }
  json out = {{"status", result.succeeded ? "succeeded" : "failed"},
              {"maneuvers", std::move(maneuvers)},
              {"steps", std::move(steps)},
              {"final", {{"joint_values", std::move(final_q)}}}};
  if (!result.succeeded) out["failure"] = result.failure;
  return out;
}

}  // namespace cast::api
