#pragma once
// Assembly files (API.md "Assembly sequences"; `cast assemble`, later POST /v1/assemblies):
//   {"robot", "units"?, "objects", "field"?  (a scene, as in POST /v1/scenes),
//    "start": Configuration, "options"?: plan options,
//    "steps": [{"name", "maneuvers": [{"name", "goal" | "scripted": {"group", "joint", "delta"},
//               "pick"?: {"object", "link"}, "allow_contact"?: [object ids]}], "place"?: [ids]}]}
// `allow_contact` (an addition to API.md) names the objects a maneuver is meant to touch: the
// member a nail gun drives into, the rack a member is lifted from. Scripted deltas are at most
// 0.5 (m or rad). The whole sequence is checked before anything runs: every object id exists, a
// pick takes an object that is not already carried, a place releases one that is.

#include "cast/api/api_error.hpp"
#include "cast/api/scene_json.hpp"
#include "cast/planning/assembly.hpp"

#include <nlohmann/json_fwd.hpp>

namespace cast::api {

struct AssemblyRequest {
  Scene scene;
  planning::AssemblyTask task;
};

/// The scene part (robot, objects, field) of an assembly file.
Scene assemblySceneFromJson(const nlohmann::json& value, const SceneLimits& limits = {});

/// The task of an assembly file, for the scene's robot and objects.
/// @throws ApiError (kInvalidRequest, kInvalidGroupName, kInvalidLinkName, kInvalidObjectName)
///   with the JSON pointer of the field.
planning::AssemblyTask assemblyTaskFromJson(const nlohmann::json& value,
                                            const robot::RobotModel& model,
                                            const std::vector<std::string>& object_ids);

/// {"status": "succeeded"|"failed", "failure"?, "maneuvers": [{"step", "name", "kind":
/// "planned"|"scripted", ...planResultJson without the trajectory}], "steps": [{"name",
/// "planned", "scripted", "rrt_init_ms", "offline_generation_s", "clearance_m": {"sphere":
/// {"obstacle", "self"}, "mesh": {...}}, "place_update_ms"}], "final": {"joint_values"}}.
nlohmann::json assemblyResultJson(const robot::RobotModel& model,
                                  const planning::AssemblyTask& task,
                                  const planning::AssemblyResult& result);

}  // namespace cast::api
