#pragma once
// A handler's answer before it meets HTTP: a status and a JSON body. Handlers return Replies and
// throw api::ApiError; only http_server.cpp talks to cpp-httplib.

#include "cast/api/api_error.hpp"

#include <nlohmann/json.hpp>

#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace cast::server {

struct Reply {
  Reply() = default;
  Reply(int status_code, nlohmann::json json_body)
      : status(status_code), body(std::move(json_body)) {}

  int status = 200;
  nlohmann::json body;
  /// When set, sent instead of `body` with `content_type` (CSV trajectories).
  std::optional<std::string> text;
  /// When set, writes the body (instead of `body` or `text`, with `content_type`) in pieces as
  /// they are made, to the client as they come (chunked): large answers in bounded memory. Each
  /// piece goes to `sink`, which is false once the client has gone; returns false then.
  using Sink = std::function<bool(std::string_view)>;
  std::function<bool(const Sink& sink)> write;
  std::string content_type = "application/json";
  std::vector<std::pair<std::string, std::string>> headers;  ///< e.g. Retry-After
};

/// An overload refusal (429 OVERLOADED, source "server") with its Retry-After in seconds.
class RetryLater : public api::ApiError {
 public:
  RetryLater(const std::string& message, int retry_after_s)
      : api::ApiError(api::ErrorCode::kOverloaded, "", message), retry_after_s_(retry_after_s) {}
  int retryAfterSeconds() const { return retry_after_s_; }

 private:
  int retry_after_s_;
};

/// "source" of an error body: "request" for what the client sent, "server" for the service
/// (auth, limits, routes, faults).
inline constexpr const char* kSourceRequest = "request";
inline constexpr const char* kSourceServer = "server";

/// API.md's {"error": {"code", "name", "message", "source", "path"?}}; no "path" when empty.
nlohmann::json errorBody(api::ErrorCode code, const std::string& message, const char* source,
                         const std::string& path = {});

/// The HTTP status of an API error code: 400 request shape, 401, 404, 409 (measurements
/// out of order), 422 planning (and measurements far from the plan), 429, 500.
int httpStatus(api::ErrorCode code);

/// A query parameter `name` that must be a number (its range is checked where it is used;
/// "inf" and "nan" parse, so check finiteness there too).
/// @throws api::ApiError kInvalidRequest at "/query/<name>": "expected a number, got 'x'".
double queryNumber(const std::string& text, const char* name);

/// An ApiError as a Reply (status from httpStatus, source "request" unless an auth/overload/
/// not-implemented/internal code).
Reply errorReply(const api::ApiError& error);

}  // namespace cast::server
