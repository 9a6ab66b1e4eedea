// Request latencies of the real cast-server (Release) on loopback: the server is started once as
// a child process (2 workers, a fresh data directory) and driven over HTTP with cpp-httplib's
// client, one request per connection as the server serves them. Each benchmark makes a bounded
// number of requests and reports the latency percentiles of its measured client:
//   health/clients:N        GET /v1/health while N - 1 more clients hammer it too;
//   health_during_plans     GET /v1/health while two clients keep both workers planning;
//   health_slow_clients     GET /v1/health while 50 connections send their headers a line every
//                           100 ms and never finish (each waits on the server's gate thread);
//   scene_create/new_field  POST /v1/scenes of the example's scene, shifted each time (built);
//   scene_create/cached     the same scene every time (the field comes from the cache: from
//                           disk the first time, then from memory);
//   plan_sync               POST /v1/plans, a 0.4 rad turn of robot1 on a stored scene;
//   large_answer            a plan of ~120 000 samples read whole 5 times and 4 at once: the
//                           server's RSS before, at its peak and once idle (memory counters).
// Counters: p50_ms, p99_ms, max_ms, and x_health_p50 (this p50 over health/clients:1's p50, the
// in-process baseline: what an HTTP round trip costs here).

#include "support/raw_connection.hpp"
#include "support/server_process.hpp"

#include <benchmark/benchmark.h>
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
#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

// The server under test: 2 workers, a fresh data directory; plans may take long.
class Server {
 public:
  Server() : process_({"--workers", "2"}) {}
  int port() const { return process_.port(); }
  httplib::Client client() const { return process_.client(120); }

 private:
  cast::testing::ServerProcess process_;
};

json readJson(const std::string& file) {
  std::ifstream in(std::string(CAST_SOURCE_DIR) + "/" + file);
  return json::parse(in);
}

// The example's scene with every object moved by `dx` (new content: a new field).
json shiftedScene(double dx) {
  json scene = readJson("examples/post_and_lintel/scene.json");
  for (json& object : scene.at("objects")) {
    json frame = object.value(
        "frame",
        json{{"point", {0.0, 0.0, 0.0}}, {"xaxis", {1.0, 0.0, 0.0}}, {"yaxis", {0.0, 1.0, 0.0}}});
    json& data = frame.contains("data") ? frame.at("data") : frame;
    data.at("point").at(0) = data.at("point").at(0).get<double>() + dx;
    object["frame"] = frame;
  }
  return scene;
}

json planBody(const std::string& scene, double delta) {
  const json plan = readJson("examples/post_and_lintel/plan.json");
  std::vector<double> q = plan.at("start").at("joint_values").get<std::vector<double>>();
  std::vector<double> robot1(q.begin(), q.begin() + 9);
  robot1[3] += delta;
  return {{"scene", scene},
          {"start", plan.at("start")},
          {"goal", {{"robot1", {{"configuration", {{"joint_values", robot1}}}}}}},
          {"options", {{"seed", 1}}}};
}

struct Fixture {
  Server server;
  std::string scene;  // for plans
  double health_p50_ms = 0.0;
  Fixture() {
    auto c = server.client();
    const auto res = c.Post("/v1/scenes", shiftedScene(0.0).dump(), "application/json");
    if (!res || res->status != 201) throw std::runtime_error("cannot create the bench scene");
    scene = json::parse(res->body).at("id");
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(i, v.size() - 1)];
}

void report(benchmark::State& state, const std::vector<double>& ms) {
  state.counters["p50_ms"] = percentile(ms, 0.50);
  state.counters["p99_ms"] = percentile(ms, 0.99);
  state.counters["max_ms"] = percentile(ms, 1.0);
  if (fixture().health_p50_ms > 0.0) {
    state.counters["x_health_p50"] = percentile(ms, 0.50) / fixture().health_p50_ms;
  }
}

// Runs `request` once per iteration, timing each; `background` clients run `load` meanwhile.
template <typename Request, typename Load>
std::vector<double> measure(benchmark::State& state, int background, Request request, Load load) {
  fixture();  // the server is up and has fitted its spheres before anything is timed
  std::atomic<bool> stop{false};
  std::vector<std::thread> others;
  for (int i = 0; i < background; ++i) {
    others.emplace_back([&, i] {
      while (!stop) load(i);
    });
  }
  std::vector<double> ms;
  for (auto _ : state) {
    const auto start = Clock::now();
    if (!request()) state.SkipWithError("request failed");
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
  }
  stop = true;
  for (std::thread& t : others) t.join();
  return ms;
}

bool health() {
  auto c = fixture().server.client();
  const auto res = c.Get("/v1/health");
  return res && res->status == 200;
}

void BM_Health(benchmark::State& state) {
  const int clients = static_cast<int>(state.range(0));
  const auto ms = measure(state, clients - 1, health, [](int) { health(); });
  if (clients == 1) fixture().health_p50_ms = percentile(ms, 0.5);
  report(state, ms);
}
BENCHMARK(BM_Health)->ArgName("clients")->Arg(1)->Arg(8)->Arg(32)->Iterations(2000)->UseRealTime();

// A connection that sends a request line and then a header line now and then, never the end.
class SlowClient : public cast::testing::RawConnection {
 public:
  explicit SlowClient(int port) : RawConnection(port) {
    send("GET /v1/health HTTP/1.1\r\nHost: x\r\n");
  }
};

void BM_HealthSlowClients(benchmark::State& state) {
  fixture();
  std::vector<std::unique_ptr<SlowClient>> slow;
  for (int i = 0; i < 50; ++i)
    slow.push_back(std::make_unique<SlowClient>(fixture().server.port()));
  const auto ms = measure(state, 1, health, [&](int) {
    for (auto& client : slow) client->send("X-Slow: 1\r\n");
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  });
  report(state, ms);
}
BENCHMARK(BM_HealthSlowClients)->Iterations(1000)->UseRealTime();

void BM_HealthDuringPlans(benchmark::State& state) {
  const auto ms = measure(state, 2, health, [](int i) {
    auto c = fixture().server.client();
    c.Post("/v1/plans", planBody(fixture().scene, 0.3 + 0.1 * i).dump(), "application/json");
  });
  report(state, ms);
}
BENCHMARK(BM_HealthDuringPlans)->Iterations(1000)->UseRealTime();

void BM_SceneCreate(benchmark::State& state) {
  const bool cached = state.range(0) == 1;
  int n = 0;
  const auto ms = measure(
      state, 0,
      [&] {
        auto c = fixture().server.client();
        const auto res = c.Post("/v1/scenes", shiftedScene(cached ? 0.0 : 0.001 * ++n).dump(),
                                "application/json");
        return res && res->status == 201 &&
               json::parse(res->body).at("field").at("cached").get<bool>() == cached;
      },
      [](int) {});
  report(state, ms);
}
BENCHMARK(BM_SceneCreate)
    ->ArgName("cached")
    ->Arg(0)
    ->Arg(1)
    ->Iterations(20)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

void BM_PlanSync(benchmark::State& state) {
  int n = 0;
  const auto ms = measure(
      state, 0,
      [&] {
        auto c = fixture().server.client();
        const auto res = c.Post("/v1/plans", planBody(fixture().scene, 0.2 + 0.01 * ++n).dump(),
                                "application/json");
        return res && res->status == 200;
      },
      [](int) {});
  report(state, ms);
}
BENCHMARK(BM_PlanSync)->Iterations(20)->UseRealTime()->Unit(benchmark::kMillisecond);

// Resident memory of `pid` in MiB: now (VmRSS) or its peak since the last reset (VmHWM).
double memoryMb(pid_t pid, const char* field) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind(field, 0) == 0) return std::stod(line.substr(std::strlen(field))) / 1024.0;
  }
  return -1.0;
}

// The largest answers: a plan of about 120 000 samples (bridge1 1.2 m and robot1's first axis
// 0.5 rad at speed_scale 0.01 and 1000 Hz) planned on a server of its own, then GET
// /v1/plans/{id} five times in a row and four at once. Counters: samples, answer_mb,
// rss_before_mb (after the plan, before the reads), peak_mb (during the reads), idle_mb (0.5 s
// after them), idle_x_before, get_s (one read alone).
void BM_LargeAnswer(benchmark::State& state) {
  cast::testing::ServerProcess server({"--workers", "2"});
  auto c = server.client(600);
  const auto scene_res = c.Post("/v1/scenes", shiftedScene(0.0).dump(), "application/json");
  if (!scene_res || scene_res->status != 201) {
    state.SkipWithError("cannot create the scene");
    return;
  }
  const json plan = readJson("examples/post_and_lintel/plan.json");
  std::vector<double> q = plan.at("start").at("joint_values").get<std::vector<double>>();
  std::vector<double> robot1(q.begin(), q.begin() + 9);
  robot1[0] += 1.2;
  robot1[3] += 0.5;
  const json body = {{"scene", json::parse(scene_res->body).at("id")},
                     {"start", plan.at("start")},
                     {"goal", {{"robot1", {{"configuration", {{"joint_values", robot1}}}}}}},
                     {"options", {{"seed", 1}, {"speed_scale", 0.01}, {"rate_hz", 1000}}},
                     {"async", false}};
  const auto planned = c.Post("/v1/plans", body.dump(), "application/json");
  if (!planned || planned->status != 200) {
    state.SkipWithError("the long plan failed");
    return;
  }
  const json answer = json::parse(planned->body);
  const std::string path = "/v1/plans/" + answer.at("id").get<std::string>();
  const double samples =
      static_cast<double>(answer.at("trajectory").at("data").at("points").size());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const pid_t pid = server.pid();
  double before = 0, peak = 0, idle = 0, get_s = 0;
  for (auto _ : state) {
    before = memoryMb(pid, "VmRSS:");
    std::ofstream("/proc/" + std::to_string(pid) + "/clear_refs") << "5";
    for (int i = 0; i < 5; ++i) {
      const auto start = Clock::now();
      const auto res = c.Get(path.c_str());
      get_s = std::chrono::duration<double>(Clock::now() - start).count();
      if (!res || res->status != 200) state.SkipWithError("a read failed");
    }
    std::vector<std::thread> readers;
    for (int i = 0; i < 4; ++i) {
      readers.emplace_back([&] {
        auto reader = server.client(600);
        const auto res = reader.Get(path.c_str());
        if (!res || res->status != 200) state.SkipWithError("a read failed");
      });
    }
    for (std::thread& t : readers) t.join();
    peak = memoryMb(pid, "VmHWM:");
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    idle = memoryMb(pid, "VmRSS:");
  }
  state.counters["samples"] = samples;
  state.counters["answer_mb"] = static_cast<double>(planned->body.size()) / 1e6;
  state.counters["rss_before_mb"] = before;
  state.counters["peak_mb"] = peak;
  state.counters["idle_mb"] = idle;
  state.counters["idle_x_before"] = idle / before;
  state.counters["get_s"] = get_s;
}
BENCHMARK(BM_LargeAnswer)->Iterations(1)->UseRealTime()->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
