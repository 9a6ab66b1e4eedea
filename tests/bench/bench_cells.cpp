// Cells uploaded to the real cast-server (Release) on loopback and planned for: for each cell, a
// fresh server (2 workers, an empty data directory) gets POST /v1/robots of the cell's files as
// a user sends them, and the time until its fit job ends is upload-to-ready cold; the same cell
// again under another id is the cached time (the fit read from the data directory's cache).
// Then 20 seeded table-top problems: the cell's start and goal (the arm on either side of a box
// on a table, the straight motion through the box) each joint moved by up to 0.15 rad or 0.15 m
// by the seed, planned with that seed; median and p95 of the plans that succeeded.
//   bar_lab       bar_lab's own files uploaded as any cell's (its cable housings left out: their
//                 models are files of its folder), against the built-in bar_lab's figures;
//   ur10e_robot, abb_irb4600_40_255, panda   compas_fab's robot library (../shared/robots or
//                 $CAST_ROBOT_LIBRARY; skipped without it);
//   four_robots   examples/four_robots, 34 joints; robot1 and robot3 (one bridge) move together.
// Counters: ready_cold_s, ready_cached_s, spheres, protrusion_p95_m, protrusion_max_m,
// links_outside_bound, pairs, plans_ok (of 20), plan_p50_s, plan_p95_s, and for bar_lab
// builtin_spheres / builtin_pairs (the built-in cell's, which the upload must match).

#include "cast/common/content_hash.hpp"
#include "support/base64.hpp"
#include "support/server_process.hpp"

#include <benchmark/benchmark.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

std::string readFile(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + file.string());
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// The file a mesh URI names, found as compas_robots finds it: package://NAME/rest in a folder
// NAME next to the URDF or up to two levels above it; a relative name against the URDF's folder.
std::optional<fs::path> meshFile(const std::string& uri, const fs::path& urdf) {
  const fs::path dir = fs::absolute(urdf).parent_path();
  std::vector<fs::path> candidates;
  if (uri.rfind("package://", 0) == 0) {
    const std::string rest = uri.substr(10);
    const std::string package = rest.substr(0, rest.find('/'));
    fs::path level = dir;
    for (int i = 0; i < 3; ++i, level = level.parent_path()) {
      candidates.push_back(level / package / rest.substr(package.size() + 1));
    }
  } else {
    candidates.push_back(dir / uri);
  }
  for (const fs::path& candidate : candidates) {
    if (fs::is_regular_file(candidate)) return candidate.lexically_normal();
  }
  return std::nullopt;
}

json uploadBody(const std::string& id, const fs::path& urdf, const fs::path& srdf,
                bool without_cables) {
  std::string text = readFile(urdf);
  if (without_cables) text = std::regex_replace(text, std::regex("<cable [\\s\\S]*?</cable>"), "");
  json body = {{"id", id}, {"urdf", text}, {"meshes", json::object()}};
  if (!srdf.empty()) body["srdf"] = readFile(srdf);
  const std::regex filename("filename=\"([^\"]+)\"");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), filename);
       it != std::sregex_iterator(); ++it) {
    const std::string uri = (*it)[1];
    if (body["meshes"].contains(uri)) continue;
    const std::optional<fs::path> file = meshFile(uri, urdf);
    if (!file) continue;  // a visual mesh left out (the panda's): the server warns
    const std::string bytes = readFile(*file);
    body["meshes"][uri] = {
        {"format", file->extension().string().substr(1)},
        {"data_base64", cast::testing::base64Encode(std::as_bytes(std::span(bytes)))}};
  }
  return body;
}

json getJson(httplib::Client& client, const std::string& path) {
  const auto res = client.Get(path.c_str());
  if (!res || res->status != 200) throw std::runtime_error("GET " + path + " failed");
  return json::parse(res->body);
}

// POST /v1/robots and wait for its job: seconds until ready. As the client does, the meshes
// the server has are sent by their digests (POST /v1/meshes/known first).
double upload(httplib::Client& client, json body) {
  const auto start = Clock::now();
  json digests = json::array();
  std::map<std::string, std::string> digest_of;
  for (const auto& [uri, value] : body.at("meshes").items()) {
    digest_of[uri] = cast::common::sha256Hex(value.dump());
    digests.push_back(digest_of[uri]);
  }
  const auto known =
      client.Post("/v1/meshes/known", json{{"sha256", digests}}.dump(), "application/json");
  if (!known || known->status != 200) throw std::runtime_error("POST /v1/meshes/known failed");
  const json have = json::parse(known->body).at("known");
  for (const auto& [uri, digest] : digest_of) {
    if (std::find(have.begin(), have.end(), digest) != have.end()) {
      body["meshes"][uri] = {{"sha256", digest}};
    }
  }
  const auto res = client.Post("/v1/robots", body.dump(), "application/json");
  if (!res || res->status != 202) {
    throw std::runtime_error("upload refused: " + (res ? res->body : std::string("no answer")));
  }
  const std::string job = json::parse(res->body).at("job");
  for (;;) {
    const json state = getJson(client, "/v1/jobs/" + job);
    if (state.at("state") == "succeeded") break;
    if (state.at("state") != "queued" && state.at("state") != "running") {
      throw std::runtime_error("fit failed: " + state.dump());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return std::chrono::duration<double>(Clock::now() - start).count();
}

json box(double cx, double cy, double cz, double sx, double sy, double sz) {
  return {{"dtype", "compas.geometry/Box"},
          {"data",
           {{"frame", {{"point", {cx, cy, cz}}, {"xaxis", {1, 0, 0}}, {"yaxis", {0, 1, 0}}}},
            {"xsize", sx},
            {"ysize", sy},
            {"zsize", sz}}}};
}

struct Cell {
  std::string id;
  fs::path urdf;
  fs::path srdf;
  bool without_cables = false;
  json objects;  // the scene
  std::vector<double> start, goal;
  std::vector<std::string> groups;  // that move (each group's part of goal)
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1,
                    static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5))];
}

json tableTop(double x, double height) {
  return json::array({{{"id", "table"}, {"mesh", box(x, 0.0, height / 2, 0.5, 1.4, height)}},
                      {{"id", "box"}, {"mesh", box(x, 0.0, height + 0.1, 0.2, 0.2, 0.2)}}});
}

void runCell(benchmark::State& state, const Cell& cell) {
  if (!fs::is_regular_file(cell.urdf)) {
    state.SkipWithError(("no " + cell.urdf.string() + " (set CAST_ROBOT_LIBRARY)").c_str());
    return;
  }
  for (auto _ : state) {
    cast::testing::ServerProcess server({"--workers", "2"});
    auto client = server.client(600);
    const double cold =
        upload(client, uploadBody(cell.id, cell.urdf, cell.srdf, cell.without_cables));
    const double cached =
        upload(client, uploadBody(cell.id + "_again", cell.urdf, cell.srdf, cell.without_cables));
    const json robot = getJson(client, "/v1/robots/" + cell.id);
    const json& total = robot.at("fit").at("spheres").at("total");
    state.counters["ready_cold_s"] = cold;
    state.counters["ready_cached_s"] = cached;
    state.counters["spheres"] = total.at("count").get<double>();
    state.counters["protrusion_p95_m"] = total.at("protrusion_p95_m").get<double>();
    state.counters["protrusion_max_m"] = total.at("protrusion_max_m").get<double>();
    state.counters["links_outside_bound"] = total.at("links_outside_bound").get<double>();
    state.counters["pairs"] = robot.at("fit").at("pairs").get<double>();
    if (cell.id == "bar_lab_uploaded") {
      const json builtin = getJson(client, "/v1/robots/bar_lab").at("fit");
      state.counters["builtin_spheres"] =
          builtin.at("spheres").at("total").at("count").get<double>();
      state.counters["builtin_pairs"] = builtin.at("pairs").get<double>();
    }

    json scene = {{"robot", cell.id}, {"objects", cell.objects}};
    const auto created = client.Post("/v1/scenes", scene.dump(), "application/json");
    if (!created || created->status != 201) throw std::runtime_error("scene refused");
    const std::string scene_id = json::parse(created->body).at("id");
    const std::vector<std::string> names = [&] {
      std::vector<std::string> out;
      for (const json& j : robot.at("joints")) out.push_back(j.at("name"));
      return out;
    }();
    std::vector<double> seconds;
    constexpr int kProblems = 20;
    for (int seed = 1; seed <= kProblems; ++seed) {
      std::mt19937 rng(static_cast<unsigned>(seed));
      std::uniform_real_distribution<double> nudge(-0.15, 0.15);
      std::vector<double> start = cell.start, goal = cell.goal;
      for (std::size_t i = 0; i < start.size(); ++i) {
        if (start[i] != goal[i]) {  // the joints the problem moves
          start[i] += nudge(rng);
          goal[i] += nudge(rng);
        }
      }
      json goals = json::object();
      for (const std::string& group : cell.groups) {
        std::vector<double> part;
        for (const json& name : robot.at("groups").at(group)) {
          part.push_back(goal[static_cast<std::size_t>(
              std::find(names.begin(), names.end(), name.get<std::string>()) - names.begin())]);
        }
        goals[group] = {{"configuration", {{"joint_values", part}}}};
      }
      const json body = {{"scene", scene_id},
                         {"start", {{"joint_values", start}}},
                         {"goal", goals},
                         {"options", {{"seed", seed}}}};
      const auto begin = Clock::now();
      const auto planned = client.Post("/v1/plans", body.dump(), "application/json");
      const double s = std::chrono::duration<double>(Clock::now() - begin).count();
      if (planned && planned->status == 200) seconds.push_back(s);
    }
    state.counters["plans_ok"] = static_cast<double>(seconds.size());
    state.counters["plan_p50_s"] = percentile(seconds, 0.5);
    state.counters["plan_p95_s"] = percentile(seconds, 0.95);
  }
}

fs::path library() {
  const char* dir = std::getenv("CAST_ROBOT_LIBRARY");
  return dir != nullptr && *dir != '\0' ? fs::path(dir)
                                        : fs::path(CAST_SOURCE_DIR) / ".." / "shared" / "robots";
}

Cell libraryCell(const std::string& folder, std::vector<double> start, std::vector<double> goal,
                 double x, double height, const std::string& group) {
  Cell cell;
  cell.id = folder;
  cell.urdf = library() / folder / "urdf" / "robot_description.urdf";
  cell.srdf = library() / folder / "robot_description_semantic.srdf";
  cell.objects = tableTop(x, height);
  cell.start = std::move(start);
  cell.goal = std::move(goal);
  cell.groups = {group};
  return cell;
}

void BM_Cell_ur10e(benchmark::State& state) {
  runCell(state, libraryCell("ur10e_robot", {0.6, -1.2, 1.4, -1.77, -1.57, 0.0},
                             {-0.6, -1.2, 1.4, -1.77, -1.57, 0.0}, 0.9, 0.4, "manipulator"));
}
void BM_Cell_abb(benchmark::State& state) {
  runCell(state, libraryCell("abb_irb4600_40_255", {0.6, 0.3, 0.6, 0.0, 1.0, 0.0},
                             {-0.6, 0.3, 0.6, 0.0, 1.0, 0.0}, 1.4, 0.4, "manipulator"));
}
void BM_Cell_panda(benchmark::State& state) {
  runCell(state, libraryCell("panda", {0.6, 0.2, 0.0, -1.8, 0.0, 2.0, 0.8, 0.02},
                             {-0.6, 0.2, 0.0, -1.8, 0.0, 2.0, 0.8, 0.02}, 0.55, 0.2, "panda_arm"));
}

// bar_lab's arms as the example parks them, robot1 turning 0.8 rad around the fence.
std::vector<double> barLabArms(std::initializer_list<double> extra_arms) {
  std::vector<double> q = {4.0, 2.0, 1.0, 0.0, 0.3, -0.4, 0.0, -1.4708, 0.0,
                           9.0, 3.0, 1.0, 0.0, 0.3, -0.4, 0.0, -1.4708, 0.0};
  q.insert(q.end(), extra_arms);
  return q;
}

void BM_Cell_bar_lab(benchmark::State& state) {
  Cell cell;
  cell.id = "bar_lab_uploaded";
  cell.urdf = fs::path(CAST_SOURCE_DIR) / "meshes" / "robots" / "bar_lab" / "bar_lab.urdf";
  cell.without_cables = true;
  cell.objects = json::array({{{"id", "crate"}, {"mesh", box(5.0, 4.0, 0.4, 0.8, 0.8, 0.8)}}});
  cell.start = barLabArms({});
  cell.goal = cell.start;
  cell.goal[3] = 0.8;
  cell.goal[1] = 2.5;
  cell.groups = {"robot1"};
  runCell(state, cell);
}

void BM_Cell_four_robots(benchmark::State& state) {
  Cell cell;
  cell.id = "four_robots";
  cell.urdf = fs::path(CAST_SOURCE_DIR) / "examples" / "four_robots" / "four_robots.urdf";
  cell.objects = json::array({{{"id", "crate"}, {"mesh", box(5.0, 3.0, 0.4, 0.8, 0.8, 0.8)}}});
  // robot3 and robot4 (appended to the stacked order) parked like their bridge's first arm.
  cell.start = barLabArms(
      {2.0, 1.0, 0.0, 0.3, -0.4, 0.0, -1.4708, 0.0, 2.0, 1.0, 0.0, 0.3, -0.4, 0.0, -1.4708, 0.0});
  cell.start[1] = 1.0;
  cell.start[10] = 1.0;
  cell.goal = cell.start;
  cell.goal[0] = 5.0;    // bridge1: robot1 and robot3 ride it
  cell.goal[3] = 0.8;    // robot1 joint 1
  cell.goal[20] = -0.8;  // robot3 joint 1
  cell.groups = {"robot1", "robot3"};
  runCell(state, cell);
}

BENCHMARK(BM_Cell_bar_lab)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_Cell_ur10e)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_Cell_abb)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_Cell_panda)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_Cell_four_robots)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
