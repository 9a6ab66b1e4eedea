#include "cast/api/api_error.hpp"

#include <utility>

namespace cast::api {

const char* errorName(ErrorCode code) {
  switch (code) {
    case ErrorCode::kPlanningFailed: return "PLANNING_FAILED";
    case ErrorCode::kInvalidMotionPlan: return "INVALID_MOTION_PLAN";
    case ErrorCode::kTimedOut: return "TIMED_OUT";
    case ErrorCode::kPreempted: return "PREEMPTED";
    case ErrorCode::kStartStateInCollision: return "START_STATE_IN_COLLISION";
    case ErrorCode::kGoalInCollision: return "GOAL_IN_COLLISION";
    case ErrorCode::kInvalidGroupName: return "INVALID_GROUP_NAME";
    case ErrorCode::kInvalidRobotState: return "INVALID_ROBOT_STATE";
    case ErrorCode::kInvalidLinkName: return "INVALID_LINK_NAME";
    case ErrorCode::kInvalidObjectName: return "INVALID_OBJECT_NAME";
    case ErrorCode::kNoIkSolution: return "NO_IK_SOLUTION";
    case ErrorCode::kInvalidRequest: return "INVALID_REQUEST";
    case ErrorCode::kInvalidMesh: return "INVALID_MESH";
    case ErrorCode::kNotFound: return "NOT_FOUND";
    case ErrorCode::kUnauthorized: return "UNAUTHORIZED";
    case ErrorCode::kOverloaded: return "OVERLOADED";
    case ErrorCode::kInternalError: return "INTERNAL_ERROR";
    case ErrorCode::kMeasurementOutOfOrder: return "MEASUREMENT_OUT_OF_ORDER";
    case ErrorCode::kMeasurementFarFromPlan: return "MEASUREMENT_FAR_FROM_PLAN";
  }
  return "UNKNOWN";
}

ApiError::ApiError(ErrorCode code, std::string path, const std::string& message)
    : std::runtime_error((path.empty() ? std::string() : path + ": ") + message),
      code_(code),
      path_(std::move(path)),
      detail_(message) {}

}  // namespace cast::api
