#pragma once
// The client-side helpers the server tests share, over the real cast-server child process of
// tests/support/server_process.hpp.

#include "support/postgres_cluster.hpp"
#include "support/raw_connection.hpp"
#include "support/server_process.hpp"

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

using cast::testing::DataDir;
using cast::testing::RawConnection;
using cast::testing::ServerProcess;
using nlohmann::json;

// Where one test's server data lives across restarts, on one engine: a data directory (the SQLite
// file in it), or that and a throwaway PostgreSQL cluster that --store names.
class ServerData {
 public:
  explicit ServerData(const std::string& engine) {
    if (engine == "postgresql") cluster_.emplace();
  }
  std::vector<std::string> args() const {
    std::vector<std::string> out = dir_.args();
    if (cluster_) out.insert(out.end(), {"--store", cluster_->url(), "--lease-s", "2"});
    return out;
  }
  cast::testing::PostgresCluster* cluster() { return cluster_ ? &*cluster_ : nullptr; }

 private:
  DataDir dir_;
  std::optional<cast::testing::PostgresCluster> cluster_;
};

// A server test run on both engines (the parameter); a PostgreSQL case is skipped with the
// reason only where PostgreSQL is not installed.
class OnEngine : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    if (const auto reason = cast::testing::engineUnavailable(GetParam())) GTEST_SKIP() << *reason;
    data_.emplace(GetParam());
  }
  ServerData& data() { return *data_; }

 private:
  std::optional<ServerData> data_;
};

inline std::string engineName(const ::testing::TestParamInfo<std::string>& engine) {
  return engine.param;
}

// Sends `request` as raw bytes and returns everything the server answers until it closes.
inline std::string rawExchange(int port, const std::string& request) {
  try {
    RawConnection connection(port);
    connection.send(request);
    return connection.read(std::chrono::seconds(10));
  } catch (const std::runtime_error&) {
    return {};  // not even connected
  }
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
