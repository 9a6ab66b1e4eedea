// An assembly planned by the real cast-server (Release) on loopback with 1 and 2 workers: the
// timber frame (examples/timber_frame/assembly.json, compas_timber's test model, 518 maneuvers;
// another file with CAST_BENCH_ASSEMBLY=path relative to the repository, e.g.
// examples/post_and_lintel/assembly.json), its maneuvers planned in parallel once their chain is
// resolved. Each benchmark starts a fresh server with that many workers (its field and robot fit
// cached by a first, untimed run of the first step in the same data directory), POSTs the
// assembly and waits for its job.
// Counters: maneuvers, maneuvers_per_s, speedup (against the 1-worker run of the same process),
// and identical (1 when every maneuver's trajectory equals the 1-worker run's).

#include "support/server_process.hpp"

#include <benchmark/benchmark.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdlib>
#include <fstream>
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

// The assembly (or its first step only) on a server with `workers` workers over `data_dir`.
Run assemble(const std::string& data_dir, int workers, bool keep_trajectories,
             bool first_step = false) {
  cast::testing::ServerProcess server(
      {"--workers", std::to_string(workers), "--data-dir", data_dir});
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

void BM_AssemblyWorkers(benchmark::State& state) {
  const int workers = static_cast<int>(state.range(0));
  Run run;
  for (auto _ : state) {
    run = workers == 1 ? baseline().one : assemble(baseline().dir.path(), workers, true);
    state.SetIterationTime(run.seconds);
  }
  state.counters["maneuvers"] = static_cast<double>(run.maneuvers);
  state.counters["maneuvers_per_s"] = static_cast<double>(run.maneuvers) / run.seconds;
  state.counters["speedup"] = baseline().one.seconds / run.seconds;
  state.counters["identical"] = run.trajectories == baseline().one.trajectories ? 1.0 : 0.0;
}
BENCHMARK(BM_AssemblyWorkers)
    ->ArgName("workers")
    ->Arg(1)
    ->Arg(2)
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
