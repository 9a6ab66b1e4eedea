#pragma once
// A handler's answer before it meets HTTP: a status and a JSON body. Handlers return Replies and
// throw api::ApiError; only http_server.cpp talks to cpp-httplib.

#include "cast/api/api_error.hpp"

#include <nlohmann/json.hpp>

#include <string>

namespace cast::server {

struct Reply {
  int status = 200;
  nlohmann::json body;
};

/// "source" of an error body: "request" for what the client sent, "server" for the service
/// (auth, limits, routes, faults).
inline constexpr const char* kSourceRequest = "request";
inline constexpr const char* kSourceServer = "server";

/// API.md's {"error": {"code", "name", "message", "source", "path"?}}; no "path" when empty.
nlohmann::json errorBody(api::ErrorCode code, const std::string& message, const char* source,
                         const std::string& path = {});

/// The HTTP status of an API error code: 400 request shape, 401, 404, 422 planning, 429, 501, 500.
int httpStatus(api::ErrorCode code);

/// An ApiError as a Reply (status from httpStatus, source "request" unless an auth/overload/
/// not-implemented/internal code).
Reply errorReply(const api::ApiError& error);

}  // namespace cast::server
