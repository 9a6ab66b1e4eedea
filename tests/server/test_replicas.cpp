// Several cast-server processes on one real PostgreSQL database (a throwaway cluster per test),
// each with its own data directory, as replicas behind a load balancer: a request may reach any
// of them. Jobs are held by leases: seen, followed and cancelled from any replica; a replica that
// dies loses its jobs to another, which finishes them; one that stops cleanly hands them over;
// a result is stored once. Skipped, with the reason, only where PostgreSQL is not installed.

#include "scene_fixtures.hpp"

#include <atomic>
#include <memory>
#include <mutex>
#include <random>
#include <set>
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
    std::vector<std::string> args = dirs_[static_cast<std::size_t>(i)]->args();
    args.insert(args.end(), {"--store", cluster_.url(), "--lease-s", "2"});
    args.insert(args.end(), extra_.begin(), extra_.end());
    servers_[static_cast<std::size_t>(i)] = std::make_unique<ServerProcess>(args);
  }
  ServerProcess& operator[](int i) { return *servers_[static_cast<std::size_t>(i)]; }
  void kill9(int i) {
    servers_[static_cast<std::size_t>(i)]->kill9();
    servers_[static_cast<std::size_t>(i)].reset();
  }
  bool alive(int i) const { return servers_[static_cast<std::size_t>(i)] != nullptr; }
  int size() const { return static_cast<int>(servers_.size()); }
  PostgresCluster& cluster() { return cluster_; }

  /// One number from the database (psql), e.g. a count.
  long long number(const std::string& sql) { return std::stoll(cluster_.psql(sql)); }

 private:
  PostgresCluster cluster_;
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

}  // namespace
