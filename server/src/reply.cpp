#include "reply.hpp"

#include <charconv>

namespace cast::server {

using api::ErrorCode;

nlohmann::json errorBody(ErrorCode code, const std::string& message, const char* source,
                         const std::string& path) {
  nlohmann::json error = {{"code", static_cast<int>(code)},
                          {"name", api::errorName(code)},
                          {"message", message},
                          {"source", source}};
  if (!path.empty()) error["path"] = path;
  return {{"error", std::move(error)}};
}

int httpStatus(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidRequest:
    case ErrorCode::kInvalidMesh:
    case ErrorCode::kInvalidGroupName:
    case ErrorCode::kInvalidRobotState:
    case ErrorCode::kInvalidLinkName:
    case ErrorCode::kInvalidObjectName: return 400;
    case ErrorCode::kUnauthorized: return 401;
    case ErrorCode::kNotFound: return 404;
    case ErrorCode::kOverloaded: return 429;
    case ErrorCode::kInternalError: return 500;
    case ErrorCode::kMeasurementOutOfOrder: return 409;
    case ErrorCode::kMeasurementFarFromPlan: return 422;
    case ErrorCode::kPlanningFailed:
    case ErrorCode::kInvalidMotionPlan:
    case ErrorCode::kTimedOut:
    case ErrorCode::kPreempted:
    case ErrorCode::kStartStateInCollision:
    case ErrorCode::kGoalInCollision:
    case ErrorCode::kNoIkSolution: return 422;
  }
  return 500;
}

Reply errorReply(const api::ApiError& error) {
  const int status = httpStatus(error.code());
  const bool service = status == 401 || status == 429 || status >= 500;
  Reply reply{status, errorBody(error.code(), error.detail(),
                                service ? kSourceServer : kSourceRequest, error.path())};
  if (const auto* later = dynamic_cast<const RetryLater*>(&error)) {
    reply.headers.emplace_back("Retry-After", std::to_string(later->retryAfterSeconds()));
  }
  return reply;
}

double queryNumber(const std::string& text, const char* name) {
  double value = 0.0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || ptr != end) {
    throw api::ApiError(ErrorCode::kInvalidRequest, std::string("/query/") + name,
                        "expected a number, got '" + text.substr(0, 64) + "'");
  }
  return value;
}

}  // namespace cast::server
