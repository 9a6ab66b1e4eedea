#pragma once
// The real cast-server binary as a child process on 127.0.0.1 with an ephemeral port, and the
// client-side helpers the server tests share. Each server gets a fresh data directory (removed
// with it) unless one is passed with --data-dir.

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace cast_test {

using nlohmann::json;

// One cast-server child process; its first stdout line carries the port.
// A data directory that outlives the server processes of one test (or any temporary directory).
class DataDir {
 public:
  DataDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "cast_kill_XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~DataDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  std::vector<std::string> args() const { return {"--data-dir", path_}; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

class ServerProcess {
 public:
  explicit ServerProcess(std::vector<std::string> extra_args,
                         std::optional<std::string> env_token = std::nullopt) {
    // A client writing a body the server refused must see EPIPE, not die of SIGPIPE.
    ::signal(SIGPIPE, SIG_IGN);
    std::vector<std::string> args = {CAST_SERVER, "--host", "127.0.0.1", "--port", "0"};
    args.insert(args.end(), extra_args.begin(), extra_args.end());
    if (std::find(args.begin(), args.end(), "--data-dir") == args.end()) {
      std::string pattern = (std::filesystem::temp_directory_path() / "cast_data_XXXXXX").string();
      if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
      owned_dir_ = pattern;
      args.insert(args.end(), {"--data-dir", pattern});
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
    if (!owned_dir_.empty()) {
      std::error_code ignored;
      std::filesystem::remove_all(owned_dir_, ignored);
    }
  }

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

  httplib::Client client() const {
    httplib::Client client("127.0.0.1", port_);
    client.set_read_timeout(30, 0);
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
  std::string owned_dir_;
};

// Sends `request` as raw bytes and returns everything the server answers until it closes.
inline std::string rawExchange(int port, const std::string& request) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  timeval timeout{10, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) {
    ::close(fd);
    return {};
  }
  ::send(fd, request.data(), request.size(), MSG_NOSIGNAL);
  std::string answer;
  char buffer[4096];
  while (true) {
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n <= 0) break;
    answer.append(buffer, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return answer;
}

inline int rawStatus(const std::string& answer) {
  if (answer.size() < 12 || answer.rfind("HTTP/1.1 ", 0) != 0) return -1;
  return std::stoi(answer.substr(9, 3));
}

inline json rawBody(const std::string& answer) {
  const std::size_t start = answer.find("\r\n\r\n");
  return start == std::string::npos ? json() : json::parse(answer.substr(start + 4));
}

inline void expectErrorBody(const json& body, int code, const std::string& name,
                            const std::optional<std::string>& path = std::nullopt) {
  ASSERT_TRUE(body.contains("error")) << body.dump();
  const json& error = body.at("error");
  EXPECT_EQ(error.at("code"), code) << body.dump();
  EXPECT_EQ(error.at("name"), name) << body.dump();
  EXPECT_TRUE(error.at("message").is_string());
  EXPECT_FALSE(error.at("message").get<std::string>().empty());
  EXPECT_TRUE(error.at("source").is_string());
  if (path) {
    EXPECT_EQ(error.value("path", ""), *path) << body.dump();
  }
}

inline void expectError(const httplib::Result& res, int status, int code, const std::string& name,
                        const std::optional<std::string>& path = std::nullopt) {
  ASSERT_TRUE(res) << "no response: " << httplib::to_string(res.error());
  EXPECT_EQ(res->status, status) << res->body;
  EXPECT_EQ(res->get_header_value("Content-Type"), "application/json");
  expectErrorBody(json::parse(res->body), code, name, path);
}

inline json getJson(httplib::Client& client, const std::string& path) {
  const auto res = client.Get(path.c_str());
  if (!res) throw std::runtime_error("no response to " + path);
  if (res->status != 200) throw std::runtime_error(path + ": " + res->body);
  return json::parse(res->body);
}

inline std::string jointValues(std::vector<double> values) {
  std::ostringstream text;
  for (std::size_t i = 0; i < values.size(); ++i) text << (i ? "," : "") << values[i];
  return text.str();
}

inline std::string zeros(int n) {
  return jointValues(std::vector<double>(static_cast<std::size_t>(n)));
}

inline void expectHealthy(const ServerProcess& server) {
  auto client = server.client();
  const auto res = client.Get("/v1/health");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(json::parse(res->body).at("status"), "ok");
}

}  // namespace cast_test
