#pragma once
// Request bodies for the scene and plan tests: boxes as COMPAS Box data, the post-and-lintel
// example's start configuration, and goals that are quick, or impossible, to plan.

#include "server_process.hpp"

namespace cast_test {

/// Standard base64 with padding (mesh files inside JSON).
inline std::string base64(const std::string& bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::size_t n = std::min<std::size_t>(3, bytes.size() - i);
    std::uint32_t v = 0;
    for (std::size_t k = 0; k < 3; ++k) {
      v = (v << 8) | (k < n ? static_cast<unsigned char>(bytes[i + k]) : 0u);
    }
    for (std::size_t k = 0; k < 4; ++k) {
      out += k <= n ? kAlphabet[(v >> (18 - 6 * k)) & 63] : '=';
    }
  }
  return out;
}

// A binary STL of one triangle whose first vertex has x = NaN.
inline std::string nanStl() {
  std::string stl(80, '\0');
  const std::uint32_t count = 1;
  stl.append(reinterpret_cast<const char*>(&count), 4);
  const float values[12] = {0, 0, 1, std::nanf(""), 0, 0, 1, 0, 0, 0, 1, 0};
  stl.append(reinterpret_cast<const char*>(values), sizeof values);
  stl.append(2, '\0');
  return stl;
}

inline json box(const std::string& id, double x, double y, double z, double size) {
  return {{"id", id},
          {"mesh",
           {{"dtype", "compas.geometry/Box"},
            {"data",
             {{"frame", {{"point", {x, y, z}}, {"xaxis", {1, 0, 0}}, {"yaxis", {0, 1, 0}}}},
              {"xsize", size},
              {"ysize", size},
              {"zsize", size}}}}}};
}

/// A scene far from both robots' start poses.
inline json smallScene() {
  return {{"robot", "bar_lab"}, {"objects", json::array({box("crate", 6.5, 5.5, 0.3, 0.4)})}};
}

/// The example's start: both arms folded, bridge1 at x = 4, bridge2 at x = 9.
inline std::vector<double> startValues() {
  std::ifstream in(std::string(CAST_SOURCE_DIR) + "/examples/post_and_lintel/plan.json");
  const json plan = json::parse(in);
  return plan.at("start").at("joint_values").get<std::vector<double>>();
}

inline json startJson() {
  return {{"joint_values", startValues()}};
}

/// robot1 turns its first axis by `delta` rad: a short transit in free space.
inline json turnGoal(double delta) {
  std::vector<double> q = startValues();
  std::vector<double> robot1(q.begin(), q.begin() + 9);
  robot1[3] += delta;
  return {{"robot1", {{"configuration", {{"joint_values", robot1}}}}}};
}

/// The bridges swapped along their shared rail: each pose is free, but no path leads there, so
/// the planner searches until its time limit (or a cancel).
inline json swappedBridgesGoal() {
  std::vector<double> q = startValues();
  q[0] = 11.0;
  q[9] = 6.0;
  return {{"joint_values", q}};
}

inline json planBody(const std::string& scene, const json& goal, bool async = false,
                     double time_limit_s = 20.0) {
  return {{"scene", scene},
          {"start", startJson()},
          {"goal", goal},
          {"options", {{"seed", 1}, {"time_limit_s", time_limit_s}}},
          {"async", async}};
}

inline httplib::Result postJson(httplib::Client& client, const std::string& path,
                                const json& body) {
  return client.Post(path.c_str(), body.dump(), "application/json");
}

inline json createScene(httplib::Client& client, const json& scene = smallScene()) {
  const auto res = postJson(client, "/v1/scenes", scene);
  if (!res || res->status != 201) {
    throw std::runtime_error("scene creation failed: " + (res ? res->body : "no response"));
  }
  return json::parse(res->body);
}

/// A synchronous plan of robot1 turning by `delta` in `scene`: the plan answer (status 200).
inline json planTurn(httplib::Client& client, const std::string& scene, double delta) {
  const auto res = postJson(client, "/v1/plans", planBody(scene, turnGoal(delta)));
  if (!res || res->status != 200) {
    throw std::runtime_error("the turn plan failed: " + (res ? res->body : "no response"));
  }
  return json::parse(res->body);
}

/// An assembly body in smallScene() from the example's start, seed 1, with these steps.
inline json assemblyBody(const json& steps) {
  json assembly = smallScene();
  assembly["start"] = startJson();
  assembly["options"] = {{"seed", 1}};
  assembly["steps"] = steps;
  return assembly;
}

/// Polls GET /v1/jobs/{id} until `done(job)` or 60 s.
template <typename Done>
json waitForJob(httplib::Client& client, const std::string& id, Done done) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  json job;
  while (std::chrono::steady_clock::now() < deadline) {
    job = getJson(client, "/v1/jobs/" + id);
    if (done(job)) return job;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  throw std::runtime_error("job " + id + " did not get there: " + job.dump());
}

inline json waitUntilFinished(httplib::Client& client, const std::string& id) {
  return waitForJob(client, id, [](const json& job) {
    const std::string state = job.at("state");
    return state != "queued" && state != "running";
  });
}

}  // namespace cast_test
