#pragma once
// Executions in API.md's shape ("Executions"): measurement batches in, and the plan's optimized
// support states (PlanResult::Optimized) as stored JSON.
//
// A batch: {"measurements": [{"t": 1.25, "joint_values": [...], "group"?: "robot1",
//   "joint_velocities"?: [...], "sigma"?: s | [...], "sigma_velocity"?: s | [...]}, ...]}
// (or one measurement object at the top level). t is execution time (s from the execution's
// start), strictly increasing within the batch; joint_values are all joints in the stacked
// order, or the named group's in its order. sigma defaults to the encoders' and scales' figures
// (docs/execution.md): kSigmaRevolute for revolute joints, kSigmaPrismatic for prismatic ones,
// kSigmaVelocity for velocities. At most kMaxBatch measurements.

#include "cast/api/api_error.hpp"
#include "cast/planning/execution.hpp"
#include "cast/planning/pipeline.hpp"
#include "cast/robot/robot_model.hpp"

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include <vector>

namespace cast::api {

inline constexpr double kSigmaRevolute = 5e-4;   ///< rad
inline constexpr double kSigmaPrismatic = 5e-4;  ///< m
inline constexpr double kSigmaVelocity = 1e-2;   ///< rad/s or m/s
inline constexpr std::size_t kMaxBatch = 1000;

/// @throws ApiError kInvalidRequest with the field's JSON pointer ("/measurements/2/sigma"), or
/// kInvalidGroupName, or kMeasurementOutOfOrder for times that do not increase within the batch.
std::vector<planning::ExecutionMeasurement> measurementsFromJson(const nlohmann::json& body,
                                                                 const robot::RobotModel& model);

nlohmann::json optimizedJson(const planning::PlanResult::Optimized& optimized);
/// @throws ApiError kInvalidRequest (path "/optimized/...") for a malformed stored value.
planning::PlanResult::Optimized optimizedFromJson(const nlohmann::json& value, int dof);

}  // namespace cast::api
