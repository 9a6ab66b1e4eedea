#pragma once
// A throwaway PostgreSQL cluster for one test: initdb into a fresh temporary directory, the
// server listening only on a Unix socket in it, stopped and removed with the object. Run as the
// current user, or as `postgres` (Debian's package creates it) when the tests run as root, since
// PostgreSQL refuses to run as root. The binaries are Debian's (/usr/lib/postgresql/<version>/bin,
// the newest; $CAST_PG_BINDIR overrides). Tests skip with unavailableReason() where there are none.

#include "support/command.hpp"
#include "support/temp_dir.hpp"

#include <unistd.h>

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>

namespace cast::testing {

class PostgresCluster {
 public:
  /// The directory of initdb/pg_ctl/psql, or nothing.
  static std::optional<std::filesystem::path> binDir() {
    if (const char* env = std::getenv("CAST_PG_BINDIR")) return std::filesystem::path(env);
    std::optional<std::filesystem::path> best;
    int best_version = -1;
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator("/usr/lib/postgresql", ec)) {
      const std::string name = entry.path().filename().string();
      if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
      if (!std::filesystem::exists(entry.path() / "bin" / "initdb")) continue;
      const int version = std::stoi(name);
      if (version > best_version) {
        best_version = version;
        best = entry.path() / "bin";
      }
    }
    return best;
  }

  /// Why no cluster can be started here (a test skips with it), or nothing.
  static std::optional<std::string> unavailableReason() {
    if (!binDir()) {
      return "PostgreSQL is not installed (no /usr/lib/postgresql/*/bin/initdb; scripts/setup "
             "installs postgresql-15)";
    }
    if (::geteuid() == 0 && runCommand("id -u postgres").status != 0) {
      return "the tests run as root and there is no 'postgres' user to run PostgreSQL as";
    }
    return std::nullopt;
  }

  /// initdb and start. @throws std::runtime_error with the server's log when it does not start.
  PostgresCluster() {
    if (const auto reason = unavailableReason()) throw std::runtime_error(*reason);
    bin_ = *binDir();
    if (::geteuid() == 0) {
      as_user_ = "runuser -u postgres -- ";
      check(runCommand("chown postgres " + dir_.path()), "chown");
    }
    check(runCommand(as_user_ + (bin_ / "initdb").string() + " -D " + data() +
                     " -U postgres -A trust -E UTF8 --no-sync"),
          "initdb");
    start();
  }
  ~PostgresCluster() { runCommand(pgCtl("stop -m immediate")); }
  PostgresCluster(const PostgresCluster&) = delete;
  PostgresCluster& operator=(const PostgresCluster&) = delete;

  /// A libpq URI of database `database` (as the superuser `postgres`), over the socket.
  std::string url(const std::string& database = "postgres") const {
    return "postgresql:///" + database + "?host=" + dir_.path() + "&user=postgres";
  }

  void start() {
    check(runCommand(pgCtl("start -w -t 30 -l " + dir_.path() + "/log -o \"-k " + dir_.path() +
                           " -c listen_addresses=''\"")),
          "pg_ctl start");
  }
  /// `mode`: fast (clients disconnected, a checkpoint) or immediate (as a crash: recovery at the
  /// next start).
  void stop(const std::string& mode = "fast") {
    check(runCommand(pgCtl("stop -w -m " + mode)), "pg_ctl stop");
  }

  /// Runs SQL through psql; returns its output (unaligned, tuples only).
  std::string psql(const std::string& sql, const std::string& database = "postgres") const {
    const CommandRun run = runCommand((bin_ / "psql").string() + " -X -q -A -t \"" + url(database) +
                                      "\" -c \"" + sql + "\"");
    if (run.status != 0) throw std::runtime_error("psql: " + sql + ": " + run.err);
    return run.out;
  }

 private:
  std::string data() const { return dir_.path() + "/data"; }
  std::string pgCtl(const std::string& args) const {
    return as_user_ + (bin_ / "pg_ctl").string() + " -D " + data() + " " + args;
  }
  void check(const CommandRun& run, const char* what) const {
    if (run.status == 0) return;
    const CommandRun log = runCommand("tail -n 20 " + dir_.path() + "/log");
    throw std::runtime_error(std::string(what) + " failed: " + run.err + run.out + log.out);
  }

  TempDir dir_{"cast_pg_"};
  std::filesystem::path bin_;
  std::string as_user_;
};

/// Why a test parameterized by engine ("sqlite" or "postgresql") cannot run here, or nothing.
inline std::optional<std::string> engineUnavailable(const std::string& engine) {
  return engine == "postgresql" ? PostgresCluster::unavailableReason() : std::nullopt;
}

}  // namespace cast::testing
