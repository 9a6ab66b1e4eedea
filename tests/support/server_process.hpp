#pragma once
// The real cast-server binary (CAST_SERVER, defined by the target) as a child process on
// 127.0.0.1 with an ephemeral port, for the server tests and the server benchmark. Each server
// gets a fresh data directory (removed with it) unless one is passed with --data-dir.

#include "support/temp_dir.hpp"

#include <httplib.h>

#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace cast::testing {

// A data directory that outlives the server processes of one test.
class DataDir : public TempDir {
 public:
  DataDir() : TempDir("cast_kill_") {}
  std::vector<std::string> args() const { return {"--data-dir", path()}; }
};

// One cast-server child process; its first stdout line carries the port.

class ServerProcess {
 public:
  explicit ServerProcess(std::vector<std::string> extra_args,
                         std::optional<std::string> env_token = std::nullopt) {
    // A client writing a body the server refused must see EPIPE, not die of SIGPIPE.
    ::signal(SIGPIPE, SIG_IGN);
    std::vector<std::string> args = {CAST_SERVER, "--host", "127.0.0.1", "--port", "0"};
    args.insert(args.end(), extra_args.begin(), extra_args.end());
    if (std::find(args.begin(), args.end(), "--data-dir") == args.end()) {
      owned_dir_ = std::make_unique<TempDir>("cast_data_");
      args.insert(args.end(), {"--data-dir", owned_dir_->path()});
    }
    int out[2];
    if (::pipe(out) != 0) throw std::runtime_error("pipe failed");
    pid_ = ::fork();
    if (pid_ == 0) {
      // The server dies with the test, even when the test is killed (a ctest timeout).
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);
      ::dup2(out[1], STDOUT_FILENO);
      ::close(out[0]);
      ::close(out[1]);
      if (env_token) {
        ::setenv("CAST_TOKEN", env_token->c_str(), 1);
      } else {
        ::unsetenv("CAST_TOKEN");
      }
      std::vector<char*> argv;
      for (std::string& arg : args) argv.push_back(arg.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(out[1]);
    out_ = out[0];
    const std::string line = readLine(std::chrono::seconds(20));
    const std::string prefix = "cast-server: listening on http://127.0.0.1:";
    if (line.rfind(prefix, 0) != 0) throw std::runtime_error("unexpected first line: " + line);
    port_ = std::stoi(line.substr(prefix.size()));
  }

  ~ServerProcess() {
    if (pid_ > 0) stop();
    if (out_ >= 0) ::close(out_);
  }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  /// SIGKILL: the process dies at once, mid-request or mid-write.
  void kill9() {
    ::kill(pid_, SIGKILL);
    int raw = 0;
    ::waitpid(pid_, &raw, 0);
    pid_ = -1;
  }

  int port() const { return port_; }
  pid_t pid() const { return pid_; }

  /// SIGTERM, then the exit status (-1 when it did not exit normally).
  int stop() {
    ::kill(pid_, SIGTERM);
    int raw = 0;
    ::waitpid(pid_, &raw, 0);
    pid_ = -1;
    return WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  }

  /// A client of this server that waits up to `read_timeout_s` for an answer.
  httplib::Client client(int read_timeout_s = 30) const {
    httplib::Client client("127.0.0.1", port_);
    client.set_read_timeout(read_timeout_s, 0);
    return client;
  }

 private:
  std::string readLine(std::chrono::seconds timeout) {
    std::string line;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{out_, POLLIN, 0};
      if (::poll(&p, 1, 100) <= 0) continue;
      char c = 0;
      if (::read(out_, &c, 1) != 1) break;
      if (c == '\n') return line;
      line += c;
    }
    return line;
  }

  pid_t pid_ = -1;
  int out_ = -1;
  int port_ = 0;
  std::unique_ptr<TempDir> owned_dir_;  // the data directory unless one was given
};

}  // namespace cast::testing
