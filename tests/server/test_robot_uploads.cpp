// POST /v1/robots on the real cast-server over loopback, with a small cell of its own (a
// two-joint arm: a mesh link given as a COMPAS mesh, a box link, an SRDF group and a JSON <cast>
// block): the upload, its fit job and report, every typed refusal naming its field, deletion,
// and the robot kept across a restart and planned for.

#include "cast/common/content_hash.hpp"
#include "server_process.hpp"

namespace {

using namespace cast_test;

// A 0.1 m cube as a COMPAS mesh (bare data, its own frame).
json cubeMesh() {
  json vertex = json::object();
  int k = 0;
  for (double z : {-0.05, 0.05})
    for (double y : {-0.05, 0.05})
      for (double x : {-0.05, 0.05}) vertex[std::to_string(k++)] = {{"x", x}, {"y", y}, {"z", z}};
  const int faces[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                            {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  json face = json::object();
  for (int f = 0; f < 12; ++f) face[std::to_string(f)] = {faces[f][0], faces[f][1], faces[f][2]};
  return {{"vertex", vertex}, {"face", face}};
}

const char* kUrdf = R"(<robot name="two_link">
  <link name="base"/>
  <link name="upper">
    <visual><geometry><mesh filename="meshes/upper_visual.dae"/></geometry></visual>
    <collision><origin xyz="0 0 0.3"/><geometry><mesh filename="meshes/upper.obj" scale="1 1 6"/></geometry></collision>
  </link>
  <link name="fore">
    <collision><origin xyz="0 0 0.25"/><geometry><box size="0.08 0.08 0.5"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1.5" effort="1"/></joint>
  <joint name="j2" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0 0 0.6"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="1.5" effort="1"/></joint>
</robot>)";

const char* kSrdf = R"(<robot name="two_link">
  <group name="arm"><chain base_link="base" tip_link="fore"/></group>
  <group_state name="home" group="arm"><joint name="j1" value="0"/><joint name="j2" value="0.5"/></group_state>
  <disable_collisions link1="upper" link2="fore" reason="Adjacent"/>
</robot>)";

json uploadBody(const std::string& id) {
  return {{"id", id},
          {"urdf", kUrdf},
          {"srdf", kSrdf},
          {"meshes", {{"meshes/upper.obj", cubeMesh()}}},
          {"cast",
           {{"tools",
             {{{"name", "pointer"},
               {"group", "arm"},
               {"link", "fore"},
               {"tcp", {{"xyz", {0.0, 0.0, 0.5}}}}}}},
            {"accelerations", {{"j1", 2.0}}}}}};
}

httplib::Result post(httplib::Client& client, const std::string& path, const json& body) {
  return client.Post(path.c_str(), body.dump(), "application/json");
}

// Waits for a job to finish and returns it.
json finishedJob(httplib::Client& client, const std::string& id) {
  for (int i = 0; i < 600; ++i) {
    const json job = getJson(client, "/v1/jobs/" + id);
    const std::string state = job.at("state");
    if (state != "queued" && state != "running") return job;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  throw std::runtime_error("job " + id + " did not finish");
}

json uploaded(httplib::Client& client, const std::string& id) {
  const auto res = post(client, "/v1/robots", uploadBody(id));
  if (!res || res->status != 202) throw std::runtime_error(res ? res->body : "no answer");
  const json answer = json::parse(res->body);
  const json job = finishedJob(client, answer.at("job"));
  if (job.at("state") != "succeeded") throw std::runtime_error(job.dump());
  return answer;
}

class RobotUploads : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server_ = std::make_unique<ServerProcess>(std::vector<std::string>{});
  }
  static void TearDownTestSuite() { server_.reset(); }
  static std::unique_ptr<ServerProcess> server_;
};
std::unique_ptr<ServerProcess> RobotUploads::server_;

TEST_F(RobotUploads, ACellIsStoredFittedByItsJobAndServedLikeTheBuiltInOnes) {
  auto client = server_->client();
  const auto res = post(client, "/v1/robots", uploadBody("two_link"));
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  const json answer = json::parse(res->body);
  EXPECT_EQ(answer.at("robot").at("id"), "two_link");
  EXPECT_EQ(answer.at("robot").at("dof"), 2);
  EXPECT_EQ(answer.at("robot").at("groups").at("arm"), json({"j1", "j2"}));
  // The visual mesh it did not bring is a warning naming the link and the file.
  ASSERT_EQ(answer.at("robot").at("warnings").size(), 1u);
  const std::string warning = answer.at("robot").at("warnings").at(0);
  EXPECT_NE(warning.find("link 'upper'"), std::string::npos) << warning;
  EXPECT_NE(warning.find("meshes/upper_visual.dae"), std::string::npos) << warning;

  const json job = finishedJob(client, answer.at("job"));
  EXPECT_EQ(job.at("kind"), "robot");
  EXPECT_EQ(job.at("robot"), "two_link");
  EXPECT_EQ(job.at("state"), "succeeded");
  EXPECT_EQ(job.at("progress").at("fraction"), 1.0);

  const json robot = getJson(client, "/v1/robots/two_link");
  EXPECT_EQ(robot.at("state"), "ready");
  EXPECT_EQ(robot.at("id"), "two_link");
  EXPECT_EQ(robot.at("job"), answer.at("job"));
  const json& fit = robot.at("fit");
  EXPECT_EQ(fit.at("spheres").at("total").at("links_outside_bound"), 0);
  EXPECT_EQ(fit.at("spheres").at("total").at("coverage"), 1.0);
  EXPECT_TRUE(fit.at("spheres").at("links").contains("upper"));
  EXPECT_TRUE(fit.at("spheres").at("links").contains("fore"));
  EXPECT_GT(robot.at("spheres").at("count").get<int>(), 1);
  // The cast block's tool with its TCP, the SRDF's state, the acceleration.
  EXPECT_EQ(robot.at("tools").at("arm").at("name"), "pointer");
  EXPECT_EQ(robot.at("tools").at("arm").at("tcp").at("point"), json({0.0, 0.0, 0.5}));
  EXPECT_EQ(robot.at("group_states").at("arm").at("home").at("j2"), 0.5);
  EXPECT_EQ(robot.at("joints").at(0).at("acceleration"), 2.0);

  // The scaled mesh (a 0.1 m cube stretched to 0.6 m) is the link's collision mesh.
  const json meshes = getJson(client, "/v1/robots/two_link/meshes?links=upper");
  double top = -1.0;
  for (const json& v : meshes.at("links").at("upper").at("vertices")) {
    top = std::max(top, v.at(2).get<double>());
  }
  EXPECT_NEAR(top, 0.6, 1e-6);  // mesh files are read in single precision
  // Without visual meshes, the visual geometry drawn is the collision geometry.
  EXPECT_EQ(getJson(client, "/v1/robots/two_link/meshes?links=upper&geometry=visual").at("links"),
            meshes.at("links"));
  expectError(client.Get("/v1/robots/two_link/meshes?geometry=wire"), 400, -100, "INVALID_REQUEST",
              "/query/geometry");

  const json listing = getJson(client, "/v1/robots");
  bool listed = false;
  for (const json& r : listing.at("robots")) {
    if (r.at("id") == "two_link") listed = r.at("state") == "ready";
  }
  EXPECT_TRUE(listed) << listing.dump();
}

TEST_F(RobotUploads, EveryBrokenPartIsRefusedNamingItsFieldAndNothingIsStored) {
  auto client = server_->client();
  auto refused = [&](const json& body, const std::string& path, const std::string& words,
                     int code = -100, const std::string& name = "INVALID_REQUEST") {
    SCOPED_TRACE(path + ": " + words);
    const auto res = post(client, "/v1/robots", body);
    expectError(res, 400, code, name, path);
    if (res) {
      const std::string message = json::parse(res->body).at("error").at("message");
      EXPECT_NE(message.find(words), std::string::npos) << message;
    }
  };
  json body = uploadBody("broken");
  body.erase("urdf");
  refused(body, "/urdf", "missing");
  body = uploadBody("broken");
  body["urdf"] = "<robot name='x'><link name='a'>";
  refused(body, "/urdf", "malformed XML");
  body = uploadBody("broken");
  body["meshes"] = json::object();
  refused(body, "/meshes", "link 'upper': mesh 'meshes/upper.obj' is not among the meshes given");
  body = uploadBody("broken");
  body["meshes"]["meshes/upper.obj"] = {{"vertex", {{"0", {{"x", 0.0}, {"y", 0.0}, {"z", 0.0}}}}},
                                        {"face", {{"0", {0, 1, 2}}}}};
  refused(body, "/meshes/meshes~1upper.obj/face/0/1", "vertex 1", -101, "INVALID_MESH");
  body = uploadBody("broken");
  body["srdf"] = R"(<robot name="two_link"><group name="arm"><joint name="j9"/></group></robot>)";
  refused(body, "/srdf", "SRDF group 'arm'");
  body = uploadBody("broken");
  body["cast"]["tools"][0]["group"] = "legs";
  refused(body, "/cast", "cast block tool 'pointer': group 'legs' is not defined");
  body = uploadBody("broken");
  body["cast"]["tools"][0]["tcp"]["xyz"] = {0.0, 0.0};
  refused(body, "/cast/tools/0/tcp/xyz", "3 finite numbers");
  body = uploadBody("broken");
  body["cast"]["accelerations"]["j1"] = "fast";
  refused(body, "/cast/accelerations/j1", "finite number");
  body = uploadBody("broken");
  body["colour"] = "red";
  refused(body, "/colour", "unknown field");
  body = uploadBody("has space");
  refused(body, "/id", "letters, digits");
  expectError(client.Get("/v1/robots/broken"), 404, -104, "NOT_FOUND");

  // A taken id, a built-in cell's included, is a conflict.
  uploaded(client, "taken");
  expectError(post(client, "/v1/robots", uploadBody("taken")), 409, -100, "INVALID_REQUEST", "/id");
  expectError(post(client, "/v1/robots", uploadBody("bar_lab")), 409, -100, "INVALID_REQUEST",
              "/id");
  expectHealthy(*server_);
}

// A fit that fails (a link far too large for its spheres' grid) fails its job with the reason,
// naming the link; the robot is "failed" with that error and the server keeps serving.
TEST_F(RobotUploads, AFailedFitNamesTheLinkAndLeavesTheRobotFailed) {
  auto client = server_->client();
  json body = uploadBody("too_large");
  json mesh = cubeMesh();
  for (auto& [key, v] : mesh.at("vertex").items()) {
    v["x"] = v["x"].get<double>() * 9000.0;  // a 900 m slab
    v["y"] = v["y"].get<double>() * 9000.0;
  }
  body["meshes"]["meshes/upper.obj"] = mesh;
  const auto res = post(client, "/v1/robots", body);
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  const json job = finishedJob(client, json::parse(res->body).at("job"));
  EXPECT_EQ(job.at("state"), "failed");
  EXPECT_EQ(job.at("error").at("name"), "INVALID_MESH");
  const std::string message = job.at("error").at("message");
  EXPECT_NE(message.find("mesh 'upper'"), std::string::npos) << message;
  EXPECT_NE(message.find("cannot be fitted with spheres"), std::string::npos) << message;
  const json robot = getJson(client, "/v1/robots/too_large");
  EXPECT_EQ(robot.at("state"), "failed");
  EXPECT_EQ(robot.at("error"), job.at("error"));
  EXPECT_FALSE(robot.contains("fit"));
  expectHealthy(*server_);
}

// A mesh value sent before can be sent again by its digest (the SHA-256 of its JSON as the server
// writes it): POST /v1/meshes/known says which the server has; an unknown digest is refused.
TEST_F(RobotUploads, MeshesSentBeforeGoByTheirDigests) {
  auto client = server_->client();
  uploaded(client, "first_of_two");
  const std::string digest = cast::common::sha256Hex(cubeMesh().dump());
  const std::string stranger(64, 'a');
  const auto known = post(client, "/v1/meshes/known", {{"sha256", {digest, stranger}}});
  ASSERT_TRUE(known);
  ASSERT_EQ(known->status, 200) << known->body;
  EXPECT_EQ(json::parse(known->body).at("known"), json({digest}));
  json body = uploadBody("second_of_two");
  body["meshes"]["meshes/upper.obj"] = {{"sha256", digest}};
  const auto res = post(client, "/v1/robots", body);
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  EXPECT_EQ(finishedJob(client, json::parse(res->body).at("job")).at("state"), "succeeded");
  EXPECT_EQ(getJson(client, "/v1/robots/second_of_two").at("fit").at("spheres"),
            getJson(client, "/v1/robots/first_of_two").at("fit").at("spheres"));
  body = uploadBody("third_of_two");
  body["meshes"]["meshes/upper.obj"] = {{"sha256", stranger}};
  expectError(post(client, "/v1/robots", body), 400, -100, "INVALID_REQUEST",
              "/meshes/meshes~1upper.obj");
  expectError(post(client, "/v1/meshes/known", {{"sha256", {"ABC"}}}), 400, -100, "INVALID_REQUEST",
              "/sha256/0");
  expectError(post(client, "/v1/meshes/known", {{"digests", json::array()}}), 400, -100,
              "INVALID_REQUEST", "/sha256");
}

TEST_F(RobotUploads, DeletingIsRefusedWhileAStoredSceneUsesTheRobotOrForABuiltInCell) {
  auto client = server_->client();
  uploaded(client, "short_lived");
  uploaded(client, "in_use");
  const json scene = {{"robot", "in_use"},
                      {"objects", json::array()},
                      {"field", {{"min", {-1.0, -1.0, 0.0}}, {"max", {1.0, 1.0, 1.5}}}}};
  const auto created = post(client, "/v1/scenes", scene);
  ASSERT_TRUE(created);
  ASSERT_EQ(created->status, 201) << created->body;
  const auto in_use = client.Delete("/v1/robots/in_use");
  expectError(in_use, 409, -100, "INVALID_REQUEST");
  EXPECT_NE(in_use->body.find("scene"), std::string::npos);
  expectError(client.Delete("/v1/robots/bar_lab"), 409, -100, "INVALID_REQUEST");
  const auto deleted = client.Delete("/v1/robots/short_lived");
  ASSERT_TRUE(deleted);
  EXPECT_EQ(deleted->status, 200) << deleted->body;
  expectError(client.Get("/v1/robots/short_lived"), 404, -104, "NOT_FOUND");
  expectError(client.Delete("/v1/robots/short_lived"), 404, -104, "NOT_FOUND");
}

// An uploaded cell is durable: after a restart it is there, fitted (from the cache: nothing is
// refitted), and a transit is planned and certified for it.
TEST(RobotUploadDurability, AnUploadedCellSurvivesARestartAndIsPlannedFor) {
  DataDir dir;
  json fit;
  {
    ServerProcess server(dir.args());
    auto client = server.client();
    uploaded(client, "two_link");
    fit = getJson(client, "/v1/robots/two_link").at("fit");
    EXPECT_FALSE(fit.at("from_cache").get<bool>());
  }
  ServerProcess server(dir.args());
  auto client = server.client();
  const json robot = getJson(client, "/v1/robots/two_link");
  EXPECT_EQ(robot.at("state"), "ready");
  EXPECT_EQ(robot.at("fit").at("spheres"), fit.at("spheres"));
  // A post beside the arm: midway through the straight joint motion the forearm passes through
  // it (it points along +x at j1 = 0), so the plan goes around.
  json post_mesh = {{"dtype", "compas.geometry/Box"}};
  post_mesh["data"] = {
      {"frame", {{"point", {0.35, 0.0, 0.6}}, {"xaxis", {1, 0, 0}}, {"yaxis", {0, 1, 0}}}},
      {"xsize", 0.1},
      {"ysize", 0.1},
      {"zsize", 1.2}};
  json scene = {{"robot", "two_link"}, {"objects", json::array()}};
  scene["objects"].push_back({{"id", "post"}, {"mesh", post_mesh}});
  const auto created = post(client, "/v1/scenes", scene);
  ASSERT_TRUE(created);
  ASSERT_EQ(created->status, 201) << created->body;
  const json plan_body = {{"scene", json::parse(created->body).at("id")},
                          {"start", {{"joint_values", {-1.0, 1.0}}}},
                          {"goal", {{"arm", {{"configuration", {{"joint_values", {1.0, 1.0}}}}}}}}};
  const auto planned = post(client, "/v1/plans", plan_body);
  ASSERT_TRUE(planned);
  ASSERT_EQ(planned->status, 200) << planned->body;
  const json plan = json::parse(planned->body);
  EXPECT_EQ(plan.at("status"), "succeeded");
  EXPECT_GT(plan.at("mesh_clearance_m").at("obstacle").get<double>(), 0.0);
  EXPECT_GT(plan.at("certified_configurations").get<int>(), 0);
}

// kill -9 right after the upload was acknowledged, its fit perhaps still running: after a restart
// the robot is there and fitted (a fit the kill interrupted is queued again), as it was sent.
TEST(RobotUploadDurability, AnAcknowledgedUploadSurvivesKillNine) {
  DataDir dir;
  std::string job;
  {
    ServerProcess server(dir.args());
    auto client = server.client();
    const auto res = post(client, "/v1/robots", uploadBody("killed"));
    ASSERT_TRUE(res);
    ASSERT_EQ(res->status, 202) << res->body;
    job = json::parse(res->body).at("job");
    server.kill9();
  }
  ServerProcess server(dir.args());
  auto client = server.client();
  json robot = getJson(client, "/v1/robots/killed");
  if (robot.at("state") == "fitting") {  // interrupted: fitted again by a new job
    EXPECT_NE(robot.at("job"), job);
    EXPECT_EQ(finishedJob(client, robot.at("job")).at("state"), "succeeded");
    robot = getJson(client, "/v1/robots/killed");
  }
  EXPECT_EQ(robot.at("state"), "ready");
  EXPECT_EQ(robot.at("dof"), 2);
  EXPECT_EQ(robot.at("tools").at("arm").at("name"), "pointer");
  EXPECT_EQ(robot.at("fit").at("spheres").at("total").at("links_outside_bound"), 0);
}

}  // namespace
