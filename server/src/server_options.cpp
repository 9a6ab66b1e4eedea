#include "cast/server/server_options.hpp"

#include "cast/api/plan_options.hpp"

#include <arpa/inet.h>

#include <charconv>
#include <functional>
#include <sstream>
#include <vector>

namespace cast::server {

namespace {

// One flag of the command line, declared once: the parser, the usage text and the flags table of
// docs/API.md come from it. An integer flag has bounds; a text flag may or may not be empty.
struct ServerFlag {
  const char* name;     // "--port"
  const char* metavar;  // "P"
  bool integer;
  long long lower;
  long long upper;
  bool may_be_empty;        // text flags
  const char* default_doc;  // Markdown shown as the default; null: show(ServerOptions{})
  const char* doc;
  std::function<void(ServerOptions&, const std::string&)> set_text;
  std::function<void(ServerOptions&, long long)> set_integer;
  std::function<std::string(const ServerOptions&)> show;
};

ServerFlag textFlag(const char* name, const char* metavar, bool may_be_empty,
                    const char* default_doc, const char* doc,
                    std::function<void(ServerOptions&, const std::string&)> set,
                    std::function<std::string(const ServerOptions&)> show) {
  return {name,           metavar, false,          0, 0, may_be_empty, default_doc, doc,
          std::move(set), {},      std::move(show)};
}

ServerFlag integerFlag(const char* name, const char* metavar, long long lower, long long upper,
                       const char* doc, std::function<void(ServerOptions&, long long)> set,
                       std::function<long long(const ServerOptions&)> get,
                       const char* default_doc = nullptr) {
  return {name,
          metavar,
          true,
          lower,
          upper,
          false,
          default_doc,
          doc,
          {},
          std::move(set),
          [get = std::move(get)](const ServerOptions& o) { return std::to_string(get(o)); }};
}

// --max-plan-s bounds options.time_limit_s, so its range is the option's (whole seconds).
long long maxPlanSeconds() {
  return static_cast<long long>(api::findPlanOption("time_limit_s")->upper);
}

// Where and for whom it serves, and how much planning it takes on.
std::vector<ServerFlag> serviceFlags() {
  using O = ServerOptions;
  return {
      textFlag(
          "--host", "H", false, nullptr,
          "address to bind; a non-loopback host (anything but `localhost`, `::1`, 127.0.0.0/8) "
          "needs a token, else the server refuses to start (exit 2)",
          [](O& o, const std::string& v) { o.host = v; }, [](const O& o) { return o.host; }),
      integerFlag(
          "--port", "P", 0, 65535, "`0` picks an ephemeral port",
          [](O& o, long long v) { o.port = static_cast<int>(v); },
          [](const O& o) { return o.port; }),
      textFlag(
          "--data-dir", "D", false, nullptr,
          "this server's own files: the SQLite database `D/cast.db` (unless `--store` names "
          "another), the field cache `D/fields/`, the fitted robots' cache; created if missing",
          [](O& o, const std::string& v) { o.data_dir = v; },
          [](const O& o) { return o.data_dir; }),
      textFlag(
          "--store", "S", false, "`sqlite:D/cast.db`",
          "where the data lives: `sqlite:PATH` (one server) or a libpq URI "
          "`postgresql://USER[:PASSWORD]@HOST[:PORT]/DB[?...]` (a PostgreSQL database) "
          "([deploy.md](deploy.md))",
          [](O& o, const std::string& v) {
            const bool sqlite = v.rfind("sqlite:", 0) == 0 && v.size() > 7;
            const bool postgres =
                v.rfind("postgresql://", 0) == 0 || v.rfind("postgres://", 0) == 0;
            if (!sqlite && !postgres) {
              throw ServerUsageError("--store: expected sqlite:PATH or postgresql://..., got '" +
                                     v + "'");
            }
            o.store = v;
          },
          [](const O& o) { return o.store; }),
      integerFlag(
          "--lease-s", "S", 1, 600,
          "a job's lease: the server running it renews it every S/5 seconds; on a shared store "
          "another server claims the jobs of a server that stopped renewing (it died) S seconds "
          "after",
          [](O& o, long long v) { o.lease_s = static_cast<int>(v); },
          [](const O& o) { return o.lease_s; }),
      textFlag(
          "--token", "T", true, "`$CAST_TOKEN`", "bearer token; empty = no authentication",
          [](O& o, const std::string& v) { o.token = v; }, [](const O& o) { return o.token; }),
      integerFlag(
          "--workers", "N", 0, 256,
          "planning workers (plans and assemblies run on them); `0`: one per hardware thread",
          [](O& o, long long v) { o.workers = static_cast<int>(v); },
          [](const O& o) { return o.workers; }, "hardware threads"),
      integerFlag(
          "--max-queue", "Q", 0, 10000,
          "plans and assemblies accepted beyond the busy workers; more get 429",
          [](O& o, long long v) { o.max_queue = static_cast<int>(v); },
          [](const O& o) { return o.max_queue; }),
      integerFlag(
          "--max-plan-s", "S", 1, maxPlanSeconds(),
          "upper bound on every plan's `options.time_limit_s` (and each maneuver's in an "
          "assembly)",
          [](O& o, long long v) { o.max_plan_time_s = static_cast<double>(v); },
          [](const O& o) { return static_cast<long long>(o.max_plan_time_s); }),
      integerFlag(
          "--max-body-mb", "M", 1, 4096, "request bodies above M MiB are refused with 413",
          [](O& o, long long v) { o.max_body_bytes = static_cast<std::size_t>(v) << 20; },
          [](const O& o) { return static_cast<long long>(o.max_body_bytes >> 20); }),
  };
}

// Timeouts, caches, the mesh importer's budget, the viewer and the event streams.
std::vector<ServerFlag> limitFlags() {
  using O = ServerOptions;
  return {
      integerFlag(
          "--header-timeout-s", "S", 1, 600,
          "a request's whole header block must arrive within S seconds of the connection, else "
          "408",
          [](O& o, long long v) { o.header_timeout_s = static_cast<int>(v); },
          [](const O& o) { return o.header_timeout_s; }),
      integerFlag(
          "--body-timeout-s", "S", 1, 3600,
          "a request's whole body must arrive within S seconds of its headers, else 408",
          [](O& o, long long v) { o.body_timeout_s = static_cast<int>(v); },
          [](const O& o) { return o.body_timeout_s; }),
      integerFlag(
          "--max-cache-mb", "M", 0, 1000000,
          "the field cache on disk (`D/fields/`) keeps the most recently used files up to M MiB; "
          "`0` keeps none on disk",
          [](O& o, long long v) { o.max_cache_mb = static_cast<std::size_t>(v); },
          [](const O& o) { return static_cast<long long>(o.max_cache_mb); }),
      integerFlag(
          "--max-field-mb", "M", 1, 4096,
          "one scene's distance field may take at most M MiB (4 bytes a node, 32 Mi nodes by "
          "default): a larger `cell_m`/region gets 400 at `/field`",
          [](O& o, long long v) { o.max_field_mb = static_cast<std::size_t>(v); },
          [](const O& o) { return static_cast<long long>(o.max_field_mb); }),
      integerFlag(
          "--import-mb", "M", 64, 65536,
          "each mesh file is imported in a child process (`cast-mesh-import`, beside the server; "
          "`$CAST_MESH_IMPORT` overrides) with M MiB of address space; beyond it the scene gets "
          "400 `INVALID_MESH`",
          [](O& o, long long v) { o.import_mb = static_cast<std::size_t>(v); },
          [](const O& o) { return static_cast<long long>(o.import_mb); }),
      integerFlag(
          "--import-s", "S", 1, 600,
          "... and S seconds (wall clock and CPU); the child is killed after it, and on the "
          "server's stop",
          [](O& o, long long v) { o.import_s = static_cast<int>(v); },
          [](const O& o) { return o.import_s; }),
      textFlag(
          "--viewer-dir", "DIR", false, "the build's `build/viewer`",
          "the browser viewer's files, served at `/viewer/` ([viewer.md](viewer.md))",
          [](O& o, const std::string& v) { o.viewer_dir = v; },
          [](const O& o) { return o.viewer_dir; }),
      integerFlag(
          "--max-event-streams", "N", 1, 1000,
          "open job event streams (`GET /v1/jobs/{id}/events`); one more gets 429 with "
          "`Retry-After: 5`",
          [](O& o, long long v) { o.max_event_streams = static_cast<int>(v); },
          [](const O& o) { return o.max_event_streams; }),
  };
}

// Every flag, in the order of the usage text and docs/API.md's table.
const std::vector<ServerFlag>& serverFlags() {
  static const std::vector<ServerFlag> flags = [] {
    std::vector<ServerFlag> all = serviceFlags();
    for (ServerFlag& flag : limitFlags()) all.push_back(std::move(flag));
    return all;
  }();
  return flags;
}

std::string usage() {
  std::string text = "usage: cast-server";
  for (const ServerFlag& flag : serverFlags()) {
    text.append(" [").append(flag.name).append(" ").append(flag.metavar).append("]");
  }
  return text;
}

long long parseInteger(const ServerFlag& flag, const std::string& text) {
  long long value = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || ptr != end || value < flag.lower || value > flag.upper) {
    throw ServerUsageError(std::string(flag.name) + ": expected an integer in " +
                           std::to_string(flag.lower) + ".." + std::to_string(flag.upper) +
                           ", got '" + text + "'");
  }
  return value;
}

void apply(const ServerFlag& flag, const std::string& value, ServerOptions& options) {
  if (flag.integer) {
    flag.set_integer(options, parseInteger(flag, value));
    return;
  }
  if (value.empty() && !flag.may_be_empty)
    throw ServerUsageError(std::string(flag.name) + ": empty");
  flag.set_text(options, value);
}

}  // namespace

bool isLoopbackHost(const std::string& host) {
  if (host == "localhost" || host == "::1") return true;
  in_addr address{};
  if (::inet_pton(AF_INET, host.c_str(), &address) != 1) return false;
  return (ntohl(address.s_addr) >> 24) == 127;
}

ServerOptions parseServerOptions(std::span<const std::string> args,
                                 const std::optional<std::string>& env_token) {
  ServerOptions options;
  if (env_token) options.token = *env_token;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& option = args[i];
    const ServerFlag* flag = nullptr;
    for (const ServerFlag& f : serverFlags()) {
      if (option == f.name) flag = &f;
    }
    if (flag == nullptr) {
      throw ServerUsageError("unknown argument '" + option + "' (" + usage() + ")");
    }
    if (i + 1 >= args.size()) throw ServerUsageError(option + ": missing value");
    apply(*flag, args[++i], options);
  }
  if (options.token.empty() && !isLoopbackHost(options.host)) {
    throw ServerUsageError("refusing to listen on non-loopback host '" + options.host +
                           "' without a token: pass --token T or set CAST_TOKEN");
  }
  return options;
}

std::string serverFlagsMarkdown() {
  const ServerOptions defaults;
  std::ostringstream out;
  out << "| option | default | accepted | meaning |\n|---|---|---|---|\n";
  for (const ServerFlag& flag : serverFlags()) {
    out << "| `" << flag.name << " " << flag.metavar << "` | ";
    // default_doc is Markdown already; a value is code.
    if (flag.default_doc) {
      out << flag.default_doc;
    } else {
      out << "`" << flag.show(defaults) << "`";
    }
    out << " | ";
    if (flag.integer) {
      out << flag.lower << ".." << flag.upper;
    } else {
      out << (flag.may_be_empty ? "any text" : "non-empty");
    }
    out << " | " << flag.doc << " |\n";
  }
  return out.str();
}

}  // namespace cast::server
