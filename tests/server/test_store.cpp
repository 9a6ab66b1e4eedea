// The server's storage layer, each case on both engines (a real SQLite file, a real throwaway
// PostgreSQL cluster): blob encodings, scene revisions and their conflicts, concurrent writers,
// jobs interrupted by a dead process, rows as the engine holds them, and a PostgreSQL server that
// goes away and comes back. (The rest of tests/server drives the binary.)

#include "blobs.hpp"
#include "cast/common/content_hash.hpp"
#include "sql.hpp"
#include "store.hpp"
#include "support/postgres_cluster.hpp"
#include "support/temp_dir.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <limits>
#include <mutex>
#include <set>
#include <thread>

namespace {

using cast::server::BlobError;
using cast::server::ExecutionState;
using cast::server::JobKind;
using cast::server::JobState;
using cast::server::NewMesh;
using cast::server::SceneRevision;
using cast::server::Store;
using cast::server::StoreConflict;
using cast::server::StoredJob;
using cast::server::StoredPlan;
using cast::server::StoredRemainder;
using cast::server::StoredRobot;
using cast::server::StoreError;
using cast::server::StoreUnavailable;
namespace planning = cast::planning;
using nlohmann::json;

// A database file in a fresh directory.
class TempDb {
 public:
  std::filesystem::path file() const { return std::filesystem::path(dir_.path()) / "cast.db"; }
  std::string location() const { return "sqlite:" + file().string(); }

 private:
  cast::testing::TempDir dir_{"cast_store_"};
};

// Where one test's store lives: a SQLite file in a fresh directory, or a database in a fresh
// PostgreSQL cluster; with the engine's own client for reading rows behind the store's back.
class Backend {
 public:
  explicit Backend(const std::string& engine) {
    if (engine == "postgresql") cluster_.emplace();
  }
  std::string location() const { return cluster_ ? cluster_->url() : sqlite_.location(); }
  cast::testing::PostgresCluster* cluster() { return cluster_ ? &*cluster_ : nullptr; }

  /// The first column of the first row of `sql`, as text ("" without rows).
  std::string text(const std::string& sql) {
    if (cluster_) {
      std::string out = cluster_->psql(sql);
      while (!out.empty() && out.back() == '\n') out.pop_back();
      return out;
    }
    sqlite3* raw = open();
    sqlite3_stmt* stmt = nullptr;
    std::string out;
    if (sqlite3_prepare_v2(raw, sql.c_str(), -1, &stmt, nullptr) != SQLITE_OK) {
      ADD_FAILURE() << sql << ": " << sqlite3_errmsg(raw);
    } else if (sqlite3_step(stmt) == SQLITE_ROW) {
      out = reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0));
    }
    sqlite3_finalize(stmt);
    sqlite3_close(raw);
    return out;
  }
  void exec(const std::string& sql) {
    if (cluster_) {
      cluster_->psql(sql);
      return;
    }
    sqlite3* raw = open();
    EXPECT_EQ(sqlite3_exec(raw, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK)
        << sqlite3_errmsg(raw);
    sqlite3_close(raw);
  }

 private:
  sqlite3* open() const {
    sqlite3* raw = nullptr;
    EXPECT_EQ(sqlite3_open(sqlite_.file().c_str(), &raw), SQLITE_OK);
    return raw;
  }

  TempDb sqlite_;
  std::optional<cast::testing::PostgresCluster> cluster_;
};

// The cases every engine must pass; the parameter names the engine. A PostgreSQL case is skipped,
// with the reason, only where PostgreSQL is not installed.
class StoreOn : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    if (const auto reason = cast::testing::engineUnavailable(GetParam())) GTEST_SKIP() << *reason;
    backend_.emplace(GetParam());
  }
  std::string location() const { return backend_->location(); }
  Backend& backend() { return *backend_; }

 private:
  std::optional<Backend> backend_;
};

INSTANTIATE_TEST_SUITE_P(Engines, StoreOn, ::testing::Values("sqlite", "postgresql"),
                         [](const ::testing::TestParamInfo<std::string>& engine) {
                           return engine.param;
                         });

cast::geometry::TriangleMesh triangle() {
  cast::geometry::TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0.5}};
  mesh.triangles = {{0, 1, 2}};
  return mesh;
}

TEST(Blobs, MeshesRoundTripAndDamageIsAnError) {
  const std::string blob = cast::server::encodeMesh(triangle());
  const cast::geometry::TriangleMesh back = cast::server::decodeMesh(blob);
  ASSERT_EQ(back.vertices.size(), 3u);
  EXPECT_EQ(back.vertices[2], Eigen::Vector3d(0, 1, 0.5));
  EXPECT_EQ(back.triangles[0], (std::array<int, 3>{0, 1, 2}));
  EXPECT_THROW(cast::server::decodeMesh(blob.substr(0, blob.size() - 1)), BlobError);
  EXPECT_THROW(cast::server::decodeMesh("CASTTRJ1" + blob.substr(8)), BlobError);
  std::string bad_index = blob;
  bad_index[bad_index.size() - 4] = 7;  // the last index: 2 -> 7, out of range
  EXPECT_THROW(cast::server::decodeMesh(bad_index), BlobError);
}

TEST(Blobs, TrajectoriesRoundTrip) {
  cast::planning::TimedTrajectory trajectory;
  for (int i = 0; i < 3; ++i) {
    cast::planning::TimedSample s;
    s.t = 0.5 * i;
    s.q = Eigen::VectorXd::Constant(4, i);
    s.qd = Eigen::VectorXd::Constant(4, -i);
    s.qdd = Eigen::VectorXd::Constant(4, 0.25 * i);
    trajectory.samples.push_back(s);
  }
  trajectory.duration_s = 1.0;
  trajectory.velocity_usage = 0.7;
  const std::string blob = cast::server::encodeTrajectory(trajectory);
  const cast::planning::TimedTrajectory back = cast::server::decodeTrajectory(blob);
  ASSERT_EQ(back.samples.size(), 3u);
  EXPECT_EQ(back.samples[2].t, 1.0);
  EXPECT_EQ(back.samples[2].qdd, trajectory.samples[2].qdd);
  EXPECT_EQ(back.velocity_usage, 0.7);
  EXPECT_THROW(cast::server::decodeTrajectory(blob.substr(0, 40)), BlobError);
}

// A plan as POST /v1/plans stores it before it runs (queued, with its job), request {"start"}.
StoredPlan createQueuedPlan(Store& store, const std::string& id, const std::string& job,
                            int start) {
  StoredPlan plan{id,      1,  "bar_lab", "", 0, JobState::kQueued, {{"start", start}},
                  nullptr, "", nullptr};
  store.createPlan(plan, {job, JobKind::kPlan, id, JobState::kQueued, nullptr});
  return plan;
}

SceneRevision revision(int number, std::vector<std::string> objects, const std::string& mesh) {
  SceneRevision r;
  r.scene = "s_test";
  r.robot = "bar_lab";
  r.revision = number;
  r.field = {{"cell_m", 0.02}};
  for (const std::string& id : objects) r.objects.push_back({id, mesh, {{"point", {0, 0, 0}}}, 1});
  return r;
}

TEST_P(StoreOn, SceneRevisionsAreOrderedAndConflictsRefused) {
  Store store(location());
  const std::string data = cast::server::encodeMesh(triangle());
  const NewMesh mesh{cast::common::sha256Hex(data), data, 1};
  store.putSceneRevision(revision(1, {"b", "a"}, mesh.hash), {mesh});
  EXPECT_TRUE(store.hasMesh(mesh.hash));
  EXPECT_THROW(store.putSceneRevision(revision(1, {"c"}, mesh.hash), {}), StoreConflict);
  EXPECT_THROW(store.putSceneRevision(revision(3, {"c"}, mesh.hash), {}), StoreConflict);
  // The mesh is stored once; a revision naming an unknown mesh is refused (foreign key).
  store.putSceneRevision(revision(2, {"b", "a", "c"}, mesh.hash), {mesh});
  EXPECT_THROW(store.putSceneRevision(revision(3, {"d"}, "no-such-hash"), {}),
               cast::server::StoreError);

  const auto latest = store.sceneRevision("s_test", 0);
  ASSERT_TRUE(latest);
  EXPECT_EQ(latest->revision, 2);
  EXPECT_EQ(latest->latest, 2);
  ASSERT_EQ(latest->objects.size(), 3u);
  EXPECT_EQ(latest->objects[0].id, "b");  // the order given
  EXPECT_EQ(latest->objects[2].id, "c");
  const auto first = store.sceneRevision("s_test", 1);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->objects.size(), 2u);
  EXPECT_EQ(first->latest, 2);
  EXPECT_FALSE(store.sceneRevision("s_test", 3));
  EXPECT_FALSE(store.sceneRevision("s_other", 0));
  EXPECT_EQ(cast::server::decodeMesh(store.mesh(mesh.hash)).triangles.size(), 1u);
  ASSERT_EQ(store.scenes().size(), 1u);
  EXPECT_EQ(store.scenes()[0].revision, 2);
}

// An uploaded robot: stored with its meshes and its fit's job in one write, its id taken once;
// a fit interrupted by a stop leaves it unfitted (fitted again at the next start); a result of a
// job that is no longer its latest changes nothing; a stored scene keeps it from deletion.
TEST_P(StoreOn, UploadedRobotsTheirFitsAndTheirDeletion) {
  const std::string data = cast::server::encodeMesh(triangle());
  const NewMesh mesh{cast::common::sha256Hex(data), data, 1};
  const StoredRobot robot{
      "s_robot", 2,       {{"urdf", "<robot/>"}, {"meshes", {{"meshes/a.stl", mesh.hash}}}},
      "",        nullptr, nullptr};
  {
    Store store(location());
    store.createRobot(robot, {mesh}, {{"source-sha", mesh.hash}},
                      {"j_1", JobKind::kRobot, "s_robot", JobState::kQueued, nullptr});
    EXPECT_TRUE(store.hasMesh(mesh.hash));
    EXPECT_EQ(store.meshOfSource("source-sha"), std::make_pair(mesh.hash, std::size_t{1}));
    EXPECT_FALSE(store.meshOfSource("other"));
    EXPECT_THROW(store.createRobot(robot, {}, {},
                                   {"j_2", JobKind::kRobot, "s_robot", JobState::kQueued, nullptr}),
                 StoreConflict);
    EXPECT_FALSE(store.job("j_2"));  // nothing of the refused write
    store.startJob({"j_1", JobKind::kRobot, "s_robot", JobState::kRunning, nullptr});
  }
  Store store(location());
  const std::vector<StoredJob> failed = store.failInterruptedJobs({{"code", -108}});
  ASSERT_EQ(failed.size(), 1u);
  EXPECT_EQ(failed[0].kind, JobKind::kRobot);
  const auto unfitted = store.robot("s_robot");
  ASSERT_TRUE(unfitted);
  EXPECT_TRUE(unfitted->fit.is_null());
  EXPECT_TRUE(unfitted->fit_error.is_null());
  EXPECT_EQ(unfitted->source.at("meshes").at("meshes/a.stl"), mesh.hash);
  store.refitRobot("s_robot", {"j_3", JobKind::kRobot, "s_robot", JobState::kQueued, nullptr});
  // j_1 ended (failed at the start): its late result is refused and changes nothing.
  EXPECT_THROW(store.finishRobotFit(
                   "s_robot", {"j_1", JobKind::kRobot, "s_robot", JobState::kRunning, nullptr},
                   JobState::kSucceeded, {{"stale", true}}, nullptr),
               cast::server::StoreFenced);
  EXPECT_TRUE(store.robot("s_robot")->fit.is_null());
  store.finishRobotFit("s_robot", {"j_3", JobKind::kRobot, "s_robot", JobState::kQueued, nullptr},
                       JobState::kSucceeded, {{"pairs", 4}}, nullptr);
  EXPECT_EQ(store.robot("s_robot")->fit, json({{"pairs", 4}}));
  EXPECT_EQ(store.job("j_3")->state, JobState::kSucceeded);

  SceneRevision scene = revision(1, {"a"}, mesh.hash);
  scene.robot = "s_robot";
  store.putSceneRevision(scene, {});
  EXPECT_THROW(store.deleteRobot("s_robot"), StoreConflict);
  // A plan keeps its robot too (its answers and executions are rebuilt on it); an unused one
  // goes.
  StoredRobot planned = robot;
  planned.id = "s_planned";
  store.createRobot(planned, {}, {},
                    {"j_4", JobKind::kRobot, "s_planned", JobState::kQueued, nullptr});
  StoredPlan plan{"p_1",          1,       "s_planned", "",     0, JobState::kQueued,
                  json::object(), nullptr, "",          nullptr};
  store.createPlan(plan, {"j_5", JobKind::kPlan, "p_1", JobState::kQueued, nullptr});
  EXPECT_THROW(store.deleteRobot("s_planned"), StoreConflict);
  StoredRobot unused = robot;
  unused.id = "s_unused";
  store.createRobot(unused, {}, {},
                    {"j_6", JobKind::kRobot, "s_unused", JobState::kQueued, nullptr});
  store.deleteRobot("s_unused");
  EXPECT_FALSE(store.robot("s_unused"));
  store.putRobot("bar_lab", 18);
  store.deleteRobot("bar_lab");  // a built-in cell's row is not an upload's: kept
  EXPECT_TRUE(store.robot("bar_lab"));
  EXPECT_EQ(store.uploadedRobots().size(), 2u);
}

TEST_P(StoreOn, ResultsAndInterruptedJobs) {
  {
    Store store(location());
    StoredPlan done = createQueuedPlan(store, "p_done", "j_done", 1);
    store.startJob({"j_done", JobKind::kPlan, "p_done", JobState::kRunning, nullptr});
    done.status = JobState::kSucceeded;
    done.result = {{"status", "succeeded"}};
    done.trajectory = "CASTTRJ1-bytes";
    store.finishPlan(done, {"j_done", JobKind::kPlan, "p_done", JobState::kRunning, nullptr},
                     nullptr);

    createQueuedPlan(store, "p_run", "j_run", 2);
    store.startJob({"j_run", JobKind::kPlan, "p_run", JobState::kRunning, nullptr});
    createQueuedPlan(store, "p_wait", "j_wait", 3);
    // The process dies here.
  }
  Store store(location());
  const json error = {{"code", -108},
                      {"name", "INTERNAL_ERROR"},
                      {"message", "the server stopped while this job was queued or running"},
                      {"source", "server"}};
  const std::vector<StoredJob> failed = store.failInterruptedJobs(error);
  ASSERT_EQ(failed.size(), 2u);
  for (const StoredJob& job : failed) {
    EXPECT_EQ(job.kind, JobKind::kPlan);
    EXPECT_EQ(job.state, JobState::kFailed);
    EXPECT_TRUE(job.target == "p_run" || job.target == "p_wait") << job.target;
  }
  EXPECT_TRUE(store.failInterruptedJobs(error).empty());
  const auto done = store.plan("p_done");
  ASSERT_TRUE(done);
  EXPECT_EQ(done->status, JobState::kSucceeded);
  EXPECT_EQ(done->trajectory, "CASTTRJ1-bytes");
  EXPECT_EQ(done->request, json({{"start", 1}}));
  EXPECT_EQ(store.job("j_done")->state, JobState::kSucceeded);
  for (const char* id : {"p_run", "p_wait"}) {
    const auto plan = store.plan(id);
    ASSERT_TRUE(plan);
    EXPECT_EQ(plan->status, JobState::kFailed) << id;
    EXPECT_EQ(plan->result.at("error").at("name"), "INTERNAL_ERROR") << id;
    EXPECT_TRUE(plan->trajectory.empty()) << id;
  }
  const auto job = store.job("j_run");
  ASSERT_TRUE(job);
  EXPECT_EQ(job->state, JobState::kFailed);
  EXPECT_EQ(job->error.at("name"), "INTERNAL_ERROR");
  EXPECT_FALSE(store.job("j_none"));
  EXPECT_FALSE(store.plan("p_none"));
}

// A schema 1 file (the tables before executions) is migrated when opened, and keeps its plans.
TEST(Store, ASchemaOneFileIsMigratedAndKeepsItsPlans) {
  TempDb db;
  {
    Store store(db.location());
    createQueuedPlan(store, "p_old", "j_old", 1);
  }
  {  // Back to schema 1 as an older server left it.
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(db.file().c_str(), &raw), SQLITE_OK);
    const char* downgrade =
        "DROP TABLE execution_remainders; DROP TABLE execution_measurements; "
        "DROP TABLE executions; ALTER TABLE plans DROP COLUMN optimized; "
        "ALTER TABLE robots DROP COLUMN source; ALTER TABLE robots DROP COLUMN job; "
        "ALTER TABLE robots DROP COLUMN fit; ALTER TABLE robots DROP COLUMN fit_error; "
        "DROP TABLE mesh_sources; DROP INDEX jobs_open; "
        "ALTER TABLE jobs DROP COLUMN owner; ALTER TABLE jobs DROP COLUMN lease_until; "
        "ALTER TABLE jobs DROP COLUMN fence; ALTER TABLE jobs DROP COLUMN attempts; "
        "ALTER TABLE jobs DROP COLUMN cancel_requested; ALTER TABLE jobs DROP COLUMN progress; "
        "ALTER TABLE jobs DROP COLUMN finishes; DROP TABLE assembly_maneuvers; "
        "UPDATE meta SET value = '1' WHERE key = 'schema';";
    ASSERT_EQ(sqlite3_exec(raw, downgrade, nullptr, nullptr, nullptr), SQLITE_OK)
        << sqlite3_errmsg(raw);
    sqlite3_close(raw);
  }
  Store store(db.location());
  const auto old = store.plan("p_old");
  ASSERT_TRUE(old);
  EXPECT_EQ(old->request, json({{"start", 1}}));
  EXPECT_TRUE(old->optimized.is_null());
  // Schema 3's uploaded robots, schema 4's leases and schema 5's shared maneuvers work.
  const StoredRobot robot{"cell", 2,       {{"urdf", "<robot/>"}, {"meshes", json::object()}},
                          "",     nullptr, nullptr};
  store.createRobot(robot, {}, {}, {"j_fit", JobKind::kRobot, "cell", JobState::kQueued, nullptr});
  store.finishRobotFit("cell", {"j_fit", JobKind::kRobot, "cell", JobState::kQueued, nullptr},
                       JobState::kSucceeded, {{"pairs", 1}}, nullptr);
  ASSERT_EQ(store.uploadedRobots().size(), 1u);
  EXPECT_EQ(store.robot("cell")->fit, json({{"pairs", 1}}));
  EXPECT_EQ(store.robot("cell")->job, "j_fit");
  EXPECT_EQ(store.job("j_fit")->state, JobState::kSucceeded);
  // The new tables work.
  StoredRemainder first;
  first.trajectory = "CASTTRJ2-bytes";
  first.report = json::object();
  store.createExecution({"e_1", "p_old", ExecutionState::kRunning}, first);
  StoredRemainder second = first;
  second.revision = 2;
  second.batch = 1;
  second.start_s = 1.5;
  second.start_gp_s = 1.2;
  second.report = {{"replanned", true}};
  store.addMeasurements("e_1", 1, {{"measurements", {{{"t", 1.5}}}}}, second);
  store.addMeasurements("e_1", 2, {{"measurements", {{{"t", 1.7}}}}}, std::nullopt);
  EXPECT_THROW(store.addMeasurements("e_1", 2, json::object(), std::nullopt), StoreError);
  ASSERT_EQ(store.measurementBatches("e_1").size(), 2u);
  EXPECT_EQ(store.measurementBatches("e_1")[1].at("measurements")[0].at("t"), 1.7);
  const auto latest = store.latestRemainder("e_1");
  ASSERT_TRUE(latest);
  EXPECT_EQ(latest->revision, 2);
  EXPECT_DOUBLE_EQ(latest->start_gp_s, 1.2);
  EXPECT_EQ(latest->report.at("replanned"), true);
  store.endExecution("e_1");
  EXPECT_EQ(store.execution("e_1")->state, ExecutionState::kEnded);
  EXPECT_FALSE(store.execution("e_2"));
}

// The rows as the engine holds them: states and kinds spelled as before the enums, error bodies
// as given (a file written by an older server reads the same; both engines hold the same text),
// and a state no server wrote is an error, not a guess.
TEST_P(StoreOn, RowsKeepTheirSpellingAndAnUnknownStateIsAnError) {
  const json error = {
      {"code", -108}, {"name", "INTERNAL_ERROR"}, {"message", "m"}, {"source", "server"}};
  {
    Store store(location());
    createQueuedPlan(store, "p_1", "j_1", 1);
    store.failInterruptedJobs(error);
  }
  EXPECT_EQ(backend().text("SELECT kind || ' ' || state FROM jobs"), "plan failed");
  EXPECT_EQ(backend().text("SELECT error FROM jobs"),
            R"({"code":-108,"message":"m","name":"INTERNAL_ERROR","source":"server"})");
  EXPECT_EQ(backend().text("SELECT status FROM plans"), "failed");
  EXPECT_EQ(backend().text("SELECT result FROM plans"),
            R"({"error":{"code":-108,"message":"m","name":"INTERNAL_ERROR","source":"server"},)"
            R"("status":"failed"})");
  EXPECT_EQ(backend().text("SELECT value FROM meta WHERE key = 'schema'"), "5");
  backend().exec("UPDATE jobs SET state = 'paused'");
  Store store(location());
  try {
    store.job("j_1");
    ADD_FAILURE() << "expected a StoreError";
  } catch (const StoreError& e) {
    EXPECT_STREQ(e.what(), "database: unknown state or kind 'paused'");
  }
}

// Writers at once (on PostgreSQL on connections of their own, on SQLite one after another): of
// eight writing revision 2 of one scene exactly one wins and the others get StoreConflict with
// nothing of theirs stored; plans created from eight threads are all there; blobs keep every byte.
TEST_P(StoreOn, ConcurrentWritersOneRevisionWinsAndEveryPlanIsStored) {
  Store store(location(), 8);
  const std::string data = cast::server::encodeMesh(triangle());
  const NewMesh mesh{cast::common::sha256Hex(data), data, 1};
  store.putSceneRevision(revision(1, {"a"}, mesh.hash), {mesh});

  std::atomic<int> won{0}, lost{0};
  std::vector<std::thread> writers;
  for (int w = 0; w < 8; ++w) {
    writers.emplace_back([&, w] {
      try {
        store.putSceneRevision(revision(2, {"a", "by_" + std::to_string(w)}, mesh.hash), {mesh});
        ++won;
      } catch (const StoreConflict&) {
        ++lost;
      }
      for (int i = 0; i < 10; ++i) {
        StoredPlan plan =
            createQueuedPlan(store, "p_" + std::to_string(w) + "_" + std::to_string(i),
                             "j_" + std::to_string(w) + "_" + std::to_string(i), i);
        plan.status = JobState::kSucceeded;
        plan.trajectory = std::string("\0\x01\xff bytes of ", 16) + plan.id;
        store.finishPlan(plan,
                         {"j_" + std::to_string(w) + "_" + std::to_string(i), JobKind::kPlan,
                          plan.id, JobState::kRunning, nullptr},
                         nullptr);
      }
    });
  }
  for (std::thread& writer : writers) writer.join();
  EXPECT_EQ(won.load(), 1);
  EXPECT_EQ(lost.load(), 7);
  const auto latest = store.sceneRevision("s_test", 0);
  ASSERT_TRUE(latest);
  EXPECT_EQ(latest->revision, 2);
  ASSERT_EQ(latest->objects.size(), 2u);
  EXPECT_EQ(backend().text("SELECT count(*) FROM revision_objects"), "3");
  EXPECT_EQ(backend().text("SELECT count(*) FROM plans"), "80");
  EXPECT_EQ(backend().text("SELECT count(*) FROM jobs WHERE state = 'succeeded'"), "80");
  const auto plan = store.plan("p_7_9");
  ASSERT_TRUE(plan);
  EXPECT_EQ(plan->trajectory, std::string("\0\x01\xff bytes of ", 16) + "p_7_9");
  EXPECT_EQ(plan->request, json({{"start", 9}}));
}

// Leases: a job held by a live lease is nobody else's; one nobody holds, or whose lease expired
// (its server died), is claimed with a new fence; a write with an old fence is refused and
// changes nothing; a job's result is stored once; a cancel asked through the store reaches the
// holder's renewal, a lost job its holder's; concurrent claimers never take the same job.
TEST_P(StoreOn, LeasesFencesAndClaims) {
  Store store(location(), 8, 0.2);  // leases of 0.2 s, so that they expire within the test
  StoredPlan held_plan{"p_held",       1,       "bar_lab", "",     0, JobState::kQueued,
                       {{"start", 1}}, nullptr, "",        nullptr};
  StoredJob held{"j_held", JobKind::kPlan, "p_held", JobState::kQueued, nullptr};
  held.owner = "r_a";
  held.fence = 1;
  store.createPlan(held_plan, held);
  EXPECT_FALSE(store.claimJob("r_b"));  // r_a's lease holds
  store.startJob(held);
  held.state = JobState::kRunning;
  EXPECT_TRUE(store.renewLeases("r_a", {{"j_held", 1}}).lost.empty());

  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // r_a stops renewing: it died
  const std::optional<StoredJob> taken = store.claimJob("r_b");
  ASSERT_TRUE(taken);
  EXPECT_EQ(taken->id, "j_held");
  EXPECT_EQ(taken->owner, "r_b");
  EXPECT_EQ(taken->fence, 2);
  EXPECT_EQ(taken->attempts, 2);
  EXPECT_EQ(taken->state, JobState::kRunning);
  EXPECT_FALSE(store.claimJob("r_c"));

  // r_a comes back: its writes are refused and nothing of them is stored.
  StoredPlan stale = held_plan;
  stale.status = JobState::kSucceeded;
  stale.trajectory = "from r_a";
  EXPECT_THROW(store.finishPlan(stale, held, nullptr), cast::server::StoreFenced);
  EXPECT_THROW(store.startJob(held), cast::server::StoreFenced);
  store.setJobProgress(held, {{"stage", "r_a's"}, {"fraction", 0.5}});
  EXPECT_EQ(store.plan("p_held")->status, JobState::kRunning);  // as r_a started it
  EXPECT_TRUE(store.plan("p_held")->trajectory.empty());
  EXPECT_TRUE(store.job("j_held")->progress.is_null());
  EXPECT_EQ(store.renewLeases("r_a", {{"j_held", 1}}).lost, std::vector<std::string>{"j_held"});

  // r_b finishes it: one result, and no second one.
  store.setJobProgress(*taken, {{"stage", "optimizing"}, {"fraction", 0.5}});
  EXPECT_EQ(store.job("j_held")->progress.at("stage"), "optimizing");
  StoredPlan done = held_plan;
  done.status = JobState::kSucceeded;
  done.trajectory = "from r_b";
  store.finishPlan(done, *taken, nullptr);
  EXPECT_THROW(store.finishPlan(done, *taken, nullptr), cast::server::StoreFenced);
  EXPECT_EQ(store.plan("p_held")->trajectory, "from r_b");
  EXPECT_EQ(store.job("j_held")->finishes, 1);
  EXPECT_EQ(store.job("j_held")->state, JobState::kSucceeded);
  EXPECT_FALSE(store.claimJob("r_c"));  // finished jobs are nobody's to claim

  // A cancel through the store: the holder hears of it when it renews; a finished job keeps its
  // state.
  StoredJob other{"j_other", JobKind::kPlan, "p_other", JobState::kQueued, nullptr};
  other.owner = "r_b";
  other.fence = 1;
  StoredPlan other_plan = held_plan;
  other_plan.id = "p_other";
  store.createPlan(other_plan, other);
  EXPECT_TRUE(store.requestCancel("j_other")->cancel_requested);
  EXPECT_EQ(store.renewLeases("r_b", {{"j_other", 1}}).cancel_requested,
            std::vector<std::string>{"j_other"});
  EXPECT_FALSE(store.requestCancel("j_held")->cancel_requested);
  EXPECT_FALSE(store.requestCancel("j_none"));
  EXPECT_EQ(store.openJobs(), std::make_pair(1, 0));

  // Twenty jobs nobody holds, four claimers at once: each job claimed exactly once.
  for (int i = 0; i < 20; ++i) {
    StoredPlan plan = held_plan;
    plan.id = "p_free_" + std::to_string(i);
    store.createPlan(
        plan, {"j_free_" + std::to_string(i), JobKind::kPlan, plan.id, JobState::kQueued, nullptr});
  }
  std::mutex mutex;
  std::vector<std::string> claimed;
  std::vector<std::thread> claimers;
  for (int c = 0; c < 4; ++c) {
    claimers.emplace_back([&, c] {
      while (const auto job = store.claimJob("r_" + std::to_string(c))) {
        if (job->id.rfind("j_free_", 0) != 0) continue;  // j_other, once its lease expired
        EXPECT_EQ(job->fence, 1);
        const std::lock_guard lock(mutex);
        claimed.push_back(job->id);
      }
    });
  }
  for (std::thread& claimer : claimers) claimer.join();
  std::sort(claimed.begin(), claimed.end());
  EXPECT_EQ(claimed.size(), 20u);
  EXPECT_EQ(std::unique(claimed.begin(), claimed.end()), claimed.end());
}

// A location that is neither engine's is refused by name; a PostgreSQL that cannot be reached is
// StoreUnavailable (what the server answers 503 to), and the message keeps no password.
// An assembly's maneuvers shared between servers: each offered one claimed once (concurrent
// claimers take different ones), the owner's own never offered to others, a result stored once
// and only under its claim, a lapsed or failed claim taken back by the owner, an offer again
// replacing the row, and the rows gone with the finished assembly.
TEST_P(StoreOn, SharedManeuversAreClaimedOnceFencedAndGoWithTheirAssembly) {
  using cast::server::ClaimedManeuver;
  using cast::server::OfferedManeuver;
  Store store(location(), 8, 0.2);
  StoredJob job{"j_a", JobKind::kAssembly, "a_1", JobState::kQueued, nullptr};
  job.owner = "r_owner";
  job.fence = 1;
  store.createAssembly({"a_1", JobState::kQueued, {{"steps", json::array()}}, nullptr}, job);
  for (std::size_t i = 0; i < 6; ++i) {
    const Eigen::VectorXd start = Eigen::VectorXd::Constant(3, static_cast<double>(i));
    store.offerManeuver("a_1", i, cast::server::encodeVector(start),
                        i == 2 ? cast::server::encodeVector(-start) : "", i == 1 ? "r_owner" : "");
  }
  // Four claimers at once take four different maneuvers, never the owner's own (1).
  std::vector<ClaimedManeuver> claims(4);
  std::vector<std::thread> claimers;
  for (int k = 0; k < 4; ++k) {
    claimers.emplace_back([&, k] {
      claims[static_cast<std::size_t>(k)] = *store.claimManeuver("r_" + std::to_string(k));
    });
  }
  for (std::thread& t : claimers) t.join();
  std::set<std::size_t> taken;
  for (const ClaimedManeuver& c : claims) {
    taken.insert(c.index);
    if (c.index == 2) {
      EXPECT_EQ(cast::server::decodeVector(c.goal), Eigen::VectorXd::Constant(3, -2.0));
    } else {
      EXPECT_TRUE(c.goal.empty());
    }
  }
  EXPECT_EQ(taken, (std::set<std::size_t>{0, 2, 3, 4}));
  EXPECT_TRUE(store.takeManeuver("a_1", 5, "r_owner"));
  EXPECT_FALSE(store.claimManeuver("r_late"));
  EXPECT_FALSE(store.takeManeuver("a_1", claims[0].index, "r_owner"));

  const std::vector<std::string> starts = store.maneuverStarts("a_1", 6);
  ASSERT_EQ(starts.size(), 6u);
  EXPECT_EQ(cast::server::decodeVector(starts[4]), Eigen::VectorXd::Constant(3, 4.0));
  EXPECT_THROW(store.maneuverStarts("a_1", 7), StoreError);

  // A result under the claim is stored once; another server's or a second one is refused.
  const ClaimedManeuver first = claims[0];
  EXPECT_THROW(store.finishManeuver(first, "r_other", "CASTPLN1-bytes"), cast::server::StoreFenced);
  store.finishManeuver(first, "r_0", "CASTPLN1-bytes");
  EXPECT_THROW(store.finishManeuver(first, "r_0", "CASTPLN1-again"), cast::server::StoreFenced);
  const auto done = store.offeredManeuver("a_1", first.index);
  ASSERT_TRUE(done);
  EXPECT_EQ(done->state, OfferedManeuver::State::kDone);
  EXPECT_EQ(done->result, "CASTPLN1-bytes");
  EXPECT_FALSE(store.reclaimManeuver("a_1", first.index, "r_owner"));

  // r_1 fails its maneuver (given back), r_2 keeps renewing, r_3 stops: r_3's lapses.
  store.finishManeuver(claims[1], "r_1", "");
  EXPECT_EQ(store.offeredManeuver("a_1", claims[1].index)->state, OfferedManeuver::State::kFailed);
  EXPECT_TRUE(store.reclaimManeuver("a_1", claims[1].index, "r_owner"));
  for (int i = 0; i < 4; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    EXPECT_TRUE(store.renewManeuvers("r_2", {claims[2]}).empty());
  }
  EXPECT_FALSE(store.offeredManeuver("a_1", claims[2].index)->lapsed);
  const auto lapsed = store.offeredManeuver("a_1", claims[3].index);
  EXPECT_TRUE(lapsed->lapsed);
  EXPECT_EQ(lapsed->owner, "r_3");
  EXPECT_TRUE(store.reclaimManeuver("a_1", claims[3].index, "r_owner"));
  EXPECT_EQ(store.renewManeuvers("r_3", {claims[3]}).size(), 1u);  // no longer r_3's
  EXPECT_THROW(store.finishManeuver(claims[3], "r_3", "CASTPLN1-late"), cast::server::StoreFenced);
  EXPECT_EQ(store.renewManeuvers("r_0", {first}).size(), 1u);  // done: nothing to renew

  // Offered again (the assembly run again by another owner): open, its old result gone.
  store.offerManeuver("a_1", first.index, cast::server::encodeVector(Eigen::VectorXd::Zero(3)), "",
                      "");
  const auto again = store.offeredManeuver("a_1", first.index);
  EXPECT_EQ(again->state, OfferedManeuver::State::kOpen);
  EXPECT_TRUE(again->result.empty());
  EXPECT_EQ(store.claimManeuver("r_0")->index, first.index);

  store.finishAssembly({"a_1", JobState::kSucceeded, {{"steps", json::array()}}, json::object()},
                       {}, job, nullptr);
  EXPECT_EQ(backend().text("SELECT count(*) FROM assembly_maneuvers"), "0");
  EXPECT_FALSE(store.offeredManeuver("a_1", 0));
}

TEST(Store, LocationsAreCheckedAndAnUnreachablePostgresIsUnavailable) {
  try {
    Store store("mysql://db");
    ADD_FAILURE() << "expected a StoreError";
  } catch (const StoreUnavailable&) {
    ADD_FAILURE() << "not an unavailable store: a wrong location";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("expected sqlite:PATH or a postgresql://"),
              std::string::npos)
        << e.what();
  }
  cast::testing::TempDir nowhere("cast_nopg_");
  try {
    Store store("postgresql://cast:secret-word@/cast?host=" + nowhere.path());
    ADD_FAILURE() << "expected StoreUnavailable";
  } catch (const StoreUnavailable& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("cannot connect to PostgreSQL"), std::string::npos) << message;
    EXPECT_EQ(message.find("secret-word"), std::string::npos) << message;
    EXPECT_NE(message.find("cast:***@"), std::string::npos) << message;
  }
  EXPECT_EQ(cast::server::sql::redactedConninfo("host=h password=pw dbname=d"),
            "host=h password=*** dbname=d");
}

// PostgreSQL stopped under a store: calls fail with StoreUnavailable (nothing half-written), and
// once it is back (after a crash and its recovery) the same store reconnects by itself and finds
// everything committed before.
TEST(Store, APostgresThatRestartsIsReconnectedAndKeepsWhatWasCommitted) {
  if (const auto reason = cast::testing::PostgresCluster::unavailableReason()) {
    GTEST_SKIP() << *reason;
  }
  cast::testing::PostgresCluster cluster;
  Store store(cluster.url(), 4);
  createQueuedPlan(store, "p_before", "j_before", 1);
  cluster.stop("immediate");
  EXPECT_THROW(createQueuedPlan(store, "p_during", "j_during", 2), StoreUnavailable);
  EXPECT_THROW(store.plan("p_before"), StoreUnavailable);
  cluster.start();
  const auto before = store.plan("p_before");
  ASSERT_TRUE(before);
  EXPECT_EQ(before->request, json({{"start", 1}}));
  EXPECT_FALSE(store.plan("p_during"));
  EXPECT_FALSE(store.job("j_during"));
  createQueuedPlan(store, "p_after", "j_after", 3);
  EXPECT_EQ(store.job("j_after")->state, JobState::kQueued);
}

// A trajectory blob keeps each sample's GP time; one written before (version 1) still reads.
TEST(Blobs, TrajectoriesKeepTheirGpTimes) {
  planning::TimedTrajectory trajectory;
  trajectory.duration_s = 1.0;
  for (int i = 0; i < 3; ++i) {
    planning::TimedSample sample;
    sample.t = 0.5 * i;
    sample.s = 0.7 * i;
    sample.q = sample.qd = sample.qdd = Eigen::VectorXd::Constant(2, i);
    trajectory.samples.push_back(sample);
  }
  const std::string blob = cast::server::encodeTrajectory(trajectory);
  const planning::TimedTrajectory back = cast::server::decodeTrajectory(blob);
  ASSERT_EQ(back.samples.size(), 3u);
  EXPECT_EQ(back.samples[2].s, 1.4);
  EXPECT_EQ(back.samples[2].q, trajectory.samples[2].q);
}

// A whole plan result (what another replica planned for an assembly's maneuver) comes back with
// its every value; a damaged or foreign blob is an error.
TEST(Blobs, PlanResultsRoundTripBitForBit) {
  planning::PlanResult r;
  r.status = planning::PlanStatus::kTimedOut;
  r.message = "the time limit passed";
  planning::TimedSample sample;
  sample.q = sample.qd = sample.qdd = Eigen::VectorXd::Constant(3, 0.1);
  r.trajectory.samples = {sample, sample};
  r.trajectory.samples[1].t = 0.3;
  r.goal = Eigen::Vector3d(0.1, 1.0 / 3.0, -2.5);
  r.sphere_clearance = {0.05, 1.5, 0.02, 0.7};
  r.certificate.collision_free = false;
  r.certificate.obstacle = {0.031, 2.0, "robot1_tool0", "table", 0};
  r.certificate.cable = {0.2, 0.4, "robot1_cable", "floor", 2};
  r.certificate.violation = "t = 1.24 s: robot1_gripper touches 'table'";
  r.certificate.configurations = 1234;
  r.certificate.exact_queries = 99;
  r.certificate.tolerance_m = 0.002;
  r.certificate.ended = planning::Certificate::Ended::kAtDeadline;
  r.iterations = 17;
  r.seed_length = std::nextafter(1.0, 2.0);
  r.initial_costs.add("obstacle", 3.5);
  r.final_costs.add("prior", 0.25);
  r.warnings = {"low clearance"};
  r.optimized.states = {Eigen::VectorXd::Constant(6, 0.5), Eigen::VectorXd::Constant(6, -0.5)};
  r.optimized.sigmas.set(planning::costTerms().front().name, 0.125);
  r.optimized.fixed_joints = {2, 5};
  r.timing.total_ms = 812.5;
  r.timing.search_ms = 3.25;

  const std::string blob = cast::server::encodePlanResult(r);
  const planning::PlanResult back = cast::server::decodePlanResult(blob);
  EXPECT_EQ(back.status, r.status);
  EXPECT_EQ(back.message, r.message);
  ASSERT_EQ(back.trajectory.samples.size(), 2u);
  EXPECT_EQ(back.trajectory.samples[1].t, 0.3);
  EXPECT_EQ(back.goal, r.goal);
  EXPECT_EQ(back.sphere_clearance.self_time_s, 0.7);
  EXPECT_FALSE(back.certificate.collision_free);
  EXPECT_EQ(back.certificate.obstacle.other, "table");
  EXPECT_EQ(back.certificate.cable.branch, 2);
  EXPECT_EQ(back.certificate.self.distance_m, std::numeric_limits<double>::infinity());
  EXPECT_EQ(back.certificate.violation, r.certificate.violation);
  EXPECT_EQ(back.certificate.configurations, 1234u);
  EXPECT_EQ(back.certificate.ended, planning::Certificate::Ended::kAtDeadline);
  EXPECT_EQ(back.iterations, 17);
  EXPECT_EQ(back.seed_length, r.seed_length);
  EXPECT_EQ(back.initial_costs.byTerm(), r.initial_costs.byTerm());
  EXPECT_EQ(back.final_costs.byTerm(), r.final_costs.byTerm());
  EXPECT_EQ(back.warnings, r.warnings);
  ASSERT_EQ(back.optimized.states.size(), 2u);
  EXPECT_EQ(back.optimized.states[1], r.optimized.states[1]);
  EXPECT_EQ(back.optimized.sigmas.values(), r.optimized.sigmas.values());
  EXPECT_EQ(back.optimized.fixed_joints, r.optimized.fixed_joints);
  EXPECT_EQ(back.timing.total_ms, 812.5);
  EXPECT_EQ(back.timing.search_ms, 3.25);
  EXPECT_EQ(cast::server::encodePlanResult(back), blob);

  EXPECT_THROW(cast::server::decodePlanResult(blob.substr(0, blob.size() - 1)), BlobError);
  EXPECT_THROW(cast::server::decodePlanResult(blob + "x"), BlobError);
  EXPECT_THROW(cast::server::decodePlanResult(cast::server::encodeTrajectory(r.trajectory)),
               BlobError);
  std::string bad_status = blob;
  bad_status[8] = 42;
  EXPECT_THROW(cast::server::decodePlanResult(bad_status), BlobError);
  EXPECT_EQ(cast::server::decodeVector(cast::server::encodeVector(r.goal)), r.goal);
  EXPECT_THROW(cast::server::decodeVector("CASTVEC1\x05"), BlobError);
}

}  // namespace
