// The real cast-server binary on 127.0.0.1 with an ephemeral port, driven over HTTP as a client
// drives it: status, error code and path of every refusal, and health still answering after them.

#include "server_process.hpp"
#include "support/command.hpp"

namespace {

using namespace cast_test;

// One server per test process (ctest runs each case in its own process): 1 MB body limit.
class CastServer : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server_ = std::make_unique<ServerProcess>(std::vector<std::string>{"--max-body-mb", "1"});
  }
  static void TearDownTestSuite() { server_.reset(); }
  static std::unique_ptr<ServerProcess> server_;
};
std::unique_ptr<ServerProcess> CastServer::server_;

TEST_F(CastServer, HealthAndVersion) {
  auto client = server_->client();
  const json health = getJson(client, "/v1/health");
  EXPECT_EQ(health.at("status"), "ok");
  EXPECT_TRUE(health.at("version").is_string());
  EXPECT_GE(health.at("uptime_s").get<double>(), 0.0);
  const json version = getJson(client, "/v1/version");
  EXPECT_EQ(version.at("version"), health.at("version"));
}

TEST_F(CastServer, RobotsListsBarLab) {
  auto client = server_->client();
  const json robots = getJson(client, "/v1/robots").at("robots");
  ASSERT_GE(robots.size(), 1u);
  const json& bar_lab = robots.at(0);
  EXPECT_EQ(bar_lab.at("id"), "bar_lab");
  EXPECT_EQ(bar_lab.at("dof"), 18);
  EXPECT_EQ(bar_lab.at("groups").at("robot1").size(), 9u);
  EXPECT_EQ(bar_lab.at("groups").at("robot2").size(), 9u);
}

TEST_F(CastServer, RobotDetailAndSpheres) {
  auto client = server_->client();
  const json robot = getJson(client, "/v1/robots/bar_lab");
  EXPECT_EQ(robot.at("id"), "bar_lab");
  EXPECT_EQ(robot.at("dof"), 18);
  EXPECT_EQ(robot.at("joints").size(), 18u);
  for (const char* key : {"groups", "links", "tools"}) EXPECT_TRUE(robot.contains(key)) << key;
  const int count = robot.at("spheres").at("count");
  EXPECT_GT(count, 0);

  const json at_default = getJson(client, "/v1/robots/bar_lab/spheres").at("spheres");
  const json at_zero =
      getJson(client, "/v1/robots/bar_lab/spheres?joint_values=" + zeros(18)).at("spheres");
  ASSERT_EQ(static_cast<int>(at_zero.size()), count);
  EXPECT_EQ(at_default, at_zero);
  for (const json& sphere : at_zero) {
    EXPECT_TRUE(sphere.at("link").is_string());
    ASSERT_EQ(sphere.at("center").size(), 3u);
    for (const json& x : sphere.at("center")) EXPECT_TRUE(std::isfinite(x.get<double>()));
    EXPECT_GT(sphere.at("radius").get<double>(), 0.0);
  }

  // bridge1 x + 1 m and robot1 joint_1 + 0.5 rad: robot1's spheres move, robot2's stay.
  std::vector<double> q(18, 0.0);
  q[0] = 1.0;
  q[3] = 0.5;
  const json moved =
      getJson(client, "/v1/robots/bar_lab/spheres?joint_values=" + jointValues(q)).at("spheres");
  ASSERT_EQ(moved.size(), at_zero.size());
  int robot1_moved = 0;
  for (std::size_t i = 0; i < moved.size(); ++i) {
    const std::string link = moved[i].at("link");
    ASSERT_EQ(link, at_zero[i].at("link"));
    const bool same = moved[i].at("center") == at_zero[i].at("center");
    if (link.rfind("robot1_", 0) == 0) robot1_moved += same ? 0 : 1;
    if (link.rfind("robot2_", 0) == 0) {
      EXPECT_TRUE(same) << link;
    }
  }
  EXPECT_GT(robot1_moved, 0);
}

TEST_F(CastServer, RobotLinkMeshesInTheirOwnFrames) {
  auto client = server_->client();
  const json all = getJson(client, "/v1/robots/bar_lab/meshes").at("links");
  ASSERT_TRUE(all.contains("robot1_link_4"));
  for (const auto& [name, mesh] : all.items()) {
    ASSERT_FALSE(mesh.at("faces").empty()) << name;
    const std::size_t vertices = mesh.at("vertices").size();
    for (const json& face : mesh.at("faces")) {
      ASSERT_EQ(face.size(), 3u);
      for (const json& index : face) EXPECT_LT(index.get<std::size_t>(), vertices) << name;
    }
  }
  // robot1_link_4 is the forearm capsule from x = 0.12 to 0.705 with radius 0.12 (generate.py):
  // in its own frame, whatever the robot's pose.
  const json forearm = getJson(client, "/v1/robots/bar_lab/meshes?links=robot1_link_4").at("links");
  ASSERT_EQ(forearm.size(), 1u);
  double x_min = 1e9, x_max = -1e9;
  for (const json& v : forearm.at("robot1_link_4").at("vertices")) {
    x_min = std::min(x_min, v[0].get<double>());
    x_max = std::max(x_max, v[0].get<double>());
  }
  EXPECT_NEAR(x_min, 0.0, 0.01);
  EXPECT_NEAR(x_max, 0.825, 0.01);
  expectError(client.Get("/v1/robots/bar_lab/meshes?links=nope"), 400, -100, "INVALID_REQUEST",
              "/query/links");
  expectError(client.Get("/v1/robots/no_such_robot/meshes"), 404, -104, "NOT_FOUND");
}

TEST_F(CastServer, UnknownRobotIsNotFound) {
  auto client = server_->client();
  expectError(client.Get("/v1/robots/no_such_robot"), 404, -104, "NOT_FOUND");
  expectError(client.Get("/v1/robots/no_such_robot/spheres"), 404, -104, "NOT_FOUND");
  expectHealthy(*server_);
}

TEST_F(CastServer, BadJointValuesNameTheQueryParameter) {
  auto client = server_->client();
  const std::string base = "/v1/robots/bar_lab/spheres?joint_values=";
  {
    const auto res = client.Get((base + zeros(17)).c_str());
    expectError(res, 400, -100, "INVALID_REQUEST", "/query/joint_values");
    ASSERT_TRUE(res);
    EXPECT_NE(res->body.find("expected 18 joint values, got 17"), std::string::npos) << res->body;
  }
  expectError(client.Get((base + zeros(19)).c_str()), 400, -100, "INVALID_REQUEST",
              "/query/joint_values");
  expectError(client.Get(base.c_str()), 400, -100, "INVALID_REQUEST", "/query/joint_values");
  std::vector<std::string> values(18, "0");
  // Not numbers, and numbers outside joint 3's limits (robot1_joint_1, +-2.967 rad).
  for (const char* bad : {"abc", "nan", "inf", "-inf", "1e999", "", "1.5x", "1e308", "-3"}) {
    values[3] = bad;
    std::string text;
    for (std::size_t i = 0; i < values.size(); ++i) text += (i ? "," : "") + values[i];
    expectError(client.Get((base + text).c_str()), 400, -100, "INVALID_REQUEST",
                "/query/joint_values/3");
  }
  expectHealthy(*server_);
}

TEST_F(CastServer, UnknownRouteIsNotFoundWithErrorBody) {
  auto client = server_->client();
  expectError(client.Get("/v1/nothing_here"), 404, -104, "NOT_FOUND");
  expectError(client.Get("/"), 404, -104, "NOT_FOUND");
  expectError(client.Delete("/v1/robots/bar_lab/meshes"), 404, -104, "NOT_FOUND");
  expectHealthy(*server_);
}

TEST_F(CastServer, OversizedBodyIsRefusedBeforeItIsRead) {
  // Only the headers are sent: a 413 proves the server answered without waiting for the body.
  const std::string answer =
      rawExchange(server_->port(),
                  "POST /v1/scenes HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                  "Content-Length: 2000000\r\n\r\n");
  ASSERT_EQ(rawStatus(answer), 413) << answer;
  expectErrorBody(rawBody(answer), -100, "INVALID_REQUEST");

  // And through a client that sends the whole body.
  auto client = server_->client();
  const std::string body((1u << 20) + 1, ' ');
  const auto res = client.Post("/v1/executions/e_1/measurements", body, "application/json");
  if (res) expectError(res, 413, -100, "INVALID_REQUEST");
  // Exactly at the limit passes the guard and reaches the route (which finds no JSON in it).
  const auto at_limit = client.Post("/v1/executions/e_1/measurements", std::string(1u << 20, ' '),
                                    "application/json");
  ASSERT_TRUE(at_limit);
  EXPECT_EQ(at_limit->status, 400);
  expectHealthy(*server_);
}

TEST_F(CastServer, ConflictingContentLengthsAreRefused) {
  const std::string answer =
      rawExchange(server_->port(),
                  "POST /v1/scenes HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                  "Content-Length: 2\r\nContent-Length: 40\r\n\r\n{}");
  ASSERT_EQ(rawStatus(answer), 400) << answer;
  expectErrorBody(rawBody(answer), -100, "INVALID_REQUEST");
  EXPECT_EQ(rawBody(answer).at("error").at("message"),
            "conflicting Content-Length headers ('2' and '40')");
  // The same length twice is one length (RFC 7230 3.3.2).
  const std::string same =
      rawExchange(server_->port(),
                  "POST /v1/scenes HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                  "Content-Length: 2\r\nContent-Length: 2\r\n\r\n{}");
  EXPECT_EQ(rawStatus(same), 400) << same;  // reaches the route: {} is not a scene
  EXPECT_EQ(rawBody(same).at("error").at("source"), "request");
  expectHealthy(*server_);
}

TEST_F(CastServer, MultipartBodiesAreRefusedByName) {
  auto client = server_->client();
  httplib::MultipartFormDataItems items = {{"scene", "{}", "", "application/json"}};
  const auto res = client.Post("/v1/scenes", items);
  expectError(res, 415, -100, "INVALID_REQUEST");
  ASSERT_TRUE(res);
  EXPECT_NE(res->body.find("multipart/form-data"), std::string::npos) << res->body;
  EXPECT_NE(res->body.find("application/json"), std::string::npos) << res->body;
  expectHealthy(*server_);
}

TEST_F(CastServer, BodyWithoutContentLengthIsRefused) {
  auto client = server_->client();
  const auto chunked = client.Post(
      "/v1/scenes",
      [](std::size_t, httplib::DataSink& sink) {
        sink.write("{}", 2);
        sink.done();
        return true;
      },
      "application/json");
  expectError(chunked, 411, -100, "INVALID_REQUEST");

  const std::string answer =
      rawExchange(server_->port(), "POST /v1/scenes HTTP/1.1\r\nHost: x\r\n\r\n");
  ASSERT_EQ(rawStatus(answer), 411) << answer;
  expectErrorBody(rawBody(answer), -100, "INVALID_REQUEST");
  expectHealthy(*server_);
}

TEST(CastServerProcess, MetricsCountRequestsByRouteAndStatus) {
  // Its own server, so that the counts start from zero however the tests are run.
  ServerProcess server({});
  auto client = server.client();
  getJson(client, "/v1/version");
  client.Get("/v1/robots/no_such_robot");
  client.Get("/v1/nothing_here");
  const auto res = client.Get("/metrics");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  const std::string& text = res->body;
  for (const char* line :
       {"cast_http_requests_total{method=\"GET\",route=\"/v1/version\",status=\"200\"} 1",
        "cast_http_requests_total{method=\"GET\",route=\"/v1/robots/{id}\",status=\"404\"} 1",
        "cast_http_requests_total{method=\"GET\",route=\"unmatched\",status=\"404\"} 1",
        "cast_http_request_duration_seconds_count{method=\"GET\",route=\"/v1/version\"} 1",
        "# TYPE cast_http_requests_total counter", "cast_uptime_seconds "}) {
    EXPECT_NE(text.find(line), std::string::npos) << line << "\n" << text;
  }
}

// A token from --token; the suite's server also keeps the default body limit.
class CastServerWithToken : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server_ = std::make_unique<ServerProcess>(std::vector<std::string>{"--token", "s3cret"});
  }
  static void TearDownTestSuite() { server_.reset(); }
  static std::unique_ptr<ServerProcess> server_;
};
std::unique_ptr<ServerProcess> CastServerWithToken::server_;

TEST_F(CastServerWithToken, RequestsNeedTheBearerToken) {
  auto client = server_->client();
  {
    const auto res = client.Get("/v1/version");
    expectError(res, 401, -105, "UNAUTHORIZED");
    ASSERT_TRUE(res);
    EXPECT_EQ(res->get_header_value("WWW-Authenticate").rfind("Bearer", 0), 0u);
  }
  client.set_bearer_token_auth("wrong");
  expectError(client.Get("/v1/version"), 401, -105, "UNAUTHORIZED");
  expectError(client.Get("/metrics"), 401, -105, "UNAUTHORIZED");
  client.set_bearer_token_auth("s3cret");
  EXPECT_EQ(getJson(client, "/v1/version").at("version").is_string(), true);
  EXPECT_EQ(getJson(client, "/v1/robots").at("robots").at(0).at("id"), "bar_lab");
}

TEST_F(CastServerWithToken, TheSchemeIsCaseInsensitive) {
  const auto status = [&](const std::string& authorization) {
    return rawStatus(rawExchange(server_->port(),
                                 "GET /v1/version HTTP/1.1\r\nHost: x\r\n"
                                 "Authorization: " +
                                     authorization + "\r\n\r\n"));
  };
  EXPECT_EQ(status("bearer s3cret"), 200);
  EXPECT_EQ(status("BEARER s3cret"), 200);
  EXPECT_EQ(status("Bearer   s3cret"), 200);
  EXPECT_EQ(status("Basic s3cret"), 401);
  EXPECT_EQ(status("bearer s3cre"), 401);
  EXPECT_EQ(status("bearers3cret"), 401);
}

TEST_F(CastServerWithToken, HealthStaysOpen) {
  expectHealthy(*server_);
}

TEST_F(CastServerWithToken, AuthIsCheckedBeforeTheBody) {
  // No token and a huge announced body that never comes: 401, not 413 and not a timeout.
  const std::string answer = rawExchange(
      server_->port(), "POST /v1/scenes HTTP/1.1\r\nHost: x\r\nContent-Length: 999999999\r\n\r\n");
  ASSERT_EQ(rawStatus(answer), 401) << answer;
  expectErrorBody(rawBody(answer), -105, "UNAUTHORIZED");
  expectHealthy(*server_);
}

TEST(CastServerProcess, TokenFromTheEnvironment) {
  ServerProcess server({}, std::string("from-env"));
  auto client = server.client();
  expectError(client.Get("/v1/version"), 401, -105, "UNAUTHORIZED");
  client.set_bearer_token_auth("from-env");
  EXPECT_TRUE(getJson(client, "/v1/version").contains("version"));
}

TEST(CastServerProcess, SigtermStopsCleanly) {
  ServerProcess server({});
  expectHealthy(server);
  EXPECT_EQ(server.stop(), 0);
}

TEST(CastServerProcess, NonLoopbackHostWithoutTokenIsRefused) {
  const cast::testing::CommandRun run = cast::testing::runCommand(
      "env -u CAST_TOKEN " + std::string(CAST_SERVER) + " --host 0.0.0.0 --port 0");
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.err.find("without a token"), std::string::npos) << run.err;
}

TEST(CastServerProcess, BadArgumentsExitWithStatus2) {
  for (const char* args : {"--port 70000", "--max-body-mb 0", "--bogus 1", "--port"}) {
    const std::string command = std::string(CAST_SERVER) + " " + args + " >/dev/null 2>/dev/null";
    const int raw = std::system(command.c_str());
    ASSERT_TRUE(WIFEXITED(raw)) << args;
    EXPECT_EQ(WEXITSTATUS(raw), 2) << args;
  }
}

}  // namespace
