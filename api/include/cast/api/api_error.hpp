#pragma once
// The typed error of the API layer: what a request did wrong, where (a JSON pointer into the
// request), and the code of API.md's error table. The server maps it to an HTTP status; the CLI
// prints it and exits with status 2.

#include <stdexcept>
#include <string>

namespace cast::api {

/// API.md's error codes (MoveIt's MoveItErrorCodes where one exists).
enum class ErrorCode : int {
  kPlanningFailed = -1,
  kInvalidMotionPlan = -2,
  kTimedOut = -6,
  kPreempted = -7,
  kStartStateInCollision = -10,
  kGoalInCollision = -12,
  kInvalidGroupName = -15,
  kInvalidRobotState = -17,
  kInvalidLinkName = -18,
  kInvalidObjectName = -19,
  kNoIkSolution = -31,
  kInvalidRequest = -100,
  kInvalidMesh = -101,
  kNotFound = -104,
  kUnauthorized = -105,
  kOverloaded = -106,
  /// An unexpected server fault (HTTP 500); the message never carries internals.
  kInternalError = -108,
  /// A measurement at or before the execution's last one (HTTP 409).
  kMeasurementOutOfOrder = -109,
  /// A measurement too far from the trajectory being executed, or in collision: a collision, the
  /// wrong robot or the wrong plan; it is not folded in (HTTP 422).
  kMeasurementFarFromPlan = -110,
};

/// "INVALID_REQUEST", "INVALID_MESH", ...
const char* errorName(ErrorCode code);

class ApiError : public std::runtime_error {
 public:
  /// `path` is a JSON pointer ("/objects/2/mesh/data/vertex/7"); `message` says what was
  /// expected ("expected 3 finite numbers, got 2").
  ApiError(ErrorCode code, std::string path, const std::string& message);

  ErrorCode code() const { return code_; }
  const std::string& path() const { return path_; }
  /// The message without the path prefix.
  const std::string& detail() const { return detail_; }

 private:
  ErrorCode code_;
  std::string path_;
  std::string detail_;
};

}  // namespace cast::api
