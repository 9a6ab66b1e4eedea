#include "cast/server/http_server.hpp"

#include "cast/api/json_parse.hpp"
#include "cast/server/request_metrics.hpp"
#include "cast/server/robot_catalog.hpp"
#include "connections.hpp"
#include "execution_service.hpp"
#include "memory.hpp"
#include "plan_service.hpp"
#include "reply.hpp"
#include "robot_routes.hpp"
#include "robot_service.hpp"
#include "scene_service.hpp"
#include "store.hpp"
#include "viewer_files.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <stdexcept>
#include <thread>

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
  for (const auto& [name, value] : reply.headers) res.set_header(name, value);
  if (reply.write) {
    auto writer = std::make_shared<std::function<bool(const Reply::Sink&)>>(reply.write);
    res.set_chunked_content_provider(
        reply.content_type, [writer](std::size_t, httplib::DataSink& sink) {
          std::size_t written = 0;
          bool whole = false;
          try {
            whole = (*writer)([&sink, &written](std::string_view piece) {
              written += piece.size();
              return piece.empty() || sink.write(piece.data(), piece.size());
            });
          } catch (const std::exception& e) {
            // The status line has gone: the client sees a body cut short (no last chunk).
            std::cerr << "cast-server: writing an answer: " << e.what() << "\n";
          }
          *writer = nullptr;  // what the answer was made from goes first, then back to the system
          if (written >= kLargeWorkBytes) releaseFreedMemory();
          if (!whole) return false;
          sink.done();
          return true;
        });
    return;
  }
  if (reply.text) {
    res.set_content(*reply.text, reply.content_type);
    return;
  }
  res.set_content(reply.body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace),
                  "application/json");
}

nlohmann::json bodyJson(const Request& req) {
  return api::parseJson(req.body);
}

// ?revision=r: a positive integer, or 0 (the latest) when absent.
int revisionParameter(const Request& req) {
  if (!req.has_param("revision")) return 0;
  const std::string text = req.get_param_value("revision");
  int value = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || ptr != end || value < 1) {
    throw api::ApiError(ErrorCode::kInvalidRequest, "/query/revision",
                        "expected a positive integer, got '" + text + "'");
  }
  return value;
}

std::optional<std::string> parameter(const Request& req, const char* name) {
  if (!req.has_param(name)) return std::nullopt;
  return req.get_param_value(name);
}

std::string sseEvent(const char* event, const nlohmann::json& data) {
  return std::string("event: ") + event +
         "\ndata: " + data.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n\n";
}

int workerCount(int requested) {
  if (requested > 0) return requested;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

// Enough HTTP threads that waiting synchronous plans (at most the planning pool and its queue)
// and event streams (capped) still leave 8 for health checks and quick reads.
int httpThreads(const ServerOptions& options) {
  return workerCount(options.workers) + options.max_queue + options.max_event_streams + 8;
}

// PostgreSQL connections: one per planning worker (each stores its results) and 8 for the HTTP
// threads' reads and writes, which are short; more requests wait for one. (SQLite has one.)
int storeConnections(const ServerOptions& options) {
  return workerCount(options.workers) + 8;
}

// Mesh files are imported by cast-mesh-import (built beside this server; CAST_MESH_IMPORT in the
// environment overrides where it is) in a child process with --import-mb and --import-s.
api::SceneLimits sceneDecoding(const ServerOptions& options) {
  api::SceneLimits limits;
  const char* helper = std::getenv("CAST_MESH_IMPORT");
  limits.isolation.helper = helper != nullptr && *helper != '\0' ? helper : CAST_MESH_IMPORT;
  if (::access(limits.isolation.helper.c_str(), X_OK) != 0) {
    throw std::runtime_error("the mesh importer '" + limits.isolation.helper.string() +
                             "' is missing or not executable (set CAST_MESH_IMPORT)");
  }
  limits.isolation.memory_mb = options.import_mb;
  limits.import_time_limit_s = options.import_s;
  return limits;
}

// Uploaded cells' meshes are decoded as the scenes' are, under the same budgets.
api::RobotUploadLimits robotUploads(const ServerOptions& options) {
  const api::SceneLimits scenes = sceneDecoding(options);
  api::RobotUploadLimits limits;
  limits.per_mesh = scenes.per_mesh;
  limits.max_total_triangles = scenes.max_total_triangles;
  limits.isolation = scenes.isolation;
  limits.import_time_limit_s = scenes.import_time_limit_s;
  return limits;
}

ConnectionLimits connectionLimits(const ServerOptions& options) {
  ConnectionLimits limits;
  limits.header_timeout = std::chrono::seconds(options.header_timeout_s);
  limits.body_timeout = std::chrono::seconds(options.body_timeout_s);
  return limits;
}

std::filesystem::path dataDirectory(const std::string& dir) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) throw std::runtime_error("cannot create the data directory '" + dir + "'");
  return dir;
}

// An exclusive lock on DIR/cast.lock for the process's lifetime (the kernel drops it when the
// process dies, kill -9 included): a second server on the same data would fail the first one's
// running jobs as interrupted at its start.
class DataDirLock {
 public:
  explicit DataDirLock(const std::filesystem::path& dir) {
    const std::string file = (dir / "cast.lock").string();
    fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw std::runtime_error("cannot open '" + file + "'");
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw std::runtime_error("the data directory '" + dir.string() +
                               "' is in use by another cast-server");
    }
  }
  ~DataDirLock() { ::close(fd_); }
  DataDirLock(const DataDirLock&) = delete;
  DataDirLock& operator=(const DataDirLock&) = delete;

 private:
  int fd_ = -1;
};

// One of the --max-event-streams open event streams, given back when the stream's response is
// gone (the content provider that holds it is destroyed).
class EventStreamSlot {
 public:
  static std::shared_ptr<EventStreamSlot> take(std::atomic<int>& open, int limit) {
    if (open.fetch_add(1) >= limit) {
      open.fetch_sub(1);
      return nullptr;
    }
    return std::shared_ptr<EventStreamSlot>(new EventStreamSlot(open));
  }
  ~EventStreamSlot() { open_.fetch_sub(1); }
  EventStreamSlot(const EventStreamSlot&) = delete;
  EventStreamSlot& operator=(const EventStreamSlot&) = delete;

 private:
  explicit EventStreamSlot(std::atomic<int>& open) : open_(open) {}
  std::atomic<int>& open_;
};

// A rejection before the body was read (every connection serves one request and closes:
// connections.hpp).
void reject(Response& res, int status, ErrorCode code, const std::string& message) {
  send(res, {status, errorBody(code, message, kSourceServer)});
}

Reply internalError() {
  return {500, errorBody(ErrorCode::kInternalError, "internal server error", kSourceServer)};
}

std::string asciiLower(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

// The credentials of "Bearer <token>": the scheme is case-insensitive (RFC 7235 2.1), one or more
// spaces follow it. Empty for any other scheme.
std::string bearerCredentials(const std::string& authorization) {
  const std::size_t space = authorization.find(' ');
  if (space == std::string::npos || asciiLower(authorization.substr(0, space)) != "bearer") {
    return {};
  }
  const std::size_t start = authorization.find_first_not_of(' ', space);
  return start == std::string::npos ? std::string() : authorization.substr(start);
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
  explicit Impl(ServerOptions opts)
      : options(std::move(opts)),
        http(connectionLimits(options), httpThreads(options)),
        data_dir(dataDirectory(options.data_dir)),
        data_lock(data_dir),
        catalog(data_dir / "cache"),
        store(options.store.empty() ? "sqlite:" + (data_dir / "cast.db").string() : options.store,
              storeConnections(options), options.lease_s),
        scenes(store, catalog,
               {data_dir / "fields", std::uintmax_t{options.max_cache_mb} << 20,
                (options.max_field_mb << 20) / sizeof(float), workerCount(options.workers)},
               sceneDecoding(options)),
        plans(store, scenes, catalog,
              {workerCount(options.workers), options.max_queue, options.max_plan_time_s}) {
    // Alone on its data, a server fails what its last run left; on a shared store those jobs
    // are other servers' while their leases hold, and claimed once they expire.
    if (!store.shared()) plans.failInterruptedJobs();
    robots.restore();
    plans.start();
  }
  ~Impl() { plans.stopCoordinator(); }  // before the services it calls go

  ServerOptions options;
  GuardedHttpServer http;
  RequestMetrics metrics;
  Clock::time_point started = Clock::now();
  std::filesystem::path data_dir;
  DataDirLock data_lock;
  RobotCatalog catalog;  // its fitted geometry cached in data_dir / "cache"
  Store store;
  SceneService scenes;
  PlanService plans;
  ExecutionService executions{store, plans};
  RobotService robots{store, catalog, plans, data_dir / "robot-meshes", robotUploads(options)};
  std::atomic<int> event_streams{0};
  std::atomic<bool> served{false};  // serve() has returned

  std::filesystem::path viewerDirectory() const {
    return options.viewer_dir.empty() ? std::filesystem::path(CAST_VIEWER_DIR)
                                      : std::filesystem::path(options.viewer_dir);
  }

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
      } catch (const StoreUnavailable& e) {
        std::cerr << "cast-server: " << req.method << " " << req.path << ": " << e.what() << "\n";
        Reply busy{503, errorBody(ErrorCode::kOverloaded,
                                  "the database cannot be reached: nothing of this request was "
                                  "stored; retry",
                                  kSourceServer)};
        busy.headers.emplace_back("Retry-After", "2");
        send(res, busy);
      } catch (const StoreFull& e) {
        std::cerr << "cast-server: " << req.method << " " << req.path << ": " << e.what() << "\n";
        send(res, {507, errorBody(ErrorCode::kInternalError,
                                  "the server's disk is full: nothing of this request was stored; "
                                  "free space in the data directory and retry",
                                  kSourceServer)});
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
    // The viewer's static files hold no data: a browser loads them without the token and the
    // page sends it with every API call (docs/viewer.md).
    const bool open_route =
        req.method == "GET" &&
        (req.path == "/v1/health" || req.path == "/viewer" || req.path.rfind("/viewer/", 0) == 0);
    if (!options.token.empty() && !open_route &&
        !sameSecret(bearerCredentials(req.get_header_value("Authorization")), options.token)) {
      res.set_header("WWW-Authenticate", "Bearer realm=\"cast\"");
      reject(res, 401, ErrorCode::kUnauthorized,
             req.has_header("Authorization") ? "wrong bearer token"
                                             : "missing Authorization: Bearer <token>");
      return HandlerResponse::Handled;
    }
    return admitBody(req, res);
  }

  // The body's framing and size, from its headers: one Content-Length within --max-body-mb.
  HandlerResponse admitBody(const Request& req, Response& res) {
    if (req.has_header("Transfer-Encoding")) {
      reject(res, 411, ErrorCode::kInvalidRequest,
             "Transfer-Encoding bodies are not accepted; send the body with Content-Length");
      return HandlerResponse::Handled;
    }
    const std::string content_type = req.get_header_value("Content-Type");
    if (asciiLower(content_type).rfind("multipart/", 0) == 0) {
      reject(res, 415, ErrorCode::kInvalidRequest,
             "Content-Type '" + content_type +
                 "' is not accepted: send the body as application/json (meshes inside it, as "
                 "COMPAS JSON or base64 files)");
      return HandlerResponse::Handled;
    }
    if (req.get_header_value_count("Content-Length") > 1) {
      const auto [first, last] = req.headers.equal_range("Content-Length");
      for (auto it = first; it != last; ++it) {
        if (it->second != first->second) {
          reject(res, 400, ErrorCode::kInvalidRequest,
                 "conflicting Content-Length headers ('" + first->second + "' and '" + it->second +
                     "')");
          return HandlerResponse::Handled;
        }
      }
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
    installServiceRoutes();
    installRobotAndSceneRoutes();
    installPlanRoutes();
    installJobAndExecutionRoutes();
  }

  // Health, version, metrics and the viewer's files.
  void installServiceRoutes() {
    http.Get("/v1/health", route("/v1/health", [this](const Request&) {
               return Reply{
                   200,
                   {{"status", "ok"}, {"version", CAST_VERSION}, {"uptime_s", uptimeSeconds()}}};
             }));
    http.Get("/v1/version", route("/v1/version", [](const Request&) {
               return Reply{200, {{"version", CAST_VERSION}}};
             }));
    http.Get("/viewer", [](const Request&, Response& res) {
      t_trace.route = "/viewer/";
      res.set_redirect("/viewer/", 301);
    });
    http.Get(R"(/viewer/(.*))", route("/viewer/", [this](const Request& req) {
               return viewerFile(viewerDirectory(), req.matches[1].str());
             }));
    // Prometheus text, not JSON: handled outside route()'s Reply, with the same fault guard.
    http.Get("/metrics", [this](const Request&, Response& res) {
      t_trace.route = "/metrics";
      try {
        res.set_content(metrics.prometheusText(uptimeSeconds()) + plans.metricsText(),
                        "text/plain; version=0.0.4");
      } catch (...) {
        send(res, internalError());
      }
    });
  }

  void installRobotAndSceneRoutes() {
    http.Get("/v1/robots", route("/v1/robots", [this](const Request&) { return robots.list(); }));
    http.Post("/v1/robots", route("/v1/robots", [this](const Request& req) {
                return robots.create(bodyJson(req));
              }));
    http.Post("/v1/meshes/known", route("/v1/meshes/known", [this](const Request& req) {
                return robots.knownMeshes(bodyJson(req));
              }));
    http.Get(R"(/v1/robots/([^/]+))", route("/v1/robots/{id}", [this](const Request& req) {
               return robots.get(req.matches[1].str());
             }));
    http.Delete(R"(/v1/robots/([^/]+))", route("/v1/robots/{id}", [this](const Request& req) {
                  return robots.remove(req.matches[1].str());
                }));
    http.Get(R"(/v1/robots/([^/]+)/meshes)",
             route("/v1/robots/{id}/meshes", [this](const Request& req) {
               return getRobotMeshes(catalog, req.matches[1].str(), parameter(req, "links"),
                                     parameter(req, "geometry"));
             }));
    http.Get(R"(/v1/robots/([^/]+)/spheres)",
             route("/v1/robots/{id}/spheres", [this](const Request& req) {
               std::optional<std::string> joint_values;
               if (req.has_param("joint_values"))
                 joint_values = req.get_param_value("joint_values");
               return getRobotSpheres(catalog, req.matches[1].str(), joint_values);
             }));
    http.Get(R"(/v1/robots/([^/]+)/cable)",
             route("/v1/robots/{id}/cable", [this](const Request& req) {
               std::optional<std::string> joint_values;
               if (req.has_param("joint_values"))
                 joint_values = req.get_param_value("joint_values");
               return getRobotCable(catalog, req.matches[1].str(), joint_values);
             }));
    http.Post("/v1/scenes", route("/v1/scenes", [this](const Request& req) {
                return scenes.create(bodyJson(req));
              }));
    http.Get("/v1/scenes", route("/v1/scenes", [this](const Request&) { return scenes.list(); }));
    http.Get(R"(/v1/scenes/([^/]+))", route("/v1/scenes/{id}", [this](const Request& req) {
               return scenes.get(req.matches[1].str(), revisionParameter(req));
             }));
    http.Post(R"(/v1/scenes/([^/]+)/objects)",
              route("/v1/scenes/{id}/objects", [this](const Request& req) {
                return scenes.addObjects(req.matches[1].str(), bodyJson(req));
              }));
    http.Delete(R"(/v1/scenes/([^/]+)/objects/([^/]+))",
                route("/v1/scenes/{id}/objects/{object_id}", [this](const Request& req) {
                  return scenes.removeObject(req.matches[1].str(), req.matches[2].str());
                }));
    http.Get(R"(/v1/scenes/([^/]+)/field)",
             route("/v1/scenes/{id}/field", [this](const Request& req) {
               return scenes.fieldSlice(req.matches[1].str(), revisionParameter(req),
                                        parameter(req, "z"));
             }));
  }

  // Plans, their trajectories and drawings, and assemblies.
  void installPlanRoutes() {
    http.Post("/v1/plans", route("/v1/plans", [this](const Request& req) {
                return plans.submitPlan(bodyJson(req));
              }));
    http.Get(R"(/v1/plans/([^/]+))", route("/v1/plans/{id}", [this](const Request& req) {
               return plans.plan(req.matches[1].str());
             }));
    http.Get(R"(/v1/plans/([^/]+)/trajectory)",
             route("/v1/plans/{id}/trajectory", [this](const Request& req) {
               return plans.trajectory(req.matches[1].str(), parameter(req, "format"),
                                       parameter(req, "rate_hz"),
                                       {parameter(req, "from_s"), parameter(req, "to_s")});
             }));
    http.Get(
        R"(/v1/plans/([^/]+)/poses)", route("/v1/plans/{id}/poses", [this](const Request& req) {
          return plans.poses(req.matches[1].str(), parameter(req, "t"), parameter(req, "links"));
        }));
    http.Get(R"(/v1/plans/([^/]+)/scene)",
             route("/v1/plans/{id}/scene",
                   [this](const Request& req) { return plans.scene(req.matches[1].str()); }));
    http.Get(R"(/v1/plans/([^/]+)/clearance)",
             route("/v1/plans/{id}/clearance", [this](const Request& req) {
               return plans.clearance(req.matches[1].str(), parameter(req, "t"));
             }));
    http.Post("/v1/assemblies", route("/v1/assemblies", [this](const Request& req) {
                return plans.submitAssembly(bodyJson(req));
              }));
    http.Post("/v1/assemblies/from-timber",
              route("/v1/assemblies/from-timber",
                    [this](const Request& req) { return plans.timberAssembly(bodyJson(req)); }));
    http.Get(R"(/v1/assemblies/([^/]+))", route("/v1/assemblies/{id}", [this](const Request& req) {
               return plans.assembly(req.matches[1].str());
             }));
  }

  void installJobAndExecutionRoutes() {
    http.Get(R"(/v1/jobs/([^/]+))", route("/v1/jobs/{id}", [this](const Request& req) {
               return plans.job(req.matches[1].str());
             }));
    http.Delete(R"(/v1/jobs/([^/]+))", route("/v1/jobs/{id}", [this](const Request& req) {
                  return plans.cancel(req.matches[1].str());
                }));
    http.Get(R"(/v1/jobs/([^/]+)/events)",
             [this](const Request& req, Response& res) { jobEvents(req, res); });
    http.Post(R"(/v1/plans/([^/]+)/executions)",
              route("/v1/plans/{id}/executions", [this](const Request& req) {
                return executions.start(req.matches[1].str(), parameter(req, "format"));
              }));
    http.Post(R"(/v1/executions/([^/]+)/measurements)",
              route("/v1/executions/{id}/measurements", [this](const Request& req) {
                return executions.measure(req.matches[1].str(), bodyJson(req),
                                          parameter(req, "format"));
              }));
    http.Get(R"(/v1/executions/([^/]+))", route("/v1/executions/{id}", [this](const Request& req) {
               return executions.status(req.matches[1].str());
             }));
    http.Get(R"(/v1/executions/([^/]+)/events)",
             [this](const Request& req, Response& res) { executionEvents(req, res); });
    http.Delete(R"(/v1/executions/([^/]+))",
                route("/v1/executions/{id}",
                      [this](const Request& req) { return executions.end(req.matches[1].str()); }));
  }

  // GET /v1/jobs/{id}/events: the job now, then on every change (a comment line every 10 s
  // while nothing changes), "done" last. A finished job gets its "done" event alone. Streams are
  // capped (--max-event-streams; 429 beyond) and end within a second of the client leaving.
  // One server-sent event as a stream sees it.
  struct StreamEvent {
    std::uint64_t version = 0;
    std::string name;
    nlohmann::json data;
    bool last = false;  // the stream ends after it
  };

  // Streams events from `poll(seen)` (the latest event, waiting up to about a second for one
  // newer than `seen` when given): the latest at once, then each new one, a comment every 10 s
  // while nothing changes, until the last. At most --max-event-streams at once (429 beyond,
  // naming `status_route` to poll instead).
  template <typename Poll>
  void streamEvents(Response& res, const std::string& status_route, Poll poll) {
    auto slot = EventStreamSlot::take(event_streams, options.max_event_streams);
    if (!slot) {
      Reply busy{429, errorBody(ErrorCode::kOverloaded,
                                std::to_string(options.max_event_streams) +
                                    " event streams are open (--max-event-streams); poll " +
                                    status_route + " or retry later",
                                kSourceServer)};
      busy.headers.emplace_back("Retry-After", "5");
      send(res, busy);
      return;
    }
    res.set_header("Cache-Control", "no-cache");
    struct Progress {
      std::optional<std::uint64_t> seen;
      Clock::time_point last_write;
    };
    auto progress = std::make_shared<Progress>();
    res.set_chunked_content_provider(
        "text/event-stream", [poll, progress, slot](std::size_t, httplib::DataSink& sink) {
          try {
            Progress& p = *progress;
            const StreamEvent event = poll(p.seen);
            std::string chunk;
            if (p.seen && event.version == *p.seen && !event.last) {
              if (GuardedHttpServer::peerClosed()) return false;
              if (Clock::now() - p.last_write < std::chrono::seconds(10)) return true;
              chunk = ": waiting\n\n";
            } else {
              p.seen = event.version;
              chunk = sseEvent(event.name.c_str(), event.data);
            }
            if (!sink.write(chunk.data(), chunk.size())) return false;
            p.last_write = Clock::now();
            if (event.last) sink.done();
            return true;
          } catch (...) {
            return false;  // an exception here would terminate the process
          }
        });
  }

  void jobEvents(const Request& req, Response& res) {
    t_trace.route = "/v1/jobs/{id}/events";
    try {
      const std::string id = req.matches[1].str();
      std::shared_ptr<Job> live = plans.liveJob(id);
      if (!live) {
        const JobView now = plans.storedJob(id);  // 404 first
        if (now.finished()) {
          res.set_content(sseEvent("done", now.toJson()), "text/event-stream");
          return;
        }
        // Another server runs it: its state and progress as that server writes them to the
        // store, read every 100 ms.
        struct Seen {  // used by the stream's one writer only
          nlohmann::json last;
          std::uint64_t version = 0;
        };
        auto seen_state = std::make_shared<Seen>();
        streamEvents(
            res, "GET /v1/jobs/{id}", [this, id, seen_state](std::optional<std::uint64_t> seen) {
              const auto until = Clock::now() + std::chrono::seconds(1);
              while (true) {
                const JobView view = plans.storedJob(id);
                const nlohmann::json body = view.toJson();
                if (body != seen_state->last) {
                  seen_state->last = body;
                  ++seen_state->version;
                }
                if (!seen || *seen != seen_state->version || view.finished() ||
                    Clock::now() >= until) {
                  return StreamEvent{seen_state->version, view.finished() ? "done" : "progress",
                                     body, view.finished()};
                }
                std::this_thread::sleep_for(std::chrono::milliseconds(100));
              }
            });
        return;
      }
      streamEvents(res, "GET /v1/jobs/{id}", [live](std::optional<std::uint64_t> seen) {
        const JobView view =
            seen ? live->waitForChange(*seen, std::chrono::seconds(1)) : live->view();
        return StreamEvent{view.version, view.finished() ? "done" : "progress", view.toJson(),
                           view.finished()};
      });
    } catch (const api::ApiError& e) {
      send(res, errorReply(e));
    } catch (...) {
      send(res, internalError());
    }
  }

  // An execution's events: "started", "update" (an update's answer), "certificate", and "ended"
  // once DELETE ended it (the stream then ends).
  void executionEvents(const Request& req, Response& res) {
    t_trace.route = "/v1/executions/{id}/events";
    try {
      const std::string id = req.matches[1].str();
      executions.waitForEvent(id, std::nullopt, std::chrono::milliseconds(0));  // 404 first
      streamEvents(res, "GET /v1/executions/{id}", [this, id](std::optional<std::uint64_t> seen) {
        const ExecutionService::Event event =
            executions.waitForEvent(id, seen, std::chrono::seconds(1));
        return StreamEvent{event.version, event.ended ? "ended" : event.name, event.data,
                           event.ended};
      });
    } catch (const api::ApiError& e) {
      send(res, errorReply(e));
    } catch (...) {
      send(res, internalError());
    }
  }

  void installGuards() {
    http.set_payload_max_length(options.max_body_bytes);
    http.set_pre_routing_handler(httplib::Server::HandlerWithResponse(
        [this](const Request& req, Response& res) { return admit(req, res); }));
    http.set_error_handler(
        httplib::Server::HandlerWithResponse([this](const Request&, Response& res) {
          if (!res.body.empty()) return HandlerResponse::Unhandled;
          if (GuardedHttpServer::bodyTimedOut()) {
            reject(res, 408, ErrorCode::kInvalidRequest,
                   "request body not complete within " + std::to_string(options.body_timeout_s) +
                       " s (--body-timeout-s)");
            return HandlerResponse::Handled;
          }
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
  impl_->http.widenBacklog();
  return port;
}

void HttpServer::serve() {
  impl_->http.listen_after_bind();
  impl_->served = true;
}

void HttpServer::stop() {
  // Running plans would hold their HTTP threads (synchronous answers, event streams) until they
  // finish: cancelled first, they end within the planner's next check.
  impl_->plans.cancelAll();
  impl_->scenes.stop();
  impl_->http.shutdown();
  // cpp-httplib's stop() does nothing before its listen loop has marked itself running, so a
  // signal right after start-up left serve() accepting for ever (seen as a hung test): the
  // listening socket's stop is repeated until serve() has returned.
  while (!impl_->served) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    impl_->http.stop();
  }
}

}  // namespace cast::server
