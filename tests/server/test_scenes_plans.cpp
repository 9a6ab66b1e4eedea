// Scenes, plans, trajectories, jobs, events, cancel and assemblies over HTTP, on the real server
// with a fresh data directory per test.

#include "scene_fixtures.hpp"

#include <atomic>
#include <filesystem>
#include <fstream>
#include <set>

namespace {

using namespace cast_test;

std::vector<std::pair<std::string, json>> parseEvents(const std::string& stream) {
  std::vector<std::pair<std::string, json>> events;
  std::istringstream in(stream);
  std::string line, event;
  while (std::getline(in, line)) {
    if (line.rfind("event: ", 0) == 0) event = line.substr(7);
    if (line.rfind("data: ", 0) == 0) events.emplace_back(event, json::parse(line.substr(6)));
  }
  return events;
}

TEST(Scenes, RevisionsAddAndRemoveObjects) {
  ServerProcess server({});
  auto client = server.client();
  const json created = createScene(client);
  const std::string id = created.at("id");
  EXPECT_EQ(id.rfind("s_", 0), 0u);
  EXPECT_EQ(created.at("revision"), 1);
  EXPECT_EQ(created.at("robot"), "bar_lab");
  ASSERT_EQ(created.at("objects").size(), 1u);
  EXPECT_EQ(created.at("objects").at(0).at("id"), "crate");
  EXPECT_EQ(created.at("objects").at(0).at("triangles"), 12);
  EXPECT_EQ(created.at("field").at("dims").size(), 3u);
  EXPECT_GT(created.at("field").at("dims").at(0).get<int>(), 0);
  EXPECT_EQ(created.at("field").at("cached"), false);
  // The same content again: a new scene, its field from the disk cache.
  const json again = createScene(client);
  EXPECT_NE(again.at("id"), id);
  EXPECT_EQ(again.at("field").at("cached"), true);

  const auto added = postJson(client, "/v1/scenes/" + id + "/objects",
                              {{"objects", json::array({box("post", 6.0, 5.0, 0.5, 0.2)})}});
  ASSERT_TRUE(added);
  ASSERT_EQ(added->status, 200) << added->body;
  const json revision2 = json::parse(added->body);
  EXPECT_EQ(revision2.at("revision"), 2);
  EXPECT_EQ(revision2.at("objects").size(), 2u);
  EXPECT_GE(revision2.at("field").at("update_ms").get<double>(), 0.0);

  const json latest = getJson(client, "/v1/scenes/" + id);
  EXPECT_EQ(latest.at("revision"), 2);
  EXPECT_EQ(latest.at("latest_revision"), 2);
  EXPECT_EQ(latest.at("objects").size(), 2u);
  const json first = getJson(client, "/v1/scenes/" + id + "?revision=1");
  EXPECT_EQ(first.at("revision"), 1);
  EXPECT_EQ(first.at("latest_revision"), 2);
  ASSERT_EQ(first.at("objects").size(), 1u);
  EXPECT_EQ(first.at("objects").at(0).at("frame").at("point"), json({0.0, 0.0, 0.0}));

  const auto removed = client.Delete(("/v1/scenes/" + id + "/objects/crate").c_str());
  ASSERT_TRUE(removed);
  ASSERT_EQ(removed->status, 200) << removed->body;
  const json revision3 = json::parse(removed->body);
  EXPECT_EQ(revision3.at("revision"), 3);
  ASSERT_EQ(revision3.at("objects").size(), 1u);
  EXPECT_EQ(revision3.at("objects").at(0).at("id"), "post");

  const json listing = getJson(client, "/v1/scenes");
  bool listed = false;
  for (const json& s : listing.at("scenes")) {
    if (s.at("id") == id) {
      listed = true;
      EXPECT_EQ(s.at("revision"), 3);
    }
  }
  EXPECT_TRUE(listed) << listing.dump();

  expectError(postJson(client, "/v1/scenes/" + id + "/objects",
                       {{"objects", json::array({box("post", 1, 1, 1, 0.1)})}}),
              409, -19, "INVALID_OBJECT_NAME", "/objects/0/id");
  expectError(client.Delete(("/v1/scenes/" + id + "/objects/crate").c_str()), 404, -104,
              "NOT_FOUND");
  expectError(client.Get("/v1/scenes/s_nosuchscene"), 404, -104, "NOT_FOUND");
  expectError(client.Get(("/v1/scenes/" + id + "?revision=9").c_str()), 404, -104, "NOT_FOUND",
              "/query/revision");
  expectError(client.Get(("/v1/scenes/" + id + "?revision=x").c_str()), 400, -100,
              "INVALID_REQUEST", "/query/revision");
  expectHealthy(server);
}

TEST(Scenes, BadInputNamesTheField) {
  ServerProcess server({});
  auto client = server.client();
  expectError(client.Post("/v1/scenes", "{\"robot\": ", "application/json"), 400, -100,
              "INVALID_REQUEST");
  expectError(
      client.Post("/v1/scenes", std::string(200, '[') + std::string(200, ']'), "application/json"),
      400, -100, "INVALID_REQUEST");
  expectError(postJson(client, "/v1/scenes", {{"robot", "bar_lab"}}), 400, -100, "INVALID_REQUEST",
              "/objects");
  expectError(
      postJson(client, "/v1/scenes", {{"robot", "no_such_robot"}, {"objects", json::array()}}), 404,
      -104, "NOT_FOUND", "/robot");
  json negative = smallScene();
  negative["objects"][0]["mesh"]["data"]["xsize"] = -1.0;
  const auto res = postJson(client, "/v1/scenes", negative);
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400) << res->body;
  EXPECT_EQ(
      json::parse(res->body).at("error").at("path").get<std::string>().rfind("/objects/0/mesh", 0),
      0u)
      << res->body;
  json truncated = smallScene();
  truncated["objects"][0]["mesh"] = {{"format", "stl"}, {"data_base64", "c29saWQ="}};
  const auto stl = postJson(client, "/v1/scenes", truncated);
  ASSERT_TRUE(stl);
  EXPECT_EQ(stl->status, 400) << stl->body;
  EXPECT_EQ(json::parse(stl->body).at("error").at("name"), "INVALID_MESH") << stl->body;
  json nan = smallScene();
  nan["objects"][0]["mesh"] = {{"format", "stl"}, {"data_base64", base64(nanStl())}};
  const auto nan_mesh = postJson(client, "/v1/scenes", nan);
  ASSERT_TRUE(nan_mesh);
  EXPECT_EQ(nan_mesh->status, 400) << nan_mesh->body;
  EXPECT_EQ(json::parse(nan_mesh->body).at("error").at("name"), "INVALID_MESH") << nan_mesh->body;
  // A box 1e12 m long through the example's goal (it was once certified "succeeded" with the goal
  // inside it): refused by the world bound, naming the object.
  json huge = {{"robot", "bar_lab"},
               {"objects", json::array({box("beam", 5.0, 1.085, 1.095, 0.2)})},
               {"field", {{"cell_m", 0.05}, {"min", {2.7, 0.7, 0}}, {"max", {7.7, 4.4, 2.5}}}}};
  huge["objects"][0]["mesh"]["data"]["xsize"] = 1e12;
  const auto huge_box = postJson(client, "/v1/scenes", huge);
  ASSERT_TRUE(huge_box);
  EXPECT_EQ(huge_box->status, 400) << huge_box->body;
  const json huge_error = json::parse(huge_box->body).at("error");
  EXPECT_EQ(huge_error.at("name"), "INVALID_MESH") << huge_box->body;
  EXPECT_EQ(huge_error.at("path"), "/objects/0/mesh/data") << huge_box->body;
  EXPECT_NE(huge_error.at("message").get<std::string>().find("mesh 'beam'"), std::string::npos);
  // Numbers beyond double range are refused by the parser.
  expectError(
      client.Post("/v1/scenes", R"({"robot": "bar_lab", "objects": [1e999]})", "application/json"),
      400, -100, "INVALID_REQUEST");
  // Unknown fields are refused like a plan request's, and ids that cannot be path segments.
  json typo = smallScene();
  typo["feild"] = {{"cell_m", 0.05}};
  expectError(postJson(client, "/v1/scenes", typo), 400, -100, "INVALID_REQUEST", "/feild");
  json slash = smallScene();
  slash["objects"][0]["id"] = "rack/shelf";
  expectError(postJson(client, "/v1/scenes", slash), 400, -100, "INVALID_REQUEST", "/objects/0/id");
  // Nothing was stored by the refused requests.
  EXPECT_TRUE(getJson(client, "/v1/scenes").at("scenes").empty());
  expectHealthy(server);
}

TEST(Scenes, AnyAcceptedObjectIdCanBeRemoved) {
  ServerProcess server({});
  auto client = server.client();
  json scene = smallScene();
  scene["objects"][0]["id"] = "crate #1 (oak)?";
  const std::string id = createScene(client, scene).at("id");
  expectError(postJson(client, "/v1/scenes/" + id + "/objects",
                       {{"objects", json::array({box("b", 6, 6, 0.3, 0.2)})}, {"unit", "mm"}}),
              400, -100, "INVALID_REQUEST", "/unit");
  const auto removed =
      client.Delete(("/v1/scenes/" + id + "/objects/crate%20%231%20%28oak%29%3F").c_str());
  ASSERT_TRUE(removed);
  EXPECT_EQ(removed->status, 200) << removed->body;
  EXPECT_TRUE(getJson(client, "/v1/scenes/" + id).at("objects").empty());
}

TEST(Plans, SyncPlanServesEveryTrajectoryFormat) {
  ServerProcess server({});
  auto client = server.client();
  const std::string scene = createScene(client).at("id");
  const json plan = planTurn(client, scene, 0.4);
  const std::string id = plan.at("id");
  EXPECT_EQ(id.rfind("p_", 0), 0u);
  EXPECT_EQ(plan.at("status"), "succeeded");
  EXPECT_EQ(plan.at("revision"), 1);
  EXPECT_EQ(plan.at("scene"), json({{"id", scene}, {"revision", 1}}));
  EXPECT_GT(plan.at("mesh_clearance_m").at("obstacle").get<double>(), 0.0);
  const json& trajectory = plan.at("trajectory");
  EXPECT_EQ(trajectory.at("dtype"), "compas_fab.robots/JointTrajectory");
  const std::size_t points = trajectory.at("data").at("points").size();
  EXPECT_GT(points, 2u);

  // The same request, seed and scene revision: the same trajectory (a new plan).
  const auto repeated = postJson(client, "/v1/plans", planBody(scene, turnGoal(0.4)));
  ASSERT_TRUE(repeated);
  ASSERT_EQ(repeated->status, 200) << repeated->body;
  const json again = json::parse(repeated->body);
  EXPECT_NE(again.at("id"), id);
  EXPECT_EQ(again.at("trajectory").at("data").at("points"), trajectory.at("data").at("points"));

  const json stored = getJson(client, "/v1/plans/" + id);
  EXPECT_EQ(stored.at("trajectory"), trajectory);
  EXPECT_EQ(stored.at("status"), "succeeded");
  EXPECT_EQ(getJson(client, "/v1/plans/" + id + "/trajectory"), trajectory);
  EXPECT_EQ(getJson(client, "/v1/plans/" + id + "/trajectory?format=compas_fab"), trajectory);

  const json v1 = getJson(client, "/v1/plans/" + id + "/trajectory?format=compas_fab_0.28");
  EXPECT_EQ(v1.at("value").at("points").size(), points);
  EXPECT_TRUE(v1.at("value").at("attached_collision_meshes").empty());
  // The format's old name, an alias.
  EXPECT_EQ(getJson(client, "/v1/plans/" + id + "/trajectory?format=compas_fab1"), v1);

  const json rrc = getJson(client, "/v1/plans/" + id + "/trajectory?format=rrc");
  const json& instructions = rrc.at("robots").at("robot1").at("instructions");
  ASSERT_FALSE(instructions.empty());
  EXPECT_EQ(instructions.back().at("zone"), "FINE");
  EXPECT_EQ(instructions.back().at("joints").size(), 6u);
  EXPECT_EQ(instructions.back().at("ext_axes").size(), 3u);
  EXPECT_EQ(rrc.at("robots").at("robot1").at("namespace"), "rob1");

  const auto csv = client.Get(("/v1/plans/" + id + "/trajectory?format=csv").c_str());
  ASSERT_TRUE(csv);
  EXPECT_EQ(csv->status, 200);
  EXPECT_EQ(csv->get_header_value("Content-Type").rfind("text/csv", 0), 0u);
  EXPECT_EQ(csv->body.rfind("t,bridge1_joint_EA_X,", 0), 0u) << csv->body.substr(0, 80);
  EXPECT_EQ(static_cast<std::size_t>(std::count(csv->body.begin(), csv->body.end(), '\n')),
            points + 1);

  const json coarse = getJson(client, "/v1/plans/" + id + "/trajectory?rate_hz=5");
  EXPECT_LT(coarse.at("data").at("points").size(), points);
  // A page: the points from 0.5 s to 1 s at 10 Hz.
  const json page = getJson(client, "/v1/plans/" + id + "/trajectory?from_s=0.5&to_s=1&rate_hz=10");
  const json& page_points = page.at("data").at("points");
  ASSERT_EQ(page_points.size(), 6u) << page.dump();
  EXPECT_EQ(page_points.front().at("time_from_start").at("nsecs"), 500000000);
  EXPECT_EQ(page_points.back().at("time_from_start").at("secs"), 1);
  expectError(client.Get(("/v1/plans/" + id + "/trajectory?from_s=-1").c_str()), 400, -100,
              "INVALID_REQUEST", "/query/from_s");
  expectError(client.Get(("/v1/plans/" + id + "/trajectory?from_s=0.5&to_s=x").c_str()), 400, -100,
              "INVALID_REQUEST", "/query/to_s");
  expectError(client.Get(("/v1/plans/" + id + "/trajectory?format=bogus").c_str()), 400, -100,
              "INVALID_REQUEST", "/query/format");
  expectError(client.Get("/v1/plans/p_nosuchplan"), 404, -104, "NOT_FOUND");

  // Poses for drawing: at the start and the end, the trajectory's own first and last joint values.
  const json& first_point = trajectory.at("data").at("points").front();
  const json& last_point = trajectory.at("data").at("points").back();
  const double end_s = last_point.at("time_from_start").at("secs").get<double>() +
                       1e-9 * last_point.at("time_from_start").at("nsecs").get<double>();
  const json poses = getJson(client, "/v1/plans/" + id + "/poses?t=0,0.5&links=robot1_link_6");
  ASSERT_EQ(poses.at("poses").size(), 2u) << poses.dump();
  EXPECT_EQ(poses.at("poses")[0].at("joint_values"), first_point.at("joint_values"));
  EXPECT_EQ(poses.at("poses")[0].at("links").size(), 1u);
  EXPECT_TRUE(poses.at("poses")[1].at("tools").contains("timber_gripper"));
  EXPECT_TRUE(poses.at("poses")[1].at("tools").contains("nail_gun"));
  const json at_end =
      getJson(client, "/v1/plans/" + id + "/poses?t=" + std::to_string(end_s * 0.999999));
  for (std::size_t j = 0; j < 18; ++j) {
    EXPECT_NEAR(at_end.at("poses")[0].at("joint_values")[j].get<double>(),
                last_point.at("joint_values")[j].get<double>(), 1e-4);
  }
  expectError(client.Get(("/v1/plans/" + id + "/poses").c_str()), 400, -100, "INVALID_REQUEST",
              "/query/t");
  expectError(client.Get(("/v1/plans/" + id + "/poses?t=1e6").c_str()), 400, -100,
              "INVALID_REQUEST", "/query/t");
  expectError(client.Get(("/v1/plans/" + id + "/poses?t=0&links=no_link").c_str()), 400, -100,
              "INVALID_REQUEST", "/query/links");
  expectError(client.Get("/v1/plans/p_nosuchplan/poses?t=0"), 404, -104, "NOT_FOUND");

  const auto metrics = client.Get("/metrics");
  ASSERT_TRUE(metrics);
  for (const char* line : {"cast_jobs_finished_total{state=\"succeeded\"} 2\n",
                           "cast_queue_length 0\n", "cast_workers_busy 0\n"}) {
    EXPECT_NE(metrics->body.find(line), std::string::npos) << line << metrics->body;
  }
}

TEST(Plans, BadRequestsAndFailedPlans) {
  ServerProcess server({});
  auto client = server.client();
  const std::string scene = createScene(client).at("id");
  json short_start = planBody(scene, turnGoal(0.2));
  short_start["start"] = {{"joint_values", {0.0, 1.0}}};
  const auto res = postJson(client, "/v1/plans", short_start);
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400) << res->body;
  EXPECT_EQ(json::parse(res->body).at("error").at("path").get<std::string>().rfind("/start", 0), 0u)
      << res->body;
  expectError(postJson(client, "/v1/plans", planBody("s_nosuchscene", turnGoal(0.2))), 404, -104,
              "NOT_FOUND", "/scene");
  json old_revision = planBody(scene, turnGoal(0.2));
  old_revision["revision"] = 7;
  expectError(postJson(client, "/v1/plans", old_revision), 404, -104, "NOT_FOUND", "/scene");
  json attached = planBody(scene, turnGoal(0.2));
  attached["attached"] = json::array({{{"object", "ghost"}, {"link", "robot1_tool0"}}});
  const auto ghost = postJson(client, "/v1/plans", attached);
  ASSERT_TRUE(ghost);
  EXPECT_EQ(ghost->status, 400) << ghost->body;
  EXPECT_EQ(json::parse(ghost->body).at("error").at("name"), "INVALID_OBJECT_NAME");
  expectError(postJson(client, "/v1/plans", planBody(scene, turnGoal(0.2), false, -1.0)), 400, -100,
              "INVALID_REQUEST", "/options/time_limit_s");

  // Outside the joint limits: planning fails (422), and the failed plan is stored.
  const auto failed = postJson(client, "/v1/plans", planBody(scene, turnGoal(40.0)));
  ASSERT_TRUE(failed);
  ASSERT_EQ(failed->status, 422) << failed->body;
  const json body = json::parse(failed->body);
  EXPECT_EQ(body.at("status"), "failed");
  EXPECT_EQ(body.at("error").at("source"), "planner");
  const std::string id = body.at("id");
  EXPECT_EQ(getJson(client, "/v1/plans/" + id).at("status"), "failed");
  EXPECT_FALSE(getJson(client, "/v1/plans/" + id).contains("trajectory"));
  expectError(client.Get(("/v1/plans/" + id + "/trajectory").c_str()), 409, -100,
              "INVALID_REQUEST");
  expectError(client.Get(("/v1/plans/" + id + "/poses?t=0").c_str()), 409, -100, "INVALID_REQUEST");
  expectHealthy(server);
}

TEST(Jobs, AsyncPlanStreamsProgressEvents) {
  ServerProcess server({});
  auto client = server.client();
  const std::string scene = createScene(client).at("id");
  const auto res = postJson(client, "/v1/plans", planBody(scene, turnGoal(0.4), true));
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  const json accepted = json::parse(res->body);
  const std::string job = accepted.at("job");
  const std::string plan = accepted.at("plan");
  EXPECT_EQ(job.rfind("j_", 0), 0u);

  const auto stream = client.Get(("/v1/jobs/" + job + "/events").c_str());
  ASSERT_TRUE(stream);
  EXPECT_EQ(stream->status, 200);
  EXPECT_EQ(stream->get_header_value("Content-Type"), "text/event-stream");
  const auto events = parseEvents(stream->body);
  ASSERT_FALSE(events.empty()) << stream->body;
  EXPECT_EQ(events.back().first, "done");
  EXPECT_EQ(events.back().second.at("state"), "succeeded");
  EXPECT_EQ(events.back().second.at("plan"), plan);
  double fraction = 0.0;
  for (std::size_t i = 0; i + 1 < events.size(); ++i) {
    EXPECT_EQ(events[i].first, "progress");
    const double f = events[i].second.at("progress").at("fraction");
    EXPECT_GE(f, fraction);
    fraction = f;
  }
  const json finished = getJson(client, "/v1/jobs/" + job);
  EXPECT_EQ(finished.at("state"), "succeeded");
  EXPECT_EQ(finished.at("kind"), "plan");
  EXPECT_EQ(getJson(client, "/v1/plans/" + plan).at("status"), "succeeded");
  // A finished job's stream is its "done" event alone.
  const auto replay = client.Get(("/v1/jobs/" + job + "/events").c_str());
  ASSERT_TRUE(replay);
  const auto replayed = parseEvents(replay->body);
  ASSERT_EQ(replayed.size(), 1u);
  EXPECT_EQ(replayed[0].first, "done");
  expectError(client.Get("/v1/jobs/j_nosuchjob"), 404, -104, "NOT_FOUND");
  expectError(client.Get("/v1/jobs/j_nosuchjob/events"), 404, -104, "NOT_FOUND");
}

TEST(Jobs, CancelStopsRunningAndQueuedPlans) {
  ServerProcess server({"--workers", "1"});
  auto client = server.client();
  const std::string scene = createScene(client).at("id");
  const json running = json::parse(
      postJson(client, "/v1/plans", planBody(scene, swappedBridgesGoal(), true, 60))->body);
  const json queued =
      json::parse(postJson(client, "/v1/plans", planBody(scene, turnGoal(0.3), true))->body);
  waitForJob(client, running.at("job"),
             [](const json& job) { return job.at("state") == "running"; });
  EXPECT_EQ(getJson(client, "/v1/jobs/" + queued.at("job").get<std::string>()).at("state"),
            "queued");

  // Queued: cancelled at once.
  const auto cancel_queued =
      client.Delete(("/v1/jobs/" + queued.at("job").get<std::string>()).c_str());
  ASSERT_TRUE(cancel_queued);
  ASSERT_EQ(cancel_queued->status, 200) << cancel_queued->body;
  EXPECT_EQ(json::parse(cancel_queued->body).at("state"), "cancelled");
  EXPECT_EQ(getJson(client, "/v1/plans/" + queued.at("plan").get<std::string>()).at("status"),
            "cancelled");

  // Running: stops at the planner's next check.
  const auto started = std::chrono::steady_clock::now();
  const auto cancel_running =
      client.Delete(("/v1/jobs/" + running.at("job").get<std::string>()).c_str());
  ASSERT_TRUE(cancel_running);
  ASSERT_EQ(cancel_running->status, 200) << cancel_running->body;
  const json job = waitUntilFinished(client, running.at("job"));
  EXPECT_EQ(job.at("state"), "cancelled") << job.dump();
  EXPECT_EQ(job.at("error").at("name"), "PREEMPTED") << job.dump();
  EXPECT_LT(std::chrono::steady_clock::now() - started, std::chrono::seconds(30));
  const json plan = getJson(client, "/v1/plans/" + running.at("plan").get<std::string>());
  EXPECT_EQ(plan.at("status"), "cancelled");
  EXPECT_EQ(plan.at("error").at("code"), -7);

  expectError(client.Delete(("/v1/jobs/" + running.at("job").get<std::string>()).c_str()), 409,
              -100, "INVALID_REQUEST");
  expectError(client.Delete("/v1/jobs/j_nosuchjob"), 404, -104, "NOT_FOUND");
  expectHealthy(server);
}

TEST(Plans, SixteenConcurrentPlansAreAllAnswered) {
  ServerProcess server({"--workers", "2", "--max-queue", "4"});
  auto setup = server.client();
  const std::string scene = createScene(setup).at("id");
  std::vector<std::thread> threads;
  std::vector<int> statuses(16, 0);
  std::vector<std::string> bodies(16), retry_after(16);
  for (int i = 0; i < 16; ++i) {
    threads.emplace_back([&, i] {
      auto client = server.client();
      client.set_read_timeout(120, 0);
      const auto res = postJson(client, "/v1/plans", planBody(scene, turnGoal(0.1 + 0.02 * i)));
      if (!res) return;
      statuses[i] = res->status;
      bodies[i] = res->body;
      retry_after[i] = res->get_header_value("Retry-After");
    });
  }
  for (std::thread& t : threads) t.join();
  auto client = server.client();
  int succeeded = 0, refused = 0;
  for (int i = 0; i < 16; ++i) {
    if (statuses[i] == 200) {
      ++succeeded;
      const json plan = json::parse(bodies[i]);
      EXPECT_EQ(plan.at("status"), "succeeded");
      EXPECT_EQ(getJson(client, "/v1/plans/" + plan.at("id").get<std::string>()).at("status"),
                "succeeded");
    } else {
      ASSERT_EQ(statuses[i], 429) << i << ": " << bodies[i];
      ++refused;
      expectErrorBody(json::parse(bodies[i]), -106, "OVERLOADED");
      EXPECT_GE(std::stoi(retry_after[i]), 1);
    }
  }
  EXPECT_EQ(succeeded + refused, 16);
  EXPECT_GE(succeeded, 1);
  expectHealthy(server);
}

TEST(Plans, RetryAfterTellsSuccessiveRefusalsSuccessivePlaces) {
  // One worker, no queue, one search that runs until it is cancelled: every further plan is
  // refused. Each refusal is told when its own place frees up (the running job's remaining time,
  // then one more job time per client ahead of it), so refused clients do not all retry into the
  // same place (they all got the same Retry-After before).
  ServerProcess server({"--workers", "1", "--max-queue", "0"});
  auto client = server.client();
  const std::string scene = createScene(client).at("id");
  const json slow = planBody(scene, swappedBridgesGoal(), true, 60.0);
  const auto running = postJson(client, "/v1/plans", slow);
  ASSERT_TRUE(running);
  ASSERT_EQ(running->status, 202) << running->body;
  const std::string job = json::parse(running->body).at("job");
  std::vector<int> waits;
  for (int i = 0; i < 3; ++i) {
    const auto refused = postJson(client, "/v1/plans", slow);
    ASSERT_TRUE(refused);
    ASSERT_EQ(refused->status, 429) << refused->body;
    expectErrorBody(json::parse(refused->body), -106, "OVERLOADED");
    waits.push_back(std::stoi(refused->get_header_value("Retry-After")));
  }
  EXPECT_GE(waits[0], 1);
  EXPECT_LT(waits[0], waits[1]);
  EXPECT_LT(waits[1], waits[2]);
  const auto cancelled = client.Delete(("/v1/jobs/" + job).c_str());
  ASSERT_TRUE(cancelled);
  EXPECT_EQ(cancelled->status, 200) << cancelled->body;
}

TEST(Assemblies, AnAssemblyRunsAsAJob) {
  ServerProcess server({});
  auto client = server.client();
  json assembly = assemblyBody(json::array(
      {{{"name", "turn"},
        {"maneuvers",
         json::array(
             {{{"name", "turn robot1"}, {"goal", turnGoal(0.3)}},
              {{"name", "lift"},
               {"scripted",
                {{"group", "robot1"}, {"joint", "robot1_joint_EA_Z"}, {"delta", -0.05}}}}})}}}));
  const auto res = postJson(client, "/v1/assemblies", assembly);
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 202) << res->body;
  const json accepted = json::parse(res->body);
  const json job = waitUntilFinished(client, accepted.at("job"));
  EXPECT_EQ(job.at("state"), "succeeded") << job.dump();
  EXPECT_EQ(job.at("kind"), "assembly");
  const json stored =
      getJson(client, "/v1/assemblies/" + accepted.at("assembly").get<std::string>());
  EXPECT_EQ(stored.at("state"), "succeeded");
  const json& maneuvers = stored.at("result").at("maneuvers");
  ASSERT_EQ(maneuvers.size(), 2u);
  EXPECT_EQ(maneuvers.at(0).at("kind"), "planned");
  EXPECT_EQ(maneuvers.at(1).at("kind"), "scripted");
  for (const json& m : maneuvers) {
    const json trajectory =
        getJson(client, "/v1/plans/" + m.at("plan").get<std::string>() + "/trajectory?format=rrc");
    EXPECT_FALSE(trajectory.at("robots").at("robot1").at("instructions").empty());
  }
  json bad = assembly;
  bad["steps"][0]["maneuvers"][1]["scripted"]["joint"] = "no_such_joint";
  const auto refused = postJson(client, "/v1/assemblies", bad);
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 400) << refused->body;
  EXPECT_EQ(json::parse(refused->body)
                .at("error")
                .at("path")
                .get<std::string>()
                .rfind("/steps/0/maneuvers/1/scripted", 0),
            0u)
      << refused->body;
  expectError(client.Get("/v1/assemblies/a_nosuchassembly"), 404, -104, "NOT_FOUND");
}

TEST(Assemblies, ATimberModelBecomesAnAssemblyWhoseFirstBeamsPlan) {
  ServerProcess server({});
  auto client = server.client();
  std::ifstream in(std::filesystem::path(CAST_SOURCE_DIR) / "examples" / "timber_frame" /
                   "model.json");
  const json model = json::parse(in);
  const auto res = postJson(client, "/v1/assemblies/from-timber", {{"model", model}});
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body.substr(0, 400);
  const json built = json::parse(res->body);
  EXPECT_EQ(built.at("beams").size(), 31u);
  EXPECT_GE(built.at("maneuvers").get<int>(), 300);
  // The file the CLI writes for the same model (examples/timber_frame/assembly.json).
  std::ifstream committed(std::filesystem::path(CAST_SOURCE_DIR) / "examples" / "timber_frame" /
                          "assembly.json");
  EXPECT_EQ(built.at("assembly"), json::parse(committed));

  // Its first two beams, planned and certified on the server.
  json first = built.at("assembly");
  first["steps"] = json::array({first["steps"][0], first["steps"][1]});
  const auto submitted = postJson(client, "/v1/assemblies", first);
  ASSERT_TRUE(submitted);
  ASSERT_EQ(submitted->status, 202) << submitted->body;
  const json job = waitUntilFinished(client, json::parse(submitted->body).at("job"));
  EXPECT_EQ(job.at("state"), "succeeded") << job.dump();

  // Refusals name the field; nothing is stored and the server keeps serving.
  const auto refused = [&](const json& body, int status, const std::string& path) {
    const auto r = postJson(client, "/v1/assemblies/from-timber", body);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, status) << r->body;
    if (!path.empty()) {
      EXPECT_EQ(json::parse(r->body).at("error").at("path"), path) << r->body;
    }
  };
  refused(json::object(), 400, "/model");
  refused({{"model", model}, {"units", "inch"}}, 400, "/units");
  refused({{"model", model}, {"cell", {{"yawdeg", 90}}}}, 400, "/cell/yawdeg");
  refused({{"model", model}, {"robot", "no_such_robot"}}, 404, "");
  json floating = model;
  json& beam = floating.at("data").at("elements").begin().value();
  beam.at("data").at("frame").at("data").at("point")[2] = 9000.0;
  refused({{"model", floating}}, 400,
          "/model/data/elements/" + floating.at("data").at("elements").begin().key());
  EXPECT_EQ(client.Get("/v1/health")->status, 200);
}

}  // namespace

namespace {

using namespace cast_test;

TEST(Plans, TheServerCapsTheTimeLimitWithAWarning) {
  ServerProcess server({"--max-plan-s", "5"});
  auto client = server.client();
  const std::string scene = createScene(client).at("id");
  const auto res = postJson(client, "/v1/plans", planBody(scene, turnGoal(0.3), false, 20.0));
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  const json warnings = json::parse(res->body).at("warnings");
  ASSERT_EQ(warnings.size(), 1u) << res->body;
  EXPECT_NE(warnings.at(0).get<std::string>().find("--max-plan-s"), std::string::npos);
  // Field bounds are reported without float noise: whole multiples of nanometres.
  const json field = getJson(client, "/v1/scenes/" + scene).at("field");
  for (const char* key : {"min", "max"}) {
    for (const json& v : field.at(key)) {
      const double nm = v.get<double>() * 1e9;
      EXPECT_NEAR(nm, std::round(nm), 1e-3) << field.dump();
    }
  }
}

}  // namespace

namespace {

using namespace cast_test;

TEST(Scenes, AnEmptySceneNeedsARegionAndFarObjectsAreFlagged) {
  ServerProcess server({});
  auto client = server.client();
  const auto refused =
      postJson(client, "/v1/scenes", {{"robot", "bar_lab"}, {"objects", json::array()}});
  expectError(refused, 400, -100, "INVALID_REQUEST", "/field");
  ASSERT_TRUE(refused);
  EXPECT_NE(refused->body.find("region"), std::string::npos) << refused->body;

  const json created = createScene(client, {{"robot", "bar_lab"},
                                            {"objects", json::array()},
                                            {"field", {{"min", {5, 4, 0}}, {"max", {7, 6, 1}}}}});
  EXPECT_TRUE(created.at("warnings").empty());
  const std::string id = created.at("id");
  const auto inside = postJson(client, "/v1/scenes/" + id + "/objects",
                               {{"objects", json::array({box("near", 6.0, 5.0, 0.3, 0.3)})}});
  ASSERT_TRUE(inside);
  ASSERT_EQ(inside->status, 200) << inside->body;
  EXPECT_TRUE(json::parse(inside->body).at("warnings").empty()) << inside->body;
  const auto outside = postJson(client, "/v1/scenes/" + id + "/objects",
                                {{"objects", json::array({box("far", 9.0, 5.0, 0.3, 0.3)})}});
  ASSERT_TRUE(outside);
  ASSERT_EQ(outside->status, 200) << outside->body;
  const json warnings = json::parse(outside->body).at("warnings");
  ASSERT_EQ(warnings.size(), 1u) << outside->body;
  EXPECT_NE(warnings.at(0).get<std::string>().find("'far'"), std::string::npos);
}

}  // namespace
