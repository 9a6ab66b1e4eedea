// The reliability suite (RELIABILITY.md): hostile requests replayed against the real binary, each
// answered with a typed error while the server's peak memory stays bounded; the largest answers
// in bounded memory; a short time limit that holds through the certification of a long plan; and
// a kill -9 loop with concurrent writers after which nothing acknowledged is lost or changed. The
// slow-client, event-stream and full-disk cases are in test_connections.cpp and
// test_storage_limits.cpp; the health latency figures under load and under slow clients are in
// `scripts/bench server`.

#include "scene_fixtures.hpp"

#include <atomic>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <random>
#include <thread>

namespace {

using namespace cast_test;

std::string httpRequest(const std::string& method, const std::string& path,
                        const std::string& body = {}, const std::string& extra_headers = {},
                        const std::string& content_type = "application/json") {
  std::string request = method + " " + path + " HTTP/1.1\r\nHost: x\r\n" + extra_headers;
  if (method == "POST") {
    request += "Content-Type: " + content_type +
               "\r\nContent-Length: " + std::to_string(body.size()) + "\r\n";
  }
  return request + "\r\n" + body;
}

json sceneWithMesh(const json& mesh) {
  return {{"robot", "bar_lab"}, {"objects", json::array({{{"id", "hostile"}, {"mesh", mesh}}})}};
}

json fileMesh(const std::string& format, const std::string& bytes) {
  return {{"format", format}, {"data_base64", base64(bytes)}};
}

// A memory figure of `pid` from /proc/PID/status in MiB: "VmRSS:" now, "VmHWM:" its peak since
// the last reset.
double memoryMb(pid_t pid, const std::string& field) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind(field, 0) == 0) return std::stod(line.substr(field.size())) / 1024.0;
  }
  return -1.0;
}
double peakRssMb(pid_t pid) {
  return memoryMb(pid, "VmHWM:");
}
double rssMb(pid_t pid) {
  return memoryMb(pid, "VmRSS:");
}

void resetPeakRss(pid_t pid) {
  std::ofstream("/proc/" + std::to_string(pid) + "/clear_refs") << "5";
}

struct Hostile {
  std::string name;
  std::string request;  // raw HTTP
  int status;           // the typed answer expected
};

std::vector<Hostile> hostileRequests(const std::string& scene, const std::string& plan) {
  std::vector<Hostile> cases;
  const auto scenePost = [&](const std::string& name, const json& body, int status = 400) {
    cases.push_back({name, httpRequest("POST", "/v1/scenes", body.dump()), status});
  };
  const auto planPost = [&](const std::string& name, const json& options) {
    json body = planBody(scene, turnGoal(0.3));
    body["options"] = options;
    cases.push_back({name, httpRequest("POST", "/v1/plans", body.dump()), 400});
  };
  // Mesh files whose headers lie about their sizes, point outside, or hold NaN.
  std::string glb("glTF", 4);
  const std::uint32_t glb_header[] = {2, 22, 0xFFFFFFF0u, 0x4E4F534Au};  // version, length, JSON
  glb.append(reinterpret_cast<const char*>(glb_header), sizeof glb_header);
  glb.append("{}", 2);
  scenePost("glb_claims_4_gib_json", sceneWithMesh(fileMesh("glb", glb)));
  scenePost("ply_claims_2e9_vertices",
            sceneWithMesh(fileMesh("ply",
                                   "ply\nformat ascii 1.0\nelement vertex 2000000000\n"
                                   "property float x\nproperty float y\nproperty float z\n"
                                   "element face 1\nproperty list uchar int vertex_indices\n"
                                   "end_header\n0 0 0\n")));
  std::string stl(80, '\0');
  const std::uint32_t count = 0xFFFFFFFFu;
  stl.append(reinterpret_cast<const char*>(&count), 4);
  scenePost("stl_claims_4e9_triangles", sceneWithMesh(fileMesh("stl", stl)));
  scenePost("obj_mtllib_etc_passwd",
            sceneWithMesh(fileMesh("obj",
                                   "mtllib /etc/passwd\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
                                   "f 1 2 3\n")));
  scenePost("gltf_external_uri",
            sceneWithMesh(fileMesh("gltf", R"({"asset":{"version":"2.0"},"buffers":[{"uri":)"
                                           R"("../../etc/shadow","byteLength":36}]})")));
  scenePost("stl_nan_vertex", sceneWithMesh(fileMesh("stl", nanStl())));
  // Geometry beyond the world bound, and a field of 61 M nodes.
  json huge = sceneWithMesh(box("x", 5.0, 1.085, 1.095, 0.2).at("mesh"));
  huge["objects"][0]["mesh"]["data"]["xsize"] = 1e12;
  scenePost("box_1e12_m", huge);
  json fine = sceneWithMesh(box("x", 5.0, 5.0, 0.5, 0.2).at("mesh"));
  fine["field"] = {{"cell_m", 0.016}, {"min", {0, 0, 0}}, {"max", {10, 10, 2.5}}};
  scenePost("field_61_m_nodes", fine);
  json many = {{"robot", "bar_lab"}, {"objects", json::array()}};
  for (int i = 0; i < 1001; ++i) {
    many["objects"].push_back(box(std::string("b").append(std::to_string(i)), 6, 5, 0.3, 0.1));
  }
  scenePost("scene_1001_objects", many);
  json slash = sceneWithMesh(box("x", 6, 5, 0.3, 0.2).at("mesh"));
  slash["objects"][0]["id"] = "a/b";
  scenePost("object_id_with_slash", slash);
  json typo = sceneWithMesh(box("x", 6, 5, 0.3, 0.2).at("mesh"));
  typo["objects"][0]["fram"] = json::object();
  scenePost("unknown_scene_field", typo);
  // Options that multiply work or memory.
  planPost("speed_scale_1e-7", {{"speed_scale", 1e-7}});
  planPost("rate_hz_1e6", {{"rate_hz", 1e6}});
  planPost("support_states_x_interpolation", {{"support_states", 1000}, {"interpolation", 100}});
  planPost("time_limit_1e9_s", {{"time_limit_s", 1e9}});
  planPost("unknown_option", {{"speed", 1}});
  cases.push_back({"trajectory_rate_hz_1e6",
                   httpRequest("GET", "/v1/plans/" + plan + "/trajectory?rate_hz=1000000"), 400});
  std::string joints = "1e308";
  for (int i = 1; i < 18; ++i) joints += ",0";
  cases.push_back({"spheres_joint_1e308",
                   httpRequest("GET", "/v1/robots/bar_lab/spheres?joint_values=" + joints), 400});
  // JSON that is not.
  cases.push_back(
      {"json_nested_100000", httpRequest("POST", "/v1/scenes", std::string(100000, '[')), 400});
  cases.push_back({"json_number_1e999",
                   httpRequest("POST", "/v1/scenes", R"({"robot": "bar_lab", "objects": [1e999]})"),
                   400});
  cases.push_back(
      {"json_invalid_utf8",
       httpRequest("POST", "/v1/scenes", "{\"robot\": \"bar_\xff\xfe\", \"objects\": []}"), 400});
  // HTTP framing.
  std::string headers;
  for (int i = 0; i < 50000; ++i) headers += "X-H" + std::to_string(i) + ": v\r\n";
  cases.push_back({"headers_50000", httpRequest("GET", "/v1/health", {}, headers), 431});
  cases.push_back({"content_length_conflict",
                   "POST /v1/scenes HTTP/1.1\r\nHost: x\r\nContent-Length: 2\r\n"
                   "Content-Length: 9\r\n\r\n{}",
                   400});
  cases.push_back({"content_length_2_gib",
                   "POST /v1/scenes HTTP/1.1\r\nHost: x\r\nContent-Length: 2147483648\r\n\r\n",
                   413});
  cases.push_back({"transfer_encoding_chunked",
                   "POST /v1/scenes HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n"
                   "2\r\n{}\r\n0\r\n\r\n",
                   411});
  cases.push_back(
      {"multipart_body",
       httpRequest("POST", "/v1/scenes", "--x--\r\n", {}, "multipart/form-data; boundary=x"), 415});
  return cases;
}

TEST(Reliability, HostileRequestsGetTypedAnswersWithBoundedMemory) {
  ServerProcess server({});
  auto client = server.client();
  const std::string scene = createScene(client).at("id");
  const std::string plan = planTurn(client, scene, 0.3).at("id");
  const double baseline_mb = peakRssMb(server.pid());
  const json scenes_before = getJson(client, "/v1/scenes");

  const std::vector<Hostile> cases = hostileRequests(scene, plan);
  int typed = 0;
  std::ostringstream table;
  table << "hostile request                   status  peak RSS (MiB, baseline " << std::fixed
        << std::setprecision(0) << baseline_mb << ")\n";
  for (const Hostile& hostile : cases) {
    resetPeakRss(server.pid());
    const std::string answer = rawExchange(server.port(), hostile.request);
    const double peak_mb = peakRssMb(server.pid());
    const int status = rawStatus(answer);
    EXPECT_EQ(status, hostile.status) << hostile.name << ": " << answer.substr(0, 300);
    json body;
    try {
      body = rawBody(answer);
    } catch (const std::exception&) {
    }
    const bool is_typed = body.is_object() && body.contains("error") &&
                          body.at("error").contains("code") && body.at("error").contains("name") &&
                          !body.at("error").value("message", "").empty();
    EXPECT_TRUE(is_typed) << hostile.name << ": " << answer.substr(0, 300);
    if (status == hostile.status && is_typed) ++typed;
    // A hostile request costs at most a bounded amount of memory above what the server holds.
    EXPECT_LT(peak_mb, baseline_mb + 512.0) << hostile.name;
    table << std::left << std::setw(34) << hostile.name << std::right << std::setw(6) << status
          << std::setw(10) << peak_mb << "\n";
    expectHealthy(server);
  }
  std::cout << table.str() << typed << " of " << cases.size()
            << " hostile requests answered with the typed error expected\n";
  EXPECT_EQ(typed, static_cast<int>(cases.size()));
  // Nothing was stored by any of them.
  EXPECT_EQ(getJson(client, "/v1/scenes"), scenes_before);
}

// The largest answers the defaults allow come in bounded memory: a plan of about 100 000 samples
// (speed_scale 0.01 at 1000 Hz) planned, then read whole five times in a row and four times at
// once, every answer complete and the same; the server's peak stays under 1.5 GB and, once idle,
// its resident memory within 1.2x of what it held before the reads.
// bridge1 1.2 m along its rail and robot1's first axis half a turn, at 1 % of the limits and
// 1000 Hz: about 120 000 samples, whose certification alone takes many seconds.
json longPlanBody(const std::string& scene, double time_limit_s) {
  std::vector<double> q = startValues();
  std::vector<double> robot1(q.begin(), q.begin() + 9);
  robot1[0] += 1.2;
  robot1[3] += 0.5;
  json body = planBody(scene, {{"robot1", {{"configuration", {{"joint_values", robot1}}}}}}, false,
                       time_limit_s);
  body["options"]["speed_scale"] = 0.01;
  body["options"]["rate_hz"] = 1000;
  return body;
}

TEST(Reliability, LargeAnswersComeInBoundedMemory) {
  ServerProcess server({});
  auto client = server.client(300);
  const std::string scene = createScene(client).at("id");
  const json body = longPlanBody(scene, 120);
  const auto planned = postJson(client, "/v1/plans", body);
  ASSERT_TRUE(planned);
  ASSERT_EQ(planned->status, 200) << planned->body.substr(0, 300);
  const json plan = json::parse(planned->body);
  const std::size_t samples = plan.at("trajectory").at("data").at("points").size();
  EXPECT_GT(samples, 100000u);
  const std::string id = plan.at("id");
  const std::size_t answer_bytes = planned->body.size();

  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const double before_mb = rssMb(server.pid());
  resetPeakRss(server.pid());
  auto read = [&](httplib::Client& c) {
    const auto res = c.Get(("/v1/plans/" + id).c_str());
    return res && res->status == 200 ? res->body : std::string();
  };
  for (int i = 0; i < 5; ++i) {
    const std::string got = read(client);
    ASSERT_EQ(got.size(), answer_bytes) << "read " << i;
    EXPECT_EQ(json::parse(got).at("trajectory").at("data").at("points").size(), samples);
  }
  std::vector<std::thread> readers;
  std::vector<std::size_t> sizes(4);
  for (int i = 0; i < 4; ++i) {
    readers.emplace_back([&, i] {
      auto c = server.client(300);
      sizes[static_cast<std::size_t>(i)] = read(c).size();
    });
  }
  for (std::thread& t : readers) t.join();
  for (std::size_t size : sizes) EXPECT_EQ(size, answer_bytes);
  const double peak_mb = peakRssMb(server.pid());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const double idle_mb = rssMb(server.pid());
  std::cout << samples << " samples, " << static_cast<double>(answer_bytes) / 1e6
            << " MB answer: RSS before " << before_mb << " MiB, peak " << peak_mb
            << " MiB, idle after " << idle_mb << " MiB\n";
  EXPECT_LT(peak_mb, 1.5 * 1024.0);
  EXPECT_LT(idle_mb, 1.2 * before_mb);
  expectHealthy(server);
}

// A short time limit on that long plan holds through certification: the plan ends TIMED_OUT with
// certification stopped at the limit (the work after the deadline is counted in
// tests/planning: none), under the plan's limit and under --max-plan-s alike.
TEST(Reliability, AShortLimitStopsCertificationOfALongPlan) {
  ServerProcess server({"--max-plan-s", "1"});
  auto client = server.client(300);
  const std::string scene = createScene(client).at("id");
  for (const double limit : {0.5, 30.0}) {  // 30 s is capped at --max-plan-s 1
    const auto res = postJson(client, "/v1/plans", longPlanBody(scene, limit));
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 422) << res->body.substr(0, 300);
    const json answer = json::parse(res->body);
    EXPECT_EQ(answer.at("status"), "failed");
    EXPECT_EQ(answer.at("error").at("name"), "TIMED_OUT");
    EXPECT_NE(answer.at("error").at("message").get<std::string>().find(
                  "certification stopped at the time limit"),
              std::string::npos)
        << answer.at("error").dump();
    EXPECT_FALSE(answer.contains("trajectory"));
  }
  expectHealthy(server);
}

// A binary STL of n small triangles in rows.
std::string binaryStl(std::uint32_t n) {
  std::string stl(80, '\0');
  stl.append(reinterpret_cast<const char*>(&n), 4);
  for (std::uint32_t i = 0; i < n; ++i) {
    const float x = static_cast<float>(i % 500) * 0.01f;
    const float y = static_cast<float>(i / 500) * 0.01f;
    const float values[12] = {0, 0, 1, x, y, 0, x + 0.01f, y, 0, x, y + 0.01f, 0};
    stl.append(reinterpret_cast<const char*>(values), sizeof values);
    stl.append(2, '\0');
  }
  return stl;
}

TEST(Reliability, AMeshImportBeyondItsLimitsCostsOnlyItsChildProcess) {
  // Mesh files are imported in a child process with --import-mb of address space: 200000
  // triangles need more than 64 MB there. The server answers typed and its memory stays put.
  ServerProcess server({"--import-mb", "64"});
  auto client = server.client();
  const json scene = sceneWithMesh(fileMesh("stl", binaryStl(200000)));
  resetPeakRss(server.pid());
  const double before_mb = peakRssMb(server.pid());
  const auto res = postJson(client, "/v1/scenes", scene);
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400) << res->body;
  const json error = json::parse(res->body).at("error");
  EXPECT_EQ(error.at("name"), "INVALID_MESH");
  const std::string message = error.at("message");
  EXPECT_TRUE(message.find("bad_alloc") != message.npos ||
              message.find("memory limit") != message.npos ||
              message.find("isolated importer crashed") != message.npos)
      << message;
  // The server held the request body and its decoded bytes (a few times 7 MB), not the import.
  EXPECT_LT(peakRssMb(server.pid()), before_mb + 128.0);
  expectHealthy(server);
  // A file within the limit imports.
  const auto fine = postJson(client, "/v1/scenes", sceneWithMesh(fileMesh("stl", binaryStl(2000))));
  ASSERT_TRUE(fine);
  EXPECT_EQ(fine->status, 201) << fine->body;
}

// What one acknowledged write promised: the scene's objects (id and triangles) at a revision.
using Promised = std::map<std::pair<std::string, int>, json>;

json idsAndTriangles(const json& objects) {
  json out = json::array();
  for (const json& o : objects) out.push_back({o.at("id"), o.at("triangles")});
  return out;
}

TEST(Reliability, KillNineLoopWithConcurrentWritersLosesNothingAcknowledged) {
  constexpr int kCycles = 20;
  std::string pattern = (std::filesystem::temp_directory_path() / "cast_loop_XXXXXX").string();
  ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
  const std::vector<std::string> args = {"--data-dir", pattern};
  Promised promised;
  Promised last_cycle;  // acknowledged in the cycle before this one
  std::mutex mutex;
  std::mt19937 random(20261217);
  std::string shared_scene;
  int next_object = 0;
  for (int cycle = 0; cycle < kCycles; ++cycle) {
    ServerProcess server(args);
    auto client = server.client();
    // What the last cycle acknowledged just before its kill is there, unchanged (all of it is
    // checked once more at the end).
    for (const auto& [key, objects] : last_cycle) {
      const auto& [id, revision] = key;
      const json stored =
          getJson(client, "/v1/scenes/" + id + "?revision=" + std::to_string(revision));
      ASSERT_EQ(idsAndTriangles(stored.at("objects")), objects)
          << "cycle " << cycle << ": " << id << " revision " << revision;
    }
    last_cycle.clear();
    if (shared_scene.empty()) {
      shared_scene = createScene(client).at("id");
      promised[{shared_scene, 1}] =
          idsAndTriangles(getJson(client, "/v1/scenes/" + shared_scene).at("objects"));
    }
    // Writer 1 creates scenes; writer 2 adds objects to one scene, revision after revision.
    std::atomic<bool> stop{false};
    std::thread creator([&, cycle] {
      auto c = server.client();
      for (int i = 0; !stop; ++i) {
        json scene = smallScene();
        scene["objects"][0]["mesh"]["data"]["xsize"] = 0.2 + 0.001 * (cycle * 100 + i % 100);
        const auto res = postJson(c, "/v1/scenes", scene);
        if (!res) break;
        if (res->status != 201) continue;
        const json created = json::parse(res->body);
        const std::lock_guard lock(mutex);
        promised[{created.at("id"), 1}] = last_cycle[{created.at("id"), 1}] =
            idsAndTriangles(created.at("objects"));
      }
    });
    std::thread adder([&] {
      auto c = server.client();
      while (!stop) {
        int n = 0;
        {
          const std::lock_guard lock(mutex);
          n = next_object++;
        }
        const auto res =
            postJson(c, "/v1/scenes/" + shared_scene + "/objects",
                     {{"objects", json::array({box(std::string("o").append(std::to_string(n)), 6.0,
                                                   4.0 + 0.01 * n, 0.2, 0.1)})}});
        if (!res) break;
        if (res->status != 200) continue;
        const json added = json::parse(res->body);
        const std::lock_guard lock(mutex);
        promised[{shared_scene, added.at("revision").get<int>()}] =
            last_cycle[{shared_scene, added.at("revision").get<int>()}] =
                idsAndTriangles(added.at("objects"));
      }
    });
    std::this_thread::sleep_for(
        std::chrono::milliseconds(std::uniform_int_distribution<int>(300, 1500)(random)));
    server.kill9();
    stop = true;
    creator.join();
    adder.join();
  }
  // The last cycle's writes, after one more restart.
  ServerProcess server(args);
  auto client = server.client();
  for (const auto& [key, objects] : promised) {
    const auto& [id, revision] = key;
    EXPECT_EQ(idsAndTriangles(
                  getJson(client, "/v1/scenes/" + id + "?revision=" + std::to_string(revision))
                      .at("objects")),
              objects)
        << id << " revision " << revision;
  }
  std::cout << kCycles << " kill -9 cycles, " << promised.size()
            << " acknowledged scene revisions, all there unchanged\n";
  EXPECT_GT(promised.size(), static_cast<std::size_t>(kCycles));
  std::error_code ignored;
  std::filesystem::remove_all(pattern, ignored);
}

}  // namespace
