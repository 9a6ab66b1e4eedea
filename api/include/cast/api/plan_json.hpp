#pragma once
// Plan requests and responses in API.md's shape ("Plans"), shared by `cast plan` and the server:
//  - configurations: a COMPAS Configuration (compas_robots/Configuration or the 1.x
//    compas.robots/Configuration, either envelope, or bare) or {"joint_values": [...],
//    "joint_names": [...]?}. Without names the values are in the expected order (the stacked
//    order for a start, the group's order for a group goal); with names any order, every
//    expected joint exactly once, no others;
//  - goals: {"robot1": {"frame": Frame, "tool"?} | {"configuration": Configuration}, ...} (groups
//    left out stay where they are) or one full Configuration;
//  - options (all optional): the table of plan_options.hpp (planOptionsFromJson).
// Every field is checked (type, range, finiteness, names); errors are ApiError kInvalidRequest
// (or kInvalidGroupName / kInvalidLinkName) with the JSON pointer of the field.

#include "cast/api/api_error.hpp"
#include "cast/api/plan_options.hpp"
#include "cast/api/scene_json.hpp"
#include "cast/planning/pipeline.hpp"
#include "cast/robot/robot_model.hpp"

#include <Eigen/Geometry>
#include <nlohmann/json_fwd.hpp>

#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace cast::api {

/// A configuration of the joints `q_indices` (stacked indices) at `path`.
Eigen::VectorXd configurationFromJson(const nlohmann::json& value, const std::string& path,
                                      const robot::RobotModel& model,
                                      std::span<const int> q_indices);

/// Goals at `path` (see above). @throws ApiError kInvalidGroupName for an unknown group.
std::map<std::string, planning::GroupGoal> goalFromJson(const nlohmann::json& value,
                                                        const std::string& path,
                                                        const robot::RobotModel& model);

struct AttachRequest {
  std::string object;
  std::string link;
  std::optional<Eigen::Isometry3d> X_LO;  ///< "frame": object frame in the link frame
};

/// The scene of a plan request: inline (decoded) or a scene id with an optional revision.
struct SceneReference {
  std::optional<Scene> inline_scene;
  std::string id;
  int revision = 0;  ///< 0: the latest
};

struct PlanRequest {
  Eigen::VectorXd start;
  std::map<std::string, planning::GroupGoal> goal;
  std::vector<AttachRequest> attached;
  planning::PlanOptions options;
  bool async = false;
};

/// "scene" of a plan request (an inline scene is decoded with `limits`).
SceneReference sceneReferenceFromJson(const nlohmann::json& request,
                                      const SceneLimits& limits = {});

/// The rest of a plan request, for the scene's robot. Attached objects are checked against
/// `object_ids` (the scene's objects): kInvalidObjectName otherwise.
PlanRequest planRequestFromJson(const nlohmann::json& request, const robot::RobotModel& model,
                                const std::vector<std::string>& object_ids);

/// The body of a plan answer: on success {"status": "succeeded", "trajectory" (compas_fab's
/// JointTrajectory, trajectory_formats.hpp), "duration_s", "goal": {"joint_values"},
/// "timing_ms": {"ik","seed","optimize","certify","total"}, "clearance_m": {"obstacle","self"}
/// (sphere level), "mesh_clearance_m": {"obstacle","self","arm"} (arm: the pairs of one arm
/// only the meshes check), "closest": {"obstacle": {"distance_m","time_s","link","other"},
/// "self": {...}, "arm": {...}},
/// "limits": {"velocity_usage","acceleration_usage"}, "iterations", "costs": {"initial","final"}
/// (the optimizer's error by term, planning::CostReport; empty for scripted moves), "warnings"};
/// otherwise API.md's
/// error {"error": {"code","name","message","source": "planner"}} with the timing (and the goal
/// configuration when IK got that far).
nlohmann::json planResultJson(const robot::RobotModel& model, const planning::PlanResult& result);

/// The error code of a plan status (kPlanningFailed for kSucceeded is never asked for).
ErrorCode planErrorCode(planning::PlanStatus status);

}  // namespace cast::api
