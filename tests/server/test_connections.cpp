// Connections a slow or hostile client holds open (RELIABILITY.md, "Connections"): headers sent a
// byte at a time, too many or too large headers, slow bodies, event-stream floods, and the listen
// backlog, on the real server.

#include "scene_fixtures.hpp"

#include <fcntl.h>

#include <atomic>
#include <cstdio>

namespace {

using namespace cast_test;

std::string errorMessage(const std::string& answer) {
  return rawBody(answer).at("error").at("message").get<std::string>();
}

TEST(Connections, HealthAnswersWhileFiftyClientsTrickleTheirHeaders) {
  // 1 worker, no queue, 1 event stream: 11 HTTP threads for the 50 slow clients below.
  ServerProcess server({"--workers", "1", "--max-queue", "0", "--max-event-streams", "1",
                        "--header-timeout-s", "6"});
  std::vector<std::unique_ptr<RawConnection>> slow;
  for (int i = 0; i < 50; ++i) {
    slow.push_back(std::make_unique<RawConnection>(server.port()));
    ASSERT_TRUE(slow.back()->send("GET /v1/health HTTP/1.1\r\nHost: x\r\n"));
  }
  // The slow clients send a header line every 100 ms, never the blank line, for 50 rounds (well
  // inside the 6 s header deadline) or until health has answered. Health must answer while they
  // are still at it; a server whose threads they hold answers only after they stop.
  std::atomic<bool> answered = false;
  std::atomic<bool> trickling = true;
  std::thread trickle([&] {
    for (int round = 0; round < 50 && !answered; ++round) {
      for (auto& connection : slow) connection->send("X-Slow: 1\r\n");
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    trickling = false;
  });
  httplib::Client health("127.0.0.1", server.port());
  health.set_read_timeout(60, 0);
  const auto res = health.Get("/v1/health");
  const bool during_trickle = trickling;
  answered = true;
  trickle.join();
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_TRUE(during_trickle) << "health answered only after the slow clients stopped";
  // Past the header deadline each of them gets a typed 408 and is closed.
  for (auto& connection : slow) {
    const std::string answer = connection->read(std::chrono::seconds(15));
    ASSERT_EQ(rawStatus(answer), 408) << answer;
    expectErrorBody(rawBody(answer), -100, "INVALID_REQUEST");
    EXPECT_NE(errorMessage(answer).find("request headers not complete within 6000 ms"),
              std::string::npos);
  }
  expectHealthy(server);
}

TEST(Connections, TooManyOrTooLargeHeadersGet431) {
  ServerProcess server({});
  std::string many = "GET /v1/health HTTP/1.1\r\nHost: x\r\n";
  for (int i = 0; i < 50'000; ++i) many += "X-H" + std::to_string(i) + ": v\r\n";
  many += "\r\n";
  const std::string too_many = rawExchange(server.port(), many);
  ASSERT_EQ(rawStatus(too_many), 431) << too_many.substr(0, 200);
  expectErrorBody(rawBody(too_many), -100, "INVALID_REQUEST");
  EXPECT_EQ(errorMessage(too_many), "more than 100 header lines");

  std::string large = "GET /v1/health HTTP/1.1\r\nHost: x\r\n";
  for (int i = 0; i < 20; ++i) large += "X-Big" + std::to_string(i) + ": " + std::string(4000, 'a') + "\r\n";
  large += "\r\n";
  const std::string too_large = rawExchange(server.port(), large);
  ASSERT_EQ(rawStatus(too_large), 431) << too_large.substr(0, 200);
  EXPECT_EQ(errorMessage(too_large), "request headers larger than 65536 bytes");

  // 100 header lines are still fine.
  std::string fine = "GET /v1/health HTTP/1.1\r\nHost: x\r\n";
  for (int i = 0; i < 99; ++i) fine += "X-H" + std::to_string(i) + ": v\r\n";
  fine += "\r\n";
  EXPECT_EQ(rawStatus(rawExchange(server.port(), fine)), 200);
  expectHealthy(server);
}

TEST(Connections, ABodyThatDoesNotArriveInTimeGets408) {
  ServerProcess server({"--body-timeout-s", "1"});
  RawConnection connection(server.port());
  ASSERT_TRUE(connection.send(
      "POST /v1/scenes HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
      "Content-Length: 100\r\n\r\n{\"robot\": "));
  const std::string answer = connection.read(std::chrono::seconds(10));
  ASSERT_EQ(rawStatus(answer), 408) << answer;
  expectErrorBody(rawBody(answer), -100, "INVALID_REQUEST");
  EXPECT_NE(errorMessage(answer).find("request body not complete within 1 s"), std::string::npos);
  auto client = server.client();
  EXPECT_TRUE(getJson(client, "/v1/scenes").at("scenes").empty());
  expectHealthy(server);
}

TEST(Connections, EventStreamsAreCappedAndFreedWhenTheClientLeaves) {
  ServerProcess server({"--workers", "1", "--max-event-streams", "2"});
  auto client = server.client();
  const std::string scene = createScene(client).at("id");
  const auto res = postJson(client, "/v1/plans", planBody(scene, swappedBridgesGoal(), true, 120));
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  const std::string job = json::parse(res->body).at("job");
  const std::string request =
      "GET /v1/jobs/" + job + "/events HTTP/1.1\r\nHost: x\r\n\r\n";

  std::vector<std::unique_ptr<RawConnection>> streams;
  for (int i = 0; i < 2; ++i) {
    streams.push_back(std::make_unique<RawConnection>(server.port()));
    ASSERT_TRUE(streams.back()->send(request));
    const std::string first = streams.back()->read(std::chrono::seconds(10), "event: progress");
    ASSERT_NE(first.find("event: progress"), std::string::npos) << first;
  }
  const std::string refused = rawExchange(server.port(), request);
  ASSERT_EQ(rawStatus(refused), 429) << refused;
  expectErrorBody(rawBody(refused), -106, "OVERLOADED");
  EXPECT_NE(refused.find("Retry-After: 5"), std::string::npos);
  expectHealthy(server);

  // A client that leaves gives its stream back (the server notices within about a second).
  streams.front()->close();
  bool admitted = false;
  for (int attempt = 0; attempt < 50 && !admitted; ++attempt) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    RawConnection again(server.port());
    again.send(request);
    admitted = again.read(std::chrono::seconds(10), "\r\n\r\n").rfind("HTTP/1.1 200", 0) == 0;
  }
  EXPECT_TRUE(admitted);
  const auto cancelled = client.Delete(("/v1/jobs/" + job).c_str());
  ASSERT_TRUE(cancelled);
  EXPECT_EQ(cancelled->status, 200) << cancelled->body;
}

TEST(Connections, AStopRightAfterStartUpEndsTheServer) {
  // SIGTERM as soon as the port is announced, before the listen loop may have started: the
  // server must still stop (it used to keep accepting, and this test hung).
  for (int k = 0; k < 20; ++k) {
    ServerProcess server({});
    EXPECT_EQ(server.stop(), 0) << "start " << k;
  }
}

TEST(Connections, TheListenBacklogIsNotFive) {
  ServerProcess server({});
  const std::string command = "ss -ltnH 'sport = :" + std::to_string(server.port()) + "'";
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) GTEST_SKIP() << "cannot run ss";
  char line[512] = {};
  const bool read = std::fgets(line, sizeof line, pipe) != nullptr;
  ::pclose(pipe);
  if (!read) GTEST_SKIP() << "ss printed nothing for the listening socket";
  // "LISTEN 0 4096 127.0.0.1:PORT ...": the third column is the backlog.
  std::istringstream columns(line);
  std::string state;
  int queued = 0;
  int backlog = 0;
  columns >> state >> queued >> backlog;
  EXPECT_EQ(state, "LISTEN");
  EXPECT_GE(backlog, 128) << line;
}

}  // namespace
