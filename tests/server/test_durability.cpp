// kill -9 at awkward moments, then a restart on the same data (a data directory; and, for the
// cases run on both engines, its PostgreSQL database): every acknowledged scene and plan is there,
// nothing half-made, and interrupted jobs are failed rather than left running.

#include "scene_fixtures.hpp"
#include "support/command.hpp"

#include <atomic>
#include <filesystem>
#include <mutex>
#include <random>
#include <set>

namespace {

using namespace cast_test;

// The robot's fitted geometry is kept in the data directory: the first scene of a fresh server
// reports the fit apart from its field, the next one loads nothing, and a restarted server reads
// the cache instead of fitting again (the cache file is not rewritten).
TEST(Durability, TheRobotFitIsReportedApartAndSurvivesARestart) {
  DataDir dir;
  const std::filesystem::path cache =
      std::filesystem::path(dir.path()) / "cache" / "robot-geometry";
  std::filesystem::file_time_type written;
  {
    ServerProcess server(dir.args());
    auto client = server.client();
    const json first = createScene(client);
    EXPECT_GT(first.at("robot_load_ms").get<double>(), 0.0);
    EXPECT_GE(first.at("field").at("build_ms").get<double>(), 0.0);
    EXPECT_EQ(createScene(client).at("robot_load_ms").get<double>(), 0.0);
    std::vector<std::filesystem::path> files;
    for (const auto& entry : std::filesystem::directory_iterator(cache))
      files.push_back(entry.path());
    ASSERT_EQ(files.size(), 1u);
    EXPECT_EQ(files[0].extension(), ".txt");
    written = std::filesystem::last_write_time(files[0]);
  }
  ServerProcess server(dir.args());
  auto client = server.client();
  EXPECT_GT(createScene(client).at("robot_load_ms").get<double>(), 0.0);  // read, not fitted
  std::size_t count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(cache)) {
    ++count;
    EXPECT_EQ(std::filesystem::last_write_time(entry.path()), written) << "refitted";
  }
  EXPECT_EQ(count, 1u);
}

class DurabilityOn : public OnEngine {};
INSTANTIATE_TEST_SUITE_P(Engines, DurabilityOn, ::testing::Values("sqlite", "postgresql"),
                         engineName);

TEST_P(DurabilityOn, KillDuringAPlanKeepsAcknowledgedWork) {
  ServerData& dir = data();
  std::string scene, done_plan, running_plan, running_job;
  json done_trajectory;
  {
    ServerProcess server(dir.args());
    auto client = server.client();
    scene = createScene(client).at("id");
    const auto added = postJson(client, "/v1/scenes/" + scene + "/objects",
                                {{"objects", json::array({box("post", 6.0, 5.0, 0.5, 0.2)})}});
    ASSERT_TRUE(added);
    ASSERT_EQ(added->status, 200);
    const auto res = postJson(client, "/v1/plans", planBody(scene, turnGoal(0.3)));
    ASSERT_TRUE(res);
    ASSERT_EQ(res->status, 200) << res->body;
    const json plan = json::parse(res->body);
    done_plan = plan.at("id");
    done_trajectory = plan.at("trajectory");
    const json accepted = json::parse(
        postJson(client, "/v1/plans", planBody(scene, swappedBridgesGoal(), true, 60))->body);
    running_plan = accepted.at("plan");
    running_job = accepted.at("job");
    waitForJob(client, running_job, [](const json& job) { return job.at("state") == "running"; });
    server.kill9();
  }
  ServerProcess restarted(dir.args());
  auto client = restarted.client();
  const json stored_scene = getJson(client, "/v1/scenes/" + scene);
  EXPECT_EQ(stored_scene.at("revision"), 2);
  EXPECT_EQ(stored_scene.at("objects").size(), 2u);
  EXPECT_EQ(getJson(client, "/v1/scenes/" + scene + "?revision=1").at("objects").size(), 1u);

  const json plan = getJson(client, "/v1/plans/" + done_plan);
  EXPECT_EQ(plan.at("status"), "succeeded");
  EXPECT_EQ(plan.at("trajectory"), done_trajectory);
  EXPECT_EQ(getJson(client, "/v1/plans/" + done_plan + "/trajectory"), done_trajectory);

  if (GetParam() == "sqlite") {
    // Alone on its data, the restarted server fails what the dead one left.
    const json interrupted = getJson(client, "/v1/plans/" + running_plan);
    EXPECT_EQ(interrupted.at("status"), "failed");
    EXPECT_FALSE(interrupted.contains("trajectory"));
    const json job = getJson(client, "/v1/jobs/" + running_job);
    EXPECT_EQ(job.at("state"), "failed");
    EXPECT_NE(job.at("error").at("message").get<std::string>().find("stopped"), std::string::npos);
  } else {
    // On a shared store the dead server's job is claimed once its lease expires (2 s here) and
    // runs again; cancelled, it ends so, once.
    waitForJob(client, running_job, [&](const json&) {
      return dir.cluster()->psql("SELECT attempts FROM jobs WHERE id = '" + running_job + "'") ==
             "2\n";
    });
    waitForJob(client, running_job, [](const json& job) { return job.at("state") == "running"; });
    const auto cancelled = client.Delete(("/v1/jobs/" + running_job).c_str());
    ASSERT_TRUE(cancelled);
    EXPECT_EQ(cancelled->status, 200) << cancelled->body;
    EXPECT_EQ(waitUntilFinished(client, running_job).at("state"), "cancelled");
    EXPECT_EQ(getJson(client, "/v1/plans/" + running_plan).at("status"), "cancelled");
    EXPECT_EQ(dir.cluster()->psql("SELECT finishes FROM jobs WHERE id = '" + running_job + "'"),
              "1\n");
  }

  // The restarted server plans in the stored scene, whose field comes from the disk cache.
  const auto res = postJson(client, "/v1/plans", planBody(scene, turnGoal(-0.3)));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(createScene(client).at("field").at("cached"), true);
}

TEST(Durability, ARevisionKeepsItsFieldGridAcrossARestart) {
  // The first revision's automatic region is the scene's for life: a later revision with an
  // object beyond it is rebuilt after a restart on the same grid, not on a grid of its own.
  DataDir dir;
  std::string scene;
  json before;
  {
    ServerProcess server(dir.args());
    auto client = server.client();
    scene = createScene(client).at("id");
    const auto added = postJson(client, "/v1/scenes/" + scene + "/objects",
                                {{"objects", json::array({box("far", 9.0, 2.0, 0.5, 0.3)})}});
    ASSERT_TRUE(added);
    ASSERT_EQ(added->status, 200) << added->body;
    EXPECT_EQ(json::parse(added->body).at("warnings").size(), 1u);  // beyond the region
    before = getJson(client, "/v1/scenes/" + scene + "?revision=2").at("field");
  }
  ServerProcess restarted(dir.args());
  auto client = restarted.client();
  const json after = getJson(client, "/v1/scenes/" + scene + "?revision=2").at("field");
  EXPECT_EQ(after.at("dims"), before.at("dims"));
  EXPECT_EQ(after.at("min"), before.at("min"));
  EXPECT_EQ(after.at("max"), before.at("max"));
}

json threeBoxes(int i) {
  return {{"robot", "bar_lab"},
          {"objects", json::array({box("a", 6.0 + 0.01 * i, 5.0, 0.3, 0.3),
                                   box("b", 6.5, 5.5, 0.3, 0.3), box("c", 7.0, 5.0, 0.3, 0.3)})}};
}

TEST_P(DurabilityOn, KillDuringSceneUploadsLeavesNothingPartial) {
  ServerData& dir = data();
  std::set<std::string> acknowledged;
  {
    ServerProcess server(dir.args());
    {
      // The first scene fits the robot's spheres (seconds); the uploads below are quick.
      auto client = server.client();
      acknowledged.insert(createScene(client, threeBoxes(-1)).at("id").get<std::string>());
    }
    std::mutex mutex;
    std::atomic<bool> stop{false};
    // Uploads of three-object scenes, one after another, while the server is killed.
    std::thread uploader([&] {
      auto client = server.client();
      for (int i = 0; !stop; ++i) {
        const auto res = postJson(client, "/v1/scenes", threeBoxes(i));
        if (!res) break;
        if (res->status == 201) {
          const std::lock_guard lock(mutex);
          acknowledged.insert(json::parse(res->body).at("id").get<std::string>());
        }
      }
    });
    // And one upload whose body never finishes arriving.
    const std::string partial =
        "POST /v1/scenes HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
        "Content-Length: 100000\r\n\r\n{\"robot\": \"bar_lab\", \"objects\": [";
    std::thread stalled([&] { rawExchange(server.port(), partial); });
    std::mt19937 random(std::random_device{}());
    std::this_thread::sleep_for(
        std::chrono::milliseconds(500 + std::uniform_int_distribution<int>(0, 1000)(random)));
    server.kill9();
    stop = true;
    uploader.join();
    stalled.join();
  }
  ASSERT_FALSE(acknowledged.empty());
  ServerProcess restarted(dir.args());
  auto client = restarted.client();
  std::set<std::string> listed;
  const json scenes = getJson(client, "/v1/scenes");  // (a temporary would dangle in the loop)
  for (const json& s : scenes.at("scenes")) {
    listed.insert(s.at("id").get<std::string>());
  }
  for (const std::string& id : acknowledged) {
    EXPECT_EQ(listed.count(id), 1u)
        << id << " of " << acknowledged.size() << " acknowledged, " << listed.size() << " listed";
  }
  // At most the one in flight committed without its answer arriving.
  EXPECT_LE(listed.size(), acknowledged.size() + 1);
  EXPECT_GT(acknowledged.size(), 1u);
  for (const std::string& id : listed) {
    const json scene = getJson(client, "/v1/scenes/" + id);
    EXPECT_EQ(scene.at("revision"), 1) << id;
    EXPECT_EQ(scene.at("objects").size(), 3u) << id;
  }
}

}  // namespace

namespace {

using namespace cast_test;

TEST(Durability, SigtermCancelsRunningPlansAndExits) {
  DataDir dir;
  std::string plan, job;
  {
    ServerProcess server(dir.args());
    auto client = server.client();
    const std::string scene = createScene(client).at("id");
    const json accepted = json::parse(
        postJson(client, "/v1/plans", planBody(scene, swappedBridgesGoal(), true, 60))->body);
    plan = accepted.at("plan");
    job = accepted.at("job");
    waitForJob(client, job, [](const json& j) { return j.at("state") == "running"; });
    const auto start = std::chrono::steady_clock::now();
    EXPECT_EQ(server.stop(), 0);
    // Well before the plan's 60 s limit (and its 5 s RRT limit).
    EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(4));
  }
  ServerProcess restarted(dir.args());
  auto client = restarted.client();
  EXPECT_EQ(getJson(client, "/v1/jobs/" + job).at("state"), "cancelled");
  EXPECT_EQ(getJson(client, "/v1/plans/" + plan).at("status"), "cancelled");
}

}  // namespace

namespace {

using namespace cast_test;

TEST(Durability, ASecondServerOnTheSameDataIsRefused) {
  DataDir dir;
  ServerProcess first(dir.args());
  const cast::testing::CommandRun second = cast::testing::runCommand(
      std::string(CAST_SERVER) + " --port 0 --data-dir " + dir.args().at(1));
  EXPECT_EQ(second.status, 1);
  EXPECT_NE(second.err.find("in use by another cast-server"), std::string::npos) << second.err;
  expectHealthy(first);
}

}  // namespace
