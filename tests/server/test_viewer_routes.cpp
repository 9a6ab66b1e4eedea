// What the browser viewer reads (docs/viewer.md): its static files at /viewer/ (open without the
// token, nothing outside their directory), a plan's scene and its clearance over time, and a
// slice of a scene's distance field.

#include "scene_fixtures.hpp"

#include <gtest/gtest.h>

namespace {

using namespace cast_test;

// A viewer directory with a file of each type, a subfolder, and things that must not be served:
// a hidden file, a file of another type, and a symlink to a file outside the directory.
class ViewerFiles {
 public:
  ViewerFiles() {
    std::filesystem::create_directories(root_ / "site" / "vendor");
    write("site/index.html", "<!doctype html><title>viewer</title>");
    write("site/viewer.js", "export const a = 1;");
    write("site/viewer.css", "body {}");
    write("site/plot.svg", "<svg xmlns=\"http://www.w3.org/2000/svg\"/>");
    write("site/vendor/three.module.js", "export const REVISION = '0';");
    write("site/.hidden.js", "hidden");
    write("site/notes.txt", "not a viewer file type");
    write("secret.html", "outside the viewer directory");
    std::filesystem::create_symlink(root_ / "secret.html", root_ / "site" / "link.html");
  }
  std::string site() const { return (root_ / "site").string(); }

 private:
  void write(const std::string& name, const std::string& text) {
    std::ofstream(root_ / name) << text;
  }
  DataDir dir_;  // a temporary directory, removed with it
  std::filesystem::path root_ = dir_.path();
};

std::string rawGet(int port, const std::string& target) {
  return rawExchange(port, "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
}

TEST(Viewer, ServesItsFilesWithoutTheTokenAndNothingElse) {
  const ViewerFiles files;
  ServerProcess server({"--viewer-dir", files.site(), "--token", "s3cret"});
  auto client = server.client();

  const auto index = client.Get("/viewer/");
  ASSERT_TRUE(index);
  EXPECT_EQ(index->status, 200);
  EXPECT_EQ(index->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_EQ(index->body, "<!doctype html><title>viewer</title>");
  const auto bare = client.Get("/viewer");
  ASSERT_TRUE(bare);
  EXPECT_EQ(bare->status, 301);
  EXPECT_EQ(bare->get_header_value("Location"), "/viewer/");
  for (const auto& [file, type] : std::vector<std::pair<std::string, std::string>>{
           {"index.html", "text/html; charset=utf-8"},
           {"viewer.js", "text/javascript; charset=utf-8"},
           {"viewer.css", "text/css; charset=utf-8"},
           {"plot.svg", "image/svg+xml"},
           {"vendor/three.module.js", "text/javascript; charset=utf-8"}}) {
    const auto res = client.Get(("/viewer/" + file).c_str());
    ASSERT_TRUE(res) << file;
    EXPECT_EQ(res->status, 200) << file;
    EXPECT_EQ(res->get_header_value("Content-Type"), type) << file;
  }
  // The API still needs the token.
  expectError(client.Get("/v1/scenes"), 401, -105, "UNAUTHORIZED");

  // Sent as raw bytes: clients would normalize the dots away.
  for (const char* target :
       {"/viewer/../secret.html", "/viewer/%2e%2e/secret.html", "/viewer/%2E%2E%2Fsecret.html",
        "/viewer/vendor/../../secret.html", "/viewer/..%2f..%2fsecret.html", "/viewer//etc/passwd",
        "/viewer/%2Fetc%2Fpasswd", "/viewer/./index.html", "/viewer/link.html",
        "/viewer/.hidden.js", "/viewer/notes.txt", "/viewer/missing.js", "/viewer/vendor/",
        "/viewer/vendor", "/viewer/index.html%00.js"}) {
    const std::string answer = rawGet(server.port(), target);
    EXPECT_EQ(rawStatus(answer), 404) << target << "\n" << answer.substr(0, 300);
    EXPECT_EQ(answer.find("outside the viewer directory"), std::string::npos) << target;
  }
  const json body = rawBody(rawGet(server.port(), "/viewer/%2e%2e/secret.html"));
  expectErrorBody(body, -104, "NOT_FOUND");
}

TEST(Viewer, AMissingViewerDirectoryIsNotFound) {
  ServerProcess server({"--viewer-dir", "/nonexistent/cast-viewer"});
  auto client = server.client();
  expectError(client.Get("/viewer/"), 404, -104, "NOT_FOUND");
}

TEST(Viewer, FieldSliceOfASceneRevision) {
  ServerProcess server({});
  auto client = server.client();
  const json scene = createScene(client);
  const std::string id = scene.at("id");
  const json slice = getJson(client, "/v1/scenes/" + id + "/field?z=0.3");
  EXPECT_EQ(slice.at("revision"), 1);
  EXPECT_EQ(slice.at("z"), 0.3);
  const int nx = slice.at("dims").at(0);
  const int ny = slice.at("dims").at(1);
  ASSERT_GT(nx, 1);
  ASSERT_GT(ny, 1);
  EXPECT_LE(std::max(nx, ny), 256);
  ASSERT_EQ(slice.at("distances").size(), static_cast<std::size_t>(nx * ny));
  // The node nearest the crate's centre (6.5, 5.5, 0.3; half size 0.2) is inside it.
  const double cell = slice.at("cell_m");
  const double x0 = slice.at("min").at(0);
  const double y0 = slice.at("min").at(1);
  const int i = static_cast<int>(std::lround((6.5 - x0) / cell));
  const int j = static_cast<int>(std::lround((5.5 - y0) / cell));
  ASSERT_TRUE(i >= 0 && i < nx && j >= 0 && j < ny);
  EXPECT_LT(slice.at("distances").at(i + nx * j).get<double>(), 0.0);
  // A corner of the region is nearer the floor, 0.3 m below, than the crate.
  EXPECT_NEAR(slice.at("distances").at(0).get<double>(), 0.3, 1e-6);

  expectError(client.Get(("/v1/scenes/" + id + "/field").c_str()), 400, -100, "INVALID_REQUEST",
              "/query/z");
  expectError(client.Get(("/v1/scenes/" + id + "/field?z=high").c_str()), 400, -100,
              "INVALID_REQUEST", "/query/z");
  const auto outside = client.Get(("/v1/scenes/" + id + "/field?z=40").c_str());
  expectError(outside, 400, -100, "INVALID_REQUEST", "/query/z");
  EXPECT_NE(outside->body.find("expected a height within the field's region"), std::string::npos)
      << outside->body;
  expectError(client.Get(("/v1/scenes/" + id + "/field?z=nan").c_str()), 400, -100,
              "INVALID_REQUEST", "/query/z");
  expectError(client.Get(("/v1/scenes/" + id + "/field?z=0.3&revision=7").c_str()), 404, -104,
              "NOT_FOUND", "/query/revision");
  expectError(client.Get("/v1/scenes/s_unknown/field?z=0.3"), 404, -104, "NOT_FOUND");
}

TEST(Viewer, APlansSceneAndClearanceOverTime) {
  ServerProcess server({});
  auto client = server.client();
  const std::string scene = createScene(client).at("id");
  const json plan = planTurn(client, scene, 0.4);
  const std::string id = plan.at("id");
  EXPECT_EQ(plan.at("robot"), "bar_lab");

  const json drawn = getJson(client, "/v1/plans/" + id + "/scene");
  EXPECT_EQ(drawn.at("robot"), "bar_lab");
  EXPECT_EQ(drawn.at("scene"), json({{"id", scene}, {"revision", 1}}));
  ASSERT_EQ(drawn.at("objects").size(), 1u);
  const json& crate = drawn.at("objects").at(0);
  EXPECT_EQ(crate.at("id"), "crate");
  EXPECT_EQ(crate.at("faces").size(), 12u);
  for (const json& v : crate.at("vertices")) {  // world frame: around (6.5, 5.5, 0.3)
    EXPECT_NEAR(std::abs(v.at(0).get<double>() - 6.5), 0.2, 1e-9);
    EXPECT_NEAR(std::abs(v.at(2).get<double>() - 0.3), 0.2, 1e-9);
  }
  EXPECT_TRUE(drawn.at("carried").empty());

  const double duration = plan.at("duration_s");
  const int count = 9;
  std::string times;
  for (int k = 0; k < count; ++k) {
    if (k > 0) times += ',';
    times += json(duration * k / (count - 1)).dump();
  }
  const json clearance = getJson(client, "/v1/plans/" + id + "/clearance?t=" + times);
  EXPECT_FALSE(clearance.contains("cable"));  // per entry now
  const json& entries = clearance.at("clearance");
  ASSERT_EQ(entries.size(), static_cast<std::size_t>(count));
  const json& certified = plan.at("mesh_clearance_m");
  const double tolerance = plan.at("mesh_clearance_tolerance_m");
  double lowest_self = 1.0;  // self or arm
  for (const json& entry : entries) {
    for (const char* category : {"obstacle", "self", "arm"}) {
      const json& pair = entry.at(category);
      const double d = pair.at("distance_m");
      EXPECT_GT(d, 0.0) << entry.dump();
      EXPECT_LE(d, clearance.at("report_limit_m").get<double>()) << entry.dump();
      // The certificate's minimum is at most its tolerance above every configuration's value.
      EXPECT_GE(d, certified.at(category).get<double>() - tolerance) << category << entry.dump();
      if (d < 0.5) {
        // The witness points are that far apart.
        double squared = 0.0;
        for (int c = 0; c < 3; ++c) {
          const double delta =
              pair.at("p_link").at(c).get<double>() - pair.at("p_other").at(c).get<double>();
          squared += delta * delta;
        }
        EXPECT_NEAR(std::sqrt(squared), d, 1e-6) << entry.dump();
        EXPECT_FALSE(pair.at("link").get<std::string>().empty());
      }
    }
    // The cables (bar_lab's learned forearm hoses and its tool loops): the closest pair as the
    // other categories, the cable named in `link`.
    const json& cable = entry.at("cable");
    ASSERT_TRUE(cable.is_object()) << entry.dump();
    const double d_cable = cable.at("distance_m");
    EXPECT_GT(d_cable, 0.0) << entry.dump();
    EXPECT_LE(d_cable, clearance.at("report_limit_m").get<double>()) << entry.dump();
    if (d_cable < 0.5) {
      const std::string name = cable.at("link");
      EXPECT_TRUE(name == "robot1_cable" || name == "robot2_cable" || name == "robot1_tool_loop" ||
                  name == "robot2_tool_loop")
          << entry.dump();
      EXPECT_FALSE(cable.at("other").get<std::string>().empty());
      EXPECT_TRUE(cable.at("p_link").is_array()) << entry.dump();
    }
    lowest_self = std::min({lowest_self, entry.at("self").at("distance_m").get<double>(),
                            entry.at("arm").at("distance_m").get<double>()});
  }
  EXPECT_LT(lowest_self, 0.5);  // links of one arm are close: a pair is named
  // The plan answer reports the certificate's cable clearance with the other categories.
  EXPECT_TRUE(certified.at("cable").is_number()) << certified.dump();
  EXPECT_TRUE(plan.at("closest").at("cable").contains("branch")) << plan.at("closest").dump();

  expectError(client.Get(("/v1/plans/" + id + "/clearance").c_str()), 400, -100, "INVALID_REQUEST",
              "/query/t");
  expectError(client.Get(("/v1/plans/" + id + "/clearance?t=-1").c_str()), 400, -100,
              "INVALID_REQUEST", "/query/t");
  std::string too_many = "0";
  for (int k = 0; k < 200; ++k) too_many += ",0";
  const auto refused = client.Get(("/v1/plans/" + id + "/clearance?t=" + too_many).c_str());
  expectError(refused, 400, -100, "INVALID_REQUEST", "/query/t");
  EXPECT_NE(refused->body.find("at most 200 times"), std::string::npos) << refused->body;
  expectError(client.Get("/v1/plans/p_unknown/clearance?t=0"), 404, -104, "NOT_FOUND");
  expectError(client.Get("/v1/plans/p_unknown/scene"), 404, -104, "NOT_FOUND");
}

}  // namespace
