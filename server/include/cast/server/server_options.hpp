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
  /// The SQLite database (cast.db) and the field cache (fields/); created if missing.
  std::string data_dir = "./cast-data";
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

/// Parses `--host H --port P --token T --max-body-mb M --data-dir D --workers N --max-queue Q
/// --max-plan-s S --header-timeout-s S --body-timeout-s S --max-event-streams N --max-cache-mb M
/// --max-field-mb M --import-mb M --import-s S --viewer-dir DIR` (all optional);
/// the token defaults to `env_token` (the CAST_TOKEN environment variable). @throws
/// ServerUsageError for an unknown option, a missing value, a port outside 0..65535, a body limit
/// outside 1..4096 MB, workers outside 0..256, a queue outside 0..10000, a plan time outside
/// 1..3600 s, a header timeout outside 1..600 s, a body timeout outside 1..3600 s, event streams
/// outside 1..1000, a cache outside 0..1000000 MB, a field outside 1..4096 MB, an import memory
/// outside 64..65536 MB, an import time outside 1..600 s, an empty data or viewer dir, or a
/// non-loopback host without a token.
ServerOptions parseServerOptions(std::span<const std::string> args,
                                 const std::optional<std::string>& env_token);

}  // namespace cast::server
