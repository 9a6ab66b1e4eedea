#include "cast/server/http_server.hpp"

#include "cast/server/request_metrics.hpp"
#include "cast/server/robot_catalog.hpp"
#include "reply.hpp"
#include "robot_routes.hpp"

#include <httplib.h>

#include <charconv>
#include <chrono>
#include <iostream>
#include <stdexcept>

namespace cast::server {

namespace {

using api::ErrorCode;
using Clock = std::chrono::steady_clock;
using httplib::Request;
using httplib::Response;
using HandlerResponse = httplib::Server::HandlerResponse;

// What the logger needs about the request this worker thread is serving: cpp-httplib runs the
// pre-routing handler, the route handler and the logger of one request on one thread.
struct RequestTrace {
  Clock::time_point start;
  const char* route = "unmatched";
  bool active = false;
};
thread_local RequestTrace t_trace;

void send(Response& res, const Reply& reply) {
  res.status = reply.status;
  res.set_content(reply.body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace),
                  "application/json");
}

// A rejection before the body was read (the connection closes after it: installGuards).
void reject(Response& res, int status, ErrorCode code, const std::string& message) {
  send(res, {status, errorBody(code, message, kSourceServer)});
}

Reply internalError() {
  return {500, errorBody(ErrorCode::kInternalError, "internal server error", kSourceServer)};
}

Reply notImplemented(const std::string& what) {
  return {501, errorBody(ErrorCode::kNotImplemented, what, kSourceServer)};
}

// Constant-time in the token's length, so the comparison does not leak a matching prefix.
bool sameSecret(const std::string& given, const std::string& expected) {
  if (given.size() != expected.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < given.size(); ++i) {
    diff |= static_cast<unsigned char>(given[i] ^ expected[i]);
  }
  return diff == 0;
}

// The error body for a status cpp-httplib produced itself (no route, unreadable request).
Reply libraryError(int status) {
  switch (status) {
    case 404: return {status, errorBody(ErrorCode::kNotFound, "no such route", kSourceServer)};
    case 413:
      return {status,
              errorBody(ErrorCode::kInvalidRequest, "request body too large", kSourceServer)};
    case 400:
    case 411:
    case 414:
    case 431:
      return {status, errorBody(ErrorCode::kInvalidRequest, "malformed request", kSourceServer)};
    default:
      if (status < 500) {
        return {status, errorBody(ErrorCode::kInvalidRequest, "request refused", kSourceServer)};
      }
      return {status, internalError().body};
  }
}

}  // namespace

struct HttpServer::Impl {
  explicit Impl(ServerOptions opts) : options(std::move(opts)) {}

  ServerOptions options;
  httplib::Server http;
  RobotCatalog catalog;
  RequestMetrics metrics;
  Clock::time_point started = Clock::now();

  double uptimeSeconds() const {
    return std::chrono::duration<double>(Clock::now() - started).count();
  }

  // Wraps a route: records its pattern for the metrics and turns every exception into an error
  // body, so a failing handler never takes the server down or leaks internals.
  template <typename Handler>
  httplib::Server::Handler route(const char* pattern, Handler handler) {
    return [pattern, handler](const Request& req, Response& res) {
      t_trace.route = pattern;
      try {
        send(res, handler(req));
      } catch (const api::ApiError& e) {
        send(res, errorReply(e));
      } catch (const std::exception& e) {
        std::cerr << "cast-server: " << req.method << " " << req.path << ": " << e.what() << "\n";
        send(res, internalError());
      } catch (...) {
        std::cerr << "cast-server: " << req.method << " " << req.path << ": unknown exception\n";
        send(res, internalError());
      }
    };
  }

  // Auth and body limits, before cpp-httplib reads the body.
  HandlerResponse admit(const Request& req, Response& res) {
    t_trace = {Clock::now(), "unmatched", true};
    const bool open_route = req.method == "GET" && req.path == "/v1/health";
    if (!options.token.empty() && !open_route &&
        !sameSecret(req.get_header_value("Authorization"), "Bearer " + options.token)) {
      res.set_header("WWW-Authenticate", "Bearer realm=\"cast\"");
      reject(res, 401, ErrorCode::kUnauthorized,
             req.has_header("Authorization") ? "wrong bearer token"
                                             : "missing Authorization: Bearer <token>");
      return HandlerResponse::Handled;
    }
    if (req.has_header("Transfer-Encoding")) {
      reject(res, 411, ErrorCode::kInvalidRequest,
             "Transfer-Encoding bodies are not accepted; send the body with Content-Length");
      return HandlerResponse::Handled;
    }
    if (!req.has_header("Content-Length")) {
      if (req.method == "POST" || req.method == "PUT" || req.method == "PATCH") {
        reject(res, 411, ErrorCode::kInvalidRequest, "Content-Length required");
        return HandlerResponse::Handled;
      }
      return HandlerResponse::Unhandled;
    }
    const std::string length_text = req.get_header_value("Content-Length");
    unsigned long long length = 0;
    const char* end = length_text.data() + length_text.size();
    const auto [ptr, ec] = std::from_chars(length_text.data(), end, length);
    if (length_text.empty() || ec != std::errc() || ptr != end) {
      reject(res, 400, ErrorCode::kInvalidRequest, "malformed Content-Length");
      return HandlerResponse::Handled;
    }
    if (length > options.max_body_bytes) {
      reject(res, 413, ErrorCode::kInvalidRequest,
             "request body of " + std::to_string(length) + " bytes exceeds the limit of " +
                 std::to_string(options.max_body_bytes) + " bytes");
      return HandlerResponse::Handled;
    }
    return HandlerResponse::Unhandled;
  }

  void installRoutes() {
    http.Get("/v1/health", route("/v1/health", [this](const Request&) {
               return Reply{
                   200,
                   {{"status", "ok"}, {"version", CAST_VERSION}, {"uptime_s", uptimeSeconds()}}};
             }));
    http.Get("/v1/version", route("/v1/version", [](const Request&) {
               return Reply{200, {{"version", CAST_VERSION}}};
             }));
    http.Get("/v1/robots",
             route("/v1/robots", [this](const Request&) { return listRobots(catalog); }));
    http.Get(R"(/v1/robots/([^/]+))", route("/v1/robots/{id}", [this](const Request& req) {
               return getRobot(catalog, req.matches[1].str());
             }));
    http.Get(R"(/v1/robots/([^/]+)/spheres)",
             route("/v1/robots/{id}/spheres", [this](const Request& req) {
               std::optional<std::string> joint_values;
               if (req.has_param("joint_values"))
                 joint_values = req.get_param_value("joint_values");
               return getRobotSpheres(catalog, req.matches[1].str(), joint_values);
             }));
    http.Post("/v1/scenes", route("/v1/scenes", [](const Request&) {
                return notImplemented("scenes arrive with persistence");
              }));
    http.Post(R"(/v1/plans/([^/]+)/measurements)",
              route("/v1/plans/{id}/measurements", [](const Request&) {
                return notImplemented("measurements arrive with the STEAP work");
              }));
    http.Get(R"(/v1/plans/([^/]+)/events)", route("/v1/plans/{id}/events", [](const Request&) {
               return notImplemented("plan events arrive with the STEAP work (measurements)");
             }));
    // Prometheus text, not JSON: handled outside route()'s Reply, with the same fault guard.
    http.Get("/metrics", [this](const Request&, Response& res) {
      t_trace.route = "/metrics";
      try {
        res.set_content(metrics.prometheusText(uptimeSeconds()), "text/plain; version=0.0.4");
      } catch (...) {
        send(res, internalError());
      }
    });
  }

  void installGuards() {
    http.set_payload_max_length(options.max_body_bytes);
    // One request per connection. cpp-httplib 0.11.4 cannot close a connection from a handler,
    // and a request refused before its body was read leaves that body on the socket, where a
    // kept-alive connection would parse it as the next request. Planning requests are long, so
    // losing keep-alive costs little.
    http.set_keep_alive_max_count(1);
    http.set_pre_routing_handler(httplib::Server::HandlerWithResponse(
        [this](const Request& req, Response& res) { return admit(req, res); }));
    http.set_error_handler(httplib::Server::HandlerWithResponse([](const Request&, Response& res) {
      if (!res.body.empty()) return HandlerResponse::Unhandled;
      send(res, libraryError(res.status));
      return HandlerResponse::Handled;
    }));
    // Without it cpp-httplib puts what() into a response header.
    http.set_exception_handler(
        [](const Request&, Response& res, std::exception_ptr) { send(res, internalError()); });
    // Recorded before the response is written (the logger runs after it, when the client may
    // already have asked for /metrics).
    http.set_post_routing_handler([this](const Request& req, Response& res) {
      const double seconds =
          t_trace.active ? std::chrono::duration<double>(Clock::now() - t_trace.start).count()
                         : 0.0;
      metrics.record(req.method, t_trace.active ? t_trace.route : "unmatched", res.status, seconds);
      t_trace.active = false;
    });
  }
};

HttpServer::HttpServer(ServerOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {
  impl_->installGuards();
  impl_->installRoutes();
}

HttpServer::~HttpServer() = default;

int HttpServer::bind() {
  const ServerOptions& o = impl_->options;
  int port = o.port;
  if (o.port == 0) {
    port = impl_->http.bind_to_any_port(o.host);
  } else if (!impl_->http.bind_to_port(o.host, o.port)) {
    port = -1;
  }
  if (port <= 0) {
    throw std::runtime_error("cannot listen on " + o.host + ":" + std::to_string(o.port));
  }
  return port;
}

void HttpServer::serve() {
  impl_->http.listen_after_bind();
}

void HttpServer::stop() {
  impl_->http.stop();
}

}  // namespace cast::server
