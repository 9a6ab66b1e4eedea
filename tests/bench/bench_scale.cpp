// Scaling of the real cast-server (Release) on loopback.
//
// assembly/workers:N and assembly_replicas/replicas:N: an assembly planned with 1 and 2 workers
// in one server (SQLite), and on 1, 2 and 3 replicas (one worker each) sharing one PostgreSQL
// database (a throwaway cluster), the assembly POSTed to the first replica (which walks its chain
// and plans what the others do not claim: counter planned_elsewhere): the timber frame
// (examples/timber_frame/assembly.json, compas_timber's test model, 518 maneuvers; another file
// with CAST_BENCH_ASSEMBLY=path relative to the repository, e.g.
// examples/post_and_lintel/assembly.json), its maneuvers planned in parallel once their chain is
// resolved. Each run starts fresh servers (their field and robot fit cached by a first, untimed
// run of the first step in the same data directories), POSTs the assembly and waits for its job.
// Counters: maneuvers, maneuvers_per_s, speedup (against the 1-worker run of the same process),
// and identical (1 when every maneuver's trajectory equals the 1-worker run's).
//
// plans/engine:E/clients:N: plan-request throughput and latency, N clients each sending
// synchronous plans (a short turn of robot1 in a stored scene) for 15 s to one server with 2
// workers on SQLite (E = 0) or PostgreSQL (E = 1). Counters: plans_per_s, p50_ms, p99_ms, and on
// PostgreSQL x_sqlite (its throughput over SQLite's at the same N, this process).

#include "support/postgres_cluster.hpp"
#include "support/server_process.hpp"

#include <benchmark/benchmark.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

json readJson(const std::string& file) {
  std::ifstream in(std::string(CAST_SOURCE_DIR) + "/" + file);
  return json::parse(in);
}

json getJson(httplib::Client& client, const std::string& path) {
  const auto res = client.Get(path.c_str());
  if (!res || res->status != 200) throw std::runtime_error("GET " + path + " failed");
  return json::parse(res->body);
}

struct Run {
  double seconds = 0.0;
  std::size_t maneuvers = 0;
  std::vector<json> trajectories;  // of the planned maneuvers, in order
};

std::string assemblyFile() {
  const char* given = std::getenv("CAST_BENCH_ASSEMBLY");
  return given != nullptr && *given != '\0' ? given : "examples/timber_frame/assembly.json";
}

// The assembly (or its first step only) POSTed to `server` and waited for.
Run assembleOn(const cast::testing::ServerProcess& server, bool keep_trajectories,
               bool first_step) {
  auto client = server.client(3600);
  json assembly = readJson(assemblyFile());
  if (first_step) assembly["steps"] = json::array({assembly["steps"][0]});
  const std::string body = assembly.dump();
  const auto start = Clock::now();
  const auto res = client.Post("/v1/assemblies", body, "application/json");
  if (!res || res->status != 202) throw std::runtime_error("assembly refused");
  const json accepted = json::parse(res->body);
  for (;;) {
    const json job = getJson(client, "/v1/jobs/" + accepted.at("job").get<std::string>());
    if (job.at("state") == "succeeded") break;
    if (job.at("state") != "queued" && job.at("state") != "running") {
      throw std::runtime_error("assembly failed: " + job.dump());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  Run run;
  run.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  const json result =
      getJson(client, "/v1/assemblies/" + accepted.at("assembly").get<std::string>());
  const json& maneuvers = result.at("result").at("maneuvers");
  run.maneuvers = maneuvers.size();
  if (keep_trajectories) {
    for (const json& m : maneuvers) {
      if (!m.contains("plan")) continue;
      json t = getJson(client, "/v1/plans/" + m.at("plan").get<std::string>() + "/trajectory");
      t.at("data").erase("planning_time");
      run.trajectories.push_back(std::move(t));
    }
  }
  return run;
}

// The assembly (or its first step only) on a server with `workers` workers over `data_dir`.
Run assemble(const std::string& data_dir, int workers, bool keep_trajectories,
             bool first_step = false) {
  cast::testing::ServerProcess server(
      {"--workers", std::to_string(workers), "--data-dir", data_dir});
  return assembleOn(server, keep_trajectories, first_step);
}

struct Baseline {
  cast::testing::TempDir dir{"cast_bench_scale_"};
  Run one;
  Baseline() {
    assemble(dir.path(), 1, false, true);  // fits the robot and caches the field: not timed
    one = assemble(dir.path(), 1, true);
  }
};

Baseline& baseline() {
  static Baseline b;
  return b;
}

// The counters of an assembly run, against the 1-worker run of this process.
void reportAgainstBaseline(benchmark::State& state, const Run& run) {
  state.counters["maneuvers"] = static_cast<double>(run.maneuvers);
  state.counters["maneuvers_per_s"] = static_cast<double>(run.maneuvers) / run.seconds;
  state.counters["speedup"] = baseline().one.seconds / run.seconds;
  state.counters["identical"] = run.trajectories == baseline().one.trajectories ? 1.0 : 0.0;
}

void BM_AssemblyWorkers(benchmark::State& state) {
  const int workers = static_cast<int>(state.range(0));
  Run run;
  for (auto _ : state) {
    run = workers == 1 ? baseline().one : assemble(baseline().dir.path(), workers, true);
    state.SetIterationTime(run.seconds);
  }
  reportAgainstBaseline(state, run);
}
BENCHMARK(BM_AssemblyWorkers)
    ->ArgName("workers")
    ->Arg(1)
    ->Arg(2)
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kSecond);

// The maneuvers of other replicas' assemblies a replica planned (its /metrics counter).
double plannedForOthers(const cast::testing::ServerProcess& server) {
  auto client = server.client();
  const auto res = client.Get("/metrics");
  if (!res || res->status != 200) return 0;
  const std::string name = "cast_maneuvers_planned_for_others_total ";
  const std::size_t at = res->body.find("\n" + name);
  return at == std::string::npos ? 0 : std::stod(res->body.substr(at + 1 + name.size()));
}

// Replicas of one PostgreSQL database, one worker each, each over its own data directory (warmed
// by an untimed first step, as the baseline's).
void BM_AssemblyReplicas(benchmark::State& state) {
  if (const auto reason = cast::testing::PostgresCluster::unavailableReason()) {
    state.SkipWithError(reason->c_str());
    return;
  }
  const int count = static_cast<int>(state.range(0));
  Run run;
  double elsewhere = 0;
  for (auto _ : state) {
    cast::testing::PostgresCluster cluster;
    std::vector<std::unique_ptr<cast::testing::TempDir>> dirs;
    std::vector<std::unique_ptr<cast::testing::ServerProcess>> replicas;
    for (int i = 0; i < count; ++i) {
      dirs.push_back(std::make_unique<cast::testing::TempDir>("cast_bench_replica_"));
      replicas.push_back(std::make_unique<cast::testing::ServerProcess>(std::vector<std::string>{
          "--workers", "1", "--data-dir", dirs.back()->path(), "--store", cluster.url()}));
      assembleOn(*replicas.back(), false, true);  // warms this replica's caches: not timed
    }
    run = assembleOn(*replicas.front(), true, false);
    state.SetIterationTime(run.seconds);
    elsewhere = 0;
    for (std::size_t i = 1; i < replicas.size(); ++i) {
      elsewhere += plannedForOthers(*replicas[i]);
    }
  }
  reportAgainstBaseline(state, run);
  state.counters["planned_elsewhere"] = elsewhere;
}
BENCHMARK(BM_AssemblyReplicas)
    ->ArgName("replicas")
    ->Arg(1)
    ->Arg(2)
    ->Arg(3)
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kSecond);

// A synchronous plan of a short turn of robot1 in `scene` (the post-and-lintel example's start).
std::string turnPlan(const std::string& scene, double delta) {
  static const json plan = readJson("examples/post_and_lintel/plan.json");
  std::vector<double> q = plan.at("start").at("joint_values").get<std::vector<double>>();
  std::vector<double> robot1(q.begin(), q.begin() + 9);
  robot1[3] += delta;
  return json{{"scene", scene},
              {"start", plan.at("start")},
              {"goal", {{"robot1", {{"configuration", {{"joint_values", robot1}}}}}}},
              {"options", {{"seed", 1}}}}
      .dump();
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

std::map<int, double>& sqliteThroughput() {
  static std::map<int, double> by_clients;
  return by_clients;
}

void BM_PlanThroughput(benchmark::State& state) {
  const bool postgres = state.range(0) == 1;
  const int clients = static_cast<int>(state.range(1));
  if (postgres) {
    if (const auto reason = cast::testing::PostgresCluster::unavailableReason()) {
      state.SkipWithError(reason->c_str());
      return;
    }
  }
  std::optional<cast::testing::PostgresCluster> cluster;
  if (postgres) cluster.emplace();
  cast::testing::TempDir dir("cast_bench_plans_");
  std::vector<std::string> args = {"--workers", "2", "--max-queue", "64", "--data-dir", dir.path()};
  if (postgres) args.insert(args.end(), {"--store", cluster->url()});
  cast::testing::ServerProcess server(args);
  std::string scene;
  {
    auto c = server.client(120);
    const auto res = c.Post("/v1/scenes", readJson("examples/post_and_lintel/scene.json").dump(),
                            "application/json");
    if (!res || res->status != 201) throw std::runtime_error("cannot create the bench scene");
    scene = json::parse(res->body).at("id");
    c.Post("/v1/plans", turnPlan(scene, 0.3), "application/json");  // loads the robot's models
  }
  std::vector<double> latencies_ms;
  std::atomic<int> failures{0};
  double seconds = 0.0;
  for (auto _ : state) {
    std::mutex mutex;
    std::atomic<bool> stop{false};
    const auto start = Clock::now();
    std::vector<std::thread> threads;
    for (int c = 0; c < clients; ++c) {
      threads.emplace_back([&, c] {
        auto client = server.client(120);
        for (int i = 0; !stop; ++i) {
          const auto sent = Clock::now();
          const auto res = client.Post(
              "/v1/plans", turnPlan(scene, 0.2 + 0.001 * ((c * 7 + i) % 50)), "application/json");
          const double ms = std::chrono::duration<double, std::milli>(Clock::now() - sent).count();
          if (!res || res->status != 200) {
            ++failures;
            continue;
          }
          const std::lock_guard lock(mutex);
          latencies_ms.push_back(ms);
        }
      });
    }
    std::this_thread::sleep_for(std::chrono::seconds(15));
    stop = true;
    for (std::thread& t : threads) t.join();
    seconds = std::chrono::duration<double>(Clock::now() - start).count();
    state.SetIterationTime(seconds);
  }
  const double throughput = static_cast<double>(latencies_ms.size()) / seconds;
  state.counters["plans"] = static_cast<double>(latencies_ms.size());
  state.counters["failures"] = failures.load();
  state.counters["plans_per_s"] = throughput;
  state.counters["p50_ms"] = percentile(latencies_ms, 0.50);
  state.counters["p99_ms"] = percentile(latencies_ms, 0.99);
  if (!postgres) sqliteThroughput()[clients] = throughput;
  if (postgres && sqliteThroughput().count(clients) != 0) {
    state.counters["x_sqlite"] = throughput / sqliteThroughput()[clients];
  }
}
BENCHMARK(BM_PlanThroughput)
    ->ArgNames({"engine", "clients"})
    ->ArgsProduct({{0, 1}, {1, 8, 32}})
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
