// Several cast-server processes on one real PostgreSQL database (a throwaway cluster per test),
// each with its own data directory, as replicas behind a load balancer: a request may reach any
// of them. Jobs are held by leases: seen, followed and cancelled from any replica; a replica that
// dies loses its jobs to another, which finishes them; one that stops cleanly hands them over;
// a result is stored once. Skipped, with the reason, only where PostgreSQL is not installed.

#include "scene_fixtures.hpp"

#include <atomic>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <thread>

namespace {

using namespace cast_test;
using cast::testing::PostgresCluster;

// A set of replicas of one database, each restartable on a data directory of its own.
class Replicas {
 public:
  Replicas(int count, std::vector<std::string> extra = {}) : extra_(std::move(extra)) {
    for (int i = 0; i < count; ++i) dirs_.push_back(std::make_unique<DataDir>());
    servers_.resize(static_cast<std::size_t>(count));
    for (int i = 0; i < count; ++i) start(i);
  }

  void start(int i) {
    const std::lock_guard lock(mutex_);
    std::vector<std::string> args = dirs_[static_cast<std::size_t>(i)]->args();
    args.insert(args.end(), {"--store", cluster_.url(), "--lease-s", "2"});
    args.insert(args.end(), extra_.begin(), extra_.end());
    servers_[static_cast<std::size_t>(i)] = std::make_unique<ServerProcess>(args);
  }
  ServerProcess& operator[](int i) { return *servers_[static_cast<std::size_t>(i)]; }
  void kill9(int i) {
    const std::lock_guard lock(mutex_);
    servers_[static_cast<std::size_t>(i)]->kill9();
    servers_[static_cast<std::size_t>(i)].reset();
  }
  /// The port of replica i, or 0 while it is down (safe beside start and kill9).
  int port(int i) {
    const std::lock_guard lock(mutex_);
    const auto& server = servers_[static_cast<std::size_t>(i)];
    return server ? server->port() : 0;
  }
  int size() const { return static_cast<int>(servers_.size()); }
  PostgresCluster& cluster() { return cluster_; }

  /// One number from the database (psql), e.g. a count.
  long long number(const std::string& sql) { return std::stoll(cluster_.psql(sql)); }

 private:
  PostgresCluster cluster_;
  std::mutex mutex_;
  std::vector<std::string> extra_;
  std::vector<std::unique_ptr<DataDir>> dirs_;
  std::vector<std::unique_ptr<ServerProcess>> servers_;
};

#define SKIP_WITHOUT_POSTGRES() \
  if (const auto reason = PostgresCluster::unavailableReason()) GTEST_SKIP() << *reason

// Submitted on one replica, a job is seen from another: its plan, its state and progress, its
// event stream; cancelled from the other, it stops where it runs; a scene written on one is
// planned in on the other; an upload-free robot list is the same on both.
TEST(Replicas, AJobIsSeenFollowedAndCancelledFromAnotherReplica) {
  SKIP_WITHOUT_POSTGRES();
  Replicas replicas(2);
  auto a = replicas[0].client();
  auto b = replicas[1].client();
  const std::string scene = createScene(a).at("id");
  EXPECT_EQ(getJson(b, "/v1/scenes/" + scene).at("revision"), 1);
  // A plan in A's scene planned on B.
  EXPECT_EQ(planTurn(b, scene, 0.3).at("status"), "succeeded");

  // A search that runs until cancelled, on A.
  const auto accepted = postJson(a, "/v1/plans", planBody(scene, swappedBridgesGoal(), true, 60));
  ASSERT_TRUE(accepted);
  ASSERT_EQ(accepted->status, 202) << accepted->body;
  const std::string job = json::parse(accepted->body).at("job");
  const std::string plan = json::parse(accepted->body).at("plan");
  const json running = waitForJob(b, job, [](const json& j) { return j.at("state") == "running"; });
  EXPECT_EQ(running.at("plan"), plan);
  EXPECT_EQ(getJson(b, "/v1/plans/" + plan).at("status"), "running");
  // Its progress, as A writes it, reaches B.
  waitForJob(b, job, [](const json& j) { return j.at("progress").at("stage") != "running"; });

  // B's event stream of A's job: progress events, then "done" once B cancels it.
  std::string events;
  std::thread follower([&] {
    auto c = replicas[1].client(90);
    c.Get(("/v1/jobs/" + job + "/events").c_str(), [&](const char* data, std::size_t size) {
      events.append(data, size);
      return true;
    });
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const auto cancelled = b.Delete(("/v1/jobs/" + job).c_str());
  ASSERT_TRUE(cancelled);
  EXPECT_EQ(cancelled->status, 200) << cancelled->body;
  EXPECT_EQ(json::parse(cancelled->body).at("cancel_requested"), true);
  const json ended = waitUntilFinished(a, job);
  EXPECT_EQ(ended.at("state"), "cancelled");
  follower.join();
  EXPECT_NE(events.find("event: progress"), std::string::npos) << events;
  EXPECT_NE(events.find("event: done"), std::string::npos) << events;
  EXPECT_NE(events.find("\"state\":\"cancelled\""), std::string::npos) << events;
  EXPECT_EQ(getJson(b, "/v1/jobs/" + job).at("state"), "cancelled");
  const auto again = b.Delete(("/v1/jobs/" + job).c_str());
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 409);
  EXPECT_EQ(replicas.number("SELECT finishes FROM jobs WHERE id = '" + job + "'"), 1);
}

// The configuration of a compas_fab trajectory at time t (its last point at or before t).
std::vector<double> configurationAt(const json& trajectory, double t) {
  std::vector<double> q;
  for (const json& point : trajectory.at("data").at("points")) {
    const double at = point.at("time_from_start").at("secs").get<double>() +
                      1e-9 * point.at("time_from_start").at("nsecs").get<double>();
    if (at > t + 1e-9 && !q.empty()) break;
    q = point.at("joint_values").get<std::vector<double>>();
  }
  return q;
}

json measurement(double t, const std::vector<double>& q) {
  return {{"measurements", json::array({{{"t", t}, {"joint_values", q}}})}};
}

// An execution started on one replica takes measurements on either: the replica that has not seen
// the last batch rebuilds its copy from the store (to the same estimate), a time already measured
// is refused on either, and an execution ended on one is ended on the other.
TEST(Replicas, AnExecutionTakesMeasurementsOnEitherReplica) {
  SKIP_WITHOUT_POSTGRES();
  Replicas replicas(2);
  auto a = replicas[0].client();
  auto b = replicas[1].client();
  const std::string scene = createScene(a).at("id");
  const std::string plan = planTurn(a, scene, 0.4).at("id");
  const auto started = a.Post(("/v1/plans/" + plan + "/executions").c_str());
  ASSERT_TRUE(started);
  ASSERT_EQ(started->status, 201) << started->body;
  const std::string execution = json::parse(started->body).at("execution");
  const json first = json::parse(started->body).at("remainder");
  const json& planned = first.at("trajectory");
  const double duration = first.at("duration_s");
  const std::string path = "/v1/executions/" + execution + "/measurements";
  const auto on = [&](httplib::Client& c, double t) {
    return postJson(c, path, measurement(t, configurationAt(planned, t)));
  };

  // Batch 1 on A, on the plan; batch 2 on B, a little later on the same trajectory.
  const double t1 = 0.25 * duration, t2 = 0.4 * duration, t3 = 0.55 * duration;
  const auto one = on(a, t1);
  ASSERT_TRUE(one);
  ASSERT_EQ(one->status, 200) << one->body;
  EXPECT_EQ(json::parse(one->body).at("batch"), 1);
  const auto two = on(b, t2);
  ASSERT_TRUE(two);
  ASSERT_EQ(two->status, 200) << two->body;
  EXPECT_EQ(json::parse(two->body).at("batch"), 2);

  // A's copy was behind: it reads batch 2 from the store, to B's numbers.
  const json on_a = getJson(a, "/v1/executions/" + execution);
  const json on_b = getJson(b, "/v1/executions/" + execution);
  EXPECT_EQ(on_a.at("batches"), 2);
  EXPECT_EQ(on_a.at("estimate"), on_b.at("estimate"));
  EXPECT_EQ(on_a.at("t_last"), on_b.at("t_last"));
  const auto again = on(a, t2);  // the same time again: out of order
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 409) << again->body;
  const auto three = on(a, t3);
  ASSERT_TRUE(three);
  ASSERT_EQ(three->status, 200) << three->body;
  EXPECT_EQ(json::parse(three->body).at("batch"), 3);
  EXPECT_EQ(replicas.number("SELECT count(*) FROM execution_measurements"), 3);

  // Ended on B: A answers that it ended.
  const auto ended = b.Delete(("/v1/executions/" + execution).c_str());
  ASSERT_TRUE(ended);
  EXPECT_EQ(ended->status, 200) << ended->body;
  EXPECT_EQ(getJson(a, "/v1/executions/" + execution).at("state"), "ended");
  const auto late = on(a, 0.7 * duration);
  ASSERT_TRUE(late);
  EXPECT_EQ(late->status, 409) << late->body;
}

// A replica killed while it plans: another one claims the job once the lease expires and
// finishes it; one result is stored. A replica stopped cleanly hands its job over at once.
TEST(Replicas, AKilledReplicasJobIsFinishedByAnotherAndAStoppedOneHandsItsJobOver) {
  SKIP_WITHOUT_POSTGRES();
  Replicas replicas(2, {"--workers", "1"});
  auto a = replicas[0].client();
  auto b = replicas[1].client();
  const std::string scene = createScene(a).at("id");
  // A search that runs out of time (4 s) on whichever replica holds it: it ends failed with
  // TIMED_OUT, planned once to the end.
  const auto accepted = postJson(a, "/v1/plans", planBody(scene, swappedBridgesGoal(), true, 4));
  ASSERT_TRUE(accepted);
  ASSERT_EQ(accepted->status, 202) << accepted->body;
  const std::string job = json::parse(accepted->body).at("job");
  waitForJob(b, job, [](const json& j) { return j.at("state") == "running"; });
  replicas.kill9(0);
  const json ended = waitUntilFinished(b, job);
  EXPECT_EQ(ended.at("state"), "failed");
  EXPECT_EQ(ended.at("error").at("name"), "TIMED_OUT") << ended.dump();
  EXPECT_EQ(replicas.number("SELECT attempts FROM jobs WHERE id = '" + job + "'"), 2);
  EXPECT_EQ(replicas.number("SELECT finishes FROM jobs WHERE id = '" + job + "'"), 1);

  // B stops cleanly (SIGTERM) while it runs a job: A, restarted, takes it over and ends it.
  replicas.start(0);
  auto restarted = replicas[0].client();
  const auto second = postJson(b, "/v1/plans", planBody(scene, swappedBridgesGoal(), true, 4));
  ASSERT_TRUE(second);
  ASSERT_EQ(second->status, 202) << second->body;
  const std::string handed = json::parse(second->body).at("job");
  waitForJob(restarted, handed, [](const json& j) { return j.at("state") == "running"; });
  EXPECT_EQ(replicas[1].stop(), 0);
  const json taken = waitUntilFinished(restarted, handed);
  EXPECT_EQ(taken.at("state"), "failed");
  EXPECT_EQ(taken.at("error").at("name"), "TIMED_OUT") << taken.dump();
  // Handed over, not interrupted: its attempts count the claim that ran it only.
  EXPECT_EQ(replicas.number("SELECT attempts FROM jobs WHERE id = '" + handed + "'"), 1);
  EXPECT_EQ(replicas.number("SELECT finishes FROM jobs WHERE id = '" + handed + "'"), 1);
}

// One counter of a server's /metrics (0 when absent).
long long metric(httplib::Client& client, const std::string& name) {
  const auto res = client.Get("/metrics");
  if (!res || res->status != 200) return 0;
  std::istringstream lines(res->body);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.rfind(name + " ", 0) == 0) return std::stoll(line.substr(name.size() + 1));
  }
  return 0;
}

// The first member of the post-and-lintel build: 16 maneuvers (frame goals, scripted moves, a
// pick and a place).
json leftColumn() {
  std::ifstream file(std::filesystem::path(CAST_SOURCE_DIR) / "examples" / "post_and_lintel" /
                     "assembly.json");
  json assembly = json::parse(file);
  assembly["steps"] = json::array({assembly.at("steps").at(0)});
  return assembly;
}

// Each maneuver's trajectory as the server gives it (without its planning time), after the
// assembly succeeded.
std::vector<json> plannedTrajectories(httplib::Client& client, const json& accepted) {
  const json job = waitForJob(client, accepted.at("job"), [](const json& j) {
    return j.at("state") != "queued" && j.at("state") != "running";
  });
  EXPECT_EQ(job.at("state"), "succeeded") << job.dump();
  const json stored =
      getJson(client, "/v1/assemblies/" + accepted.at("assembly").get<std::string>());
  std::vector<json> out;
  for (const json& m : stored.at("result").at("maneuvers")) {
    const json trajectory =
        getJson(client, "/v1/plans/" + m.at("plan").get<std::string>() + "/trajectory");
    json points = trajectory.at("data");
    points.erase("planning_time");
    out.push_back(std::move(points));
  }
  return out;
}

void expectSameTrajectories(const std::vector<json>& got, const std::vector<json>& expected) {
  ASSERT_EQ(got.size(), expected.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_TRUE(got[i] == expected[i]) << "maneuver " << i << " differs";
  }
}

// Three replicas plan one assembly together: the one that took it walks the chain and offers its
// maneuvers, the other two claim and plan some of them; the trajectories are the ones one server
// alone plans, bit for bit. Again with a helper killed (kill -9) while it holds maneuvers: the
// owner plans those itself once their leases lapse, with the same result.
TEST(Replicas, ThreeReplicasPlanAnAssemblyTogether) {
  SKIP_WITHOUT_POSTGRES();
  const json assembly = leftColumn();
  std::vector<json> alone;
  {
    ServerProcess server({"--workers", "1"});
    auto client = server.client(120);
    const auto accepted = postJson(client, "/v1/assemblies", assembly);
    ASSERT_TRUE(accepted);
    ASSERT_EQ(accepted->status, 202) << accepted->body;
    alone = plannedTrajectories(client, json::parse(accepted->body));
  }
  ASSERT_EQ(alone.size(), 16u);

  Replicas replicas(3, {"--workers", "1"});
  auto a = replicas[0].client(120);
  const auto accepted = postJson(a, "/v1/assemblies", assembly);
  ASSERT_TRUE(accepted);
  ASSERT_EQ(accepted->status, 202) << accepted->body;
  const json ids = json::parse(accepted->body);
  expectSameTrajectories(plannedTrajectories(a, ids), alone);
  auto b = replicas[1].client();
  auto c = replicas[2].client();
  const std::string counter = "cast_maneuvers_planned_for_others_total";
  const long long by_b = metric(b, counter), by_c = metric(c, counter);
  EXPECT_GE(by_b, 1);
  EXPECT_GE(by_c, 1);
  EXPECT_EQ(metric(a, counter), 0);
  EXPECT_LT(by_b + by_c, 16);  // the owner planned some too
  // Every maneuver's plan stored once; the offers are gone with the finished assembly.
  const std::string assembly_id = ids.at("assembly");
  EXPECT_EQ(
      replicas.number("SELECT count(*) FROM plans WHERE request LIKE '%" + assembly_id + "%'"), 16);
  EXPECT_EQ(replicas.number("SELECT count(*) FROM assembly_maneuvers"), 0);

  // Once more, and a helper dies while both hold a claim.
  const auto again = postJson(a, "/v1/assemblies", assembly);
  ASSERT_TRUE(again);
  ASSERT_EQ(again->status, 202) << again->body;
  const json again_ids = json::parse(again->body);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (replicas.number("SELECT count(*) FROM assembly_maneuvers WHERE state = 'open' AND "
                         "owner IS NOT NULL AND lease_until < 1e17") < 2) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "the helpers claimed nothing";
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  replicas.kill9(1);
  expectSameTrajectories(plannedTrajectories(a, again_ids), alone);
  EXPECT_EQ(replicas.number("SELECT count(*) FROM assembly_maneuvers"), 0);
}

// A client of whichever replicas are up, as behind a load balancer: each request goes to a
// random live one; a request that gets no answer (its replica died under it) is not
// acknowledged, and the caller goes on with the next.
class AnyReplica {
 public:
  AnyReplica(Replicas& replicas, unsigned seed) : replicas_(replicas), random_(seed) {}
  httplib::Result post(const std::string& path, const json& body) {
    return on([&](httplib::Client& c) { return postJson(c, path, body); });
  }
  httplib::Result get(const std::string& path) {
    return on([&](httplib::Client& c) { return c.Get(path.c_str()); });
  }

 private:
  template <typename Send>
  httplib::Result on(Send send) {
    const int first = std::uniform_int_distribution<int>(0, replicas_.size() - 1)(random_);
    for (int k = 0; k < replicas_.size(); ++k) {
      const int port = replicas_.port((first + k) % replicas_.size());
      if (port == 0) continue;
      httplib::Client client("127.0.0.1", port);
      client.set_read_timeout(30, 0);
      return send(client);
    }
    return httplib::Result(nullptr, httplib::Error::Connection);
  }

  Replicas& replicas_;
  std::mt19937 random_;
};

// Writers and planners against whichever replicas are up while something is done to them; what
// was acknowledged is collected, with the state each job must end in. Plans are submitted as
// jobs: short turns (they succeed) and, with `searches`, searches with no way through that run
// out of their 1.5 s (they fail TIMED_OUT), long enough to be running when their server dies.
struct Load {
  Load(Replicas& replicas, const std::string& scene, bool searches = false)
      : replicas_(replicas), scene_(scene) {
    threads.emplace_back([this] { write(1); });
    threads.emplace_back([this] { plan(2); });
    if (searches) threads.emplace_back([this] { search(3); });
  }
  void stop() {
    stopping = true;
    for (std::thread& t : threads) t.join();
  }

  void write(unsigned seed) {
    AnyReplica any(replicas_, seed);
    for (int i = 0; !stopping; ++i) {
      json scene = smallScene();
      scene["objects"][0]["mesh"]["data"]["xsize"] = 0.2 + 0.001 * (i % 200);
      const auto res = any.post("/v1/scenes", scene);
      const std::lock_guard lock(mutex);
      if (!res) continue;
      if (res->status == 503) ++unavailable;
      if (res->status == 201) scenes.insert(json::parse(res->body).at("id").get<std::string>());
    }
  }
  void plan(unsigned seed) {
    AnyReplica any(replicas_, seed);
    for (int i = 0; !stopping; ++i) {
      const auto res =
          any.post("/v1/plans", planBody(scene_, turnGoal(0.1 + 0.01 * (i % 20)), true));
      std::this_thread::sleep_for(std::chrono::milliseconds(150));
      const std::lock_guard lock(mutex);
      if (!res) continue;
      if (res->status == 503) ++unavailable;
      if (res->status == 202)
        jobs[json::parse(res->body).at("job").get<std::string>()] = "succeeded";
    }
  }
  void search(unsigned seed) {
    AnyReplica any(replicas_, seed);
    while (!stopping) {
      const auto res = any.post("/v1/plans", planBody(scene_, swappedBridgesGoal(), true, 1.5));
      std::this_thread::sleep_for(std::chrono::milliseconds(700));
      const std::lock_guard lock(mutex);
      if (!res) continue;
      if (res->status == 503) ++unavailable;
      if (res->status == 202) jobs[json::parse(res->body).at("job").get<std::string>()] = "failed";
    }
  }

  Replicas& replicas_;
  std::string scene_;
  std::atomic<bool> stopping{false};
  std::mutex mutex;
  std::set<std::string> scenes;
  std::map<std::string, std::string> jobs;  // id -> the state it ends in
  int unavailable = 0;
  std::vector<std::thread> threads;
};

// What the load was told is there: every acknowledged scene from a replica, every acknowledged
// job finished (waited for) with one stored result, nothing left queued or running.
void expectNothingLost(Replicas& replicas, Load& load) {
  AnyReplica any(replicas, 7);
  for (const std::string& id : load.scenes) {
    const auto res = any.get("/v1/scenes/" + id);
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 200) << id;
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(180);
  std::map<std::string, int> states;
  for (const auto& [id, expected] : load.jobs) {
    std::string state, last;
    while (std::chrono::steady_clock::now() < deadline) {
      const auto res = any.get("/v1/jobs/" + id);
      last = res ? std::to_string(res->status) + " " + res->body : "no answer";
      if (res && res->status == 200) {
        state = json::parse(res->body).at("state");
        if (state != "queued" && state != "running") break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ++states[state];
    EXPECT_EQ(state, expected) << id << ": " << last;
  }
  EXPECT_EQ(replicas.number("SELECT count(*) FROM jobs WHERE state IN ('queued', 'running')"), 0);
  EXPECT_EQ(replicas.number("SELECT count(*) FROM jobs WHERE finishes <> 1"), 0);
  std::cout << load.scenes.size() << " scenes and " << load.jobs.size()
            << " plan jobs acknowledged, all there; " << states["succeeded"] << " succeeded, "
            << states["failed"] << " timed out as they had to; "
            << replicas.number("SELECT count(*) FROM jobs WHERE attempts > 1")
            << " jobs claimed again (their server died, or could not store the result); "
            << load.unavailable << " requests answered 503\n";
}

// kill -9 of a random replica every 1-2 s, restarted at once, while clients write scenes and
// submit plans to whichever replicas are up: every acknowledged scene is there, every
// acknowledged job ends as it must (a job whose server died is claimed again once its lease
// expires) with exactly one stored result.
TEST(Replicas, AKillNineLoopOverThreeReplicasLosesNothingAndStoresEachResultOnce) {
  SKIP_WITHOUT_POSTGRES();
  Replicas replicas(3, {"--workers", "1"});
  std::string scene;
  {
    auto a = replicas[0].client();
    scene = createScene(a).at("id");
  }
  Load load(replicas, scene, true);
  std::mt19937 random(20261225);
  constexpr int kKills = 8;
  for (int k = 0; k < kKills; ++k) {
    std::this_thread::sleep_for(
        std::chrono::milliseconds(std::uniform_int_distribution<int>(1000, 2000)(random)));
    const int victim = std::uniform_int_distribution<int>(0, replicas.size() - 1)(random);
    replicas.kill9(victim);
    replicas.start(victim);
  }
  load.stop();
  ASSERT_FALSE(load.jobs.empty());
  ASSERT_FALSE(load.scenes.empty());
  expectNothingLost(replicas, load);
}

// PostgreSQL itself restarted under load (a clean stop, and then a crash): the replicas answer
// 503 while it is down, reconnect by themselves, and nothing acknowledged is lost; jobs whose
// results could not be stored meanwhile run again.
TEST(Replicas, APostgresRestartUnderLoadLosesNothingAcknowledged) {
  SKIP_WITHOUT_POSTGRES();
  Replicas replicas(2, {"--workers", "1"});
  std::string scene;
  {
    auto a = replicas[0].client();
    scene = createScene(a).at("id");
  }
  Load load(replicas, scene);
  for (const char* mode : {"fast", "immediate"}) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    replicas.cluster().stop(mode);
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
    replicas.cluster().start();
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  load.stop();
  EXPECT_GT(load.unavailable, 0);
  ASSERT_FALSE(load.jobs.empty());
  expectNothingLost(replicas, load);
}

}  // namespace
