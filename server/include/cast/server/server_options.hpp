#pragma once
// The command line of `cast-server` (API.md, "Service"): where to listen, the bearer token, the
// request-body limit, where the data lives, and the planning pool.

#include <cstddef>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>

namespace cast::server {

/// Bad command line or an unsafe combination: main() prints "cast-server: <what()>" and exits
/// with status 2.
class ServerUsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ServerOptions {
  std::string host = "127.0.0.1";
  /// 0 asks the kernel for an ephemeral port.
  int port = 8080;
  /// Empty: no authentication (allowed on loopback hosts only).
  std::string token;
  /// Requests whose Content-Length exceeds this are refused with 413 before the body is read.
  std::size_t max_body_bytes = std::size_t{64} << 20;
  /// This server's files: the SQLite database (cast.db, unless `store` names another), the field
  /// cache (fields/) and the fitted robots' cache; created if missing.
  std::string data_dir = "./cast-data";
  /// `sqlite:PATH` or a `postgresql://` URI; empty: `sqlite:<data_dir>/cast.db`.
  std::string store;
  /// A job's lease (seconds): a server that stops renewing its leases (it died) loses its jobs
  /// to another server sharing the store this long after.
  int lease_s = 10;
  /// Planning workers (0: one per hardware thread).
  int workers = 0;
  /// Plans and assemblies accepted beyond the busy workers; more -> 429.
  int max_queue = 32;
  /// Upper bound on every plan's options.time_limit_s.
  double max_plan_time_s = 120.0;
  /// A request's header block must arrive within this (408 after it).
  int header_timeout_s = 10;
  /// A request's whole body must arrive within this once its headers are in (408 after it).
  int body_timeout_s = 60;
  /// Open job event streams (SSE); one more gets 429.
  int max_event_streams = 32;
  /// The field cache on disk (DATA/fields) keeps the most recently used files up to this.
  std::size_t max_cache_mb = 2048;
  /// One scene's distance field may take at most this (4 bytes a node); larger ones get 400.
  std::size_t max_field_mb = 128;
  /// Each mesh file is imported in a child process with this much memory and time.
  std::size_t import_mb = 2048;
  int import_s = 30;
  /// The browser viewer's files, served at /viewer/ (empty: the build's staged copy,
  /// CAST_VIEWER_DIR; docs/viewer.md).
  std::string viewer_dir;
};

/// True for "localhost", "::1" and any address in 127.0.0.0/8.
bool isLoopbackHost(const std::string& host);

/// Parses the flags of the table in server_options.cpp (all optional: `--host H --port P
/// --data-dir D --store S --lease-s S --token T --workers N --max-queue Q --max-plan-s S
/// --max-body-mb M
/// --header-timeout-s S --body-timeout-s S --max-cache-mb M --max-field-mb M --import-mb M
/// --import-s S --viewer-dir DIR --max-event-streams N`, each with its bounds in docs/API.md's
/// table; --max-plan-s up to the plan option time_limit_s's bound); the token defaults to
/// `env_token` (the CAST_TOKEN environment variable). @throws ServerUsageError for an unknown
/// option (with the usage), a missing value, an integer outside its bounds ("--port: expected an
/// integer in 0..65535, got '70000'"), an empty host, data or viewer dir, a store that is neither
/// `sqlite:PATH` nor `postgresql://...`, or a non-loopback host without a token.
ServerOptions parseServerOptions(std::span<const std::string> args,
                                 const std::optional<std::string>& env_token);

/// The block between the "server-flags" markers of docs/API.md: the flags as a Markdown table
/// (option, default, accepted values, meaning), from the same table the parser reads.
std::string serverFlagsMarkdown();

}  // namespace cast::server
