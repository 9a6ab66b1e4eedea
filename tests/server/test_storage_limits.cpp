// What the server keeps on disk and in memory per scene: the field cache's size bound (least
// recently used files go), the field's node bound, leftovers of interrupted saves, and a full disk
// (a small tmpfs, where the machine lets the test mount one).

#include "scene_fixtures.hpp"

#include <sqlite3.h>
#include <sys/mount.h>

#include <atomic>

namespace {

using namespace cast_test;
namespace fs = std::filesystem;

// A scene of one box with a small explicit field (61 x 61 x 41 nodes, about 0.6 MB on disk).
json boxScene(double x) {
  return {
      {"robot", "bar_lab"},
      {"objects", json::array({box("crate", x, 5.5, 0.3, 0.4)})},
      {"field", {{"cell_m", 0.05}, {"min", {x - 1.5, 4.0, 0.0}}, {"max", {x + 1.5, 7.0, 2.0}}}}};
}

std::vector<fs::path> filesIn(const fs::path& dir, const std::string& containing) {
  std::vector<fs::path> found;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().filename().string().find(containing) != std::string::npos) {
      found.push_back(entry.path());
    }
  }
  return found;
}

class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "cast_storage_XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

TEST(FieldCache, LeastRecentlyUsedFilesGoBeyondTheLimit) {
  TempDir data;
  fs::create_directories(data.path() / "fields");
  // A temporary that a crash left behind is removed at the start.
  std::ofstream(data.path() / "fields" / "abc.field.tmp.123.0") << "partial";
  ServerProcess server({"--data-dir", data.path().string(), "--max-cache-mb", "1"});
  const fs::path fields = data.path() / "fields";
  EXPECT_TRUE(filesIn(fields, ".tmp.").empty());

  auto client = server.client();
  createScene(client, boxScene(5.0));
  const std::vector<fs::path> first = filesIn(fields, ".field");
  ASSERT_EQ(first.size(), 1u);
  EXPECT_LT(fs::file_size(first[0]), std::uintmax_t{1} << 20);
  // A second field takes the cache past 1 MB: the older one goes.
  createScene(client, boxScene(8.0));
  const std::vector<fs::path> second = filesIn(fields, ".field");
  ASSERT_EQ(second.size(), 1u);
  EXPECT_NE(second[0], first[0]);
}

TEST(FieldCache, NothingOnDiskWithALimitOfZero) {
  TempDir data;
  ServerProcess server({"--data-dir", data.path().string(), "--max-cache-mb", "0"});
  auto client = server.client();
  EXPECT_EQ(createScene(client, boxScene(5.0)).at("field").at("cached"), false);
  EXPECT_TRUE(filesIn(data.path() / "fields", ".field").empty());
  // The same content again comes from memory.
  EXPECT_EQ(createScene(client, boxScene(5.0)).at("field").at("cached"), true);
}

TEST(FieldCache, AFieldLargerThanTheLimitIsRefused) {
  ServerProcess server({"--max-field-mb", "1"});
  auto client = server.client();
  json scene = boxScene(5.0);
  scene["field"] = {{"cell_m", 0.016}, {"min", {0, 0, 0}}, {"max", {10, 10, 2.5}}};
  const auto res = postJson(client, "/v1/scenes", scene);
  expectError(res, 400, -100, "INVALID_REQUEST", "/field");
  ASSERT_TRUE(res);
  EXPECT_NE(res->body.find("use a larger cell_m or a smaller region"), std::string::npos)
      << res->body;
  EXPECT_TRUE(getJson(client, "/v1/scenes").at("scenes").empty());
  expectHealthy(server);
}

TEST(FieldCache, NewFieldsBeyondTheBuildLimitGet429WithRetryAfter) {
  // One worker: one field built at a time. While a 31 M-node field builds, requests that need
  // a new field are refused with 429 and Retry-After; once it is done they are served.
  ServerProcess server({"--workers", "1"});
  json big = boxScene(5.0);
  big["field"] = {{"cell_m", 0.02}, {"min", {0, 0, 0}}, {"max", {10, 10, 2.5}}};
  std::atomic<int> big_status = 0;
  std::atomic<bool> big_started = false;
  std::thread builder([&] {
    auto client = server.client();
    client.set_read_timeout(300, 0);
    big_started = true;
    // (Should a small build below have got in first, the big one is refused too: it retries.)
    httplib::Result res = postJson(client, "/v1/scenes", big);
    while (res && res->status == 429) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      res = postJson(client, "/v1/scenes", big);
    }
    big_status = res ? res->status : -1;
  });
  while (!big_started) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  auto client = server.client();
  int refused = 0;
  for (int i = 0; big_status == 0 && refused == 0; ++i) {
    const auto res = postJson(client, "/v1/scenes", boxScene(3.0 + 0.01 * i));
    ASSERT_TRUE(res);
    if (res->status == 429) {
      ++refused;
      expectError(res, 429, -106, "OVERLOADED");
      EXPECT_GE(std::stoi(res->get_header_value("Retry-After")), 1);
      EXPECT_NE(res->body.find("distance fields are being built"), std::string::npos);
    } else {
      EXPECT_EQ(res->status, 201) << res->body;
    }
  }
  builder.join();
  EXPECT_EQ(big_status, 201);
  EXPECT_EQ(refused, 1);
  EXPECT_EQ(postJson(client, "/v1/scenes", boxScene(8.5))->status, 201);
  expectHealthy(server);
}

// A 6 MB tmpfs in a temporary directory, unmounted at the end; where the machine does not let
// the test mount one, mounted() is false and whyNot() says why.
class SmallDisk {
 public:
  SmallDisk() {
    if (::mount("tmpfs", dir_.path().c_str(), "tmpfs", 0, "size=6m") != 0) {
      why_not_ = std::string("cannot mount a tmpfs here (needs root or CAP_SYS_ADMIN): ") +
                 std::strerror(errno);
    }
  }
  ~SmallDisk() {
    if (mounted()) ::umount2(dir_.path().c_str(), MNT_DETACH);
  }
  bool mounted() const { return why_not_.empty(); }
  const std::string& whyNot() const { return why_not_; }
  const TempDir& dir() const { return dir_; }

 private:
  TempDir dir_;
  std::string why_not_;
};

// Fills the file system of `dir` to the last byte; the filler is removed with the directory.
void fillDisk(const fs::path& dir) {
  std::ofstream filler(dir / "filler", std::ios::binary);
  const std::string block(64 * 1024, 'x');
  while (filler.write(block.data(), static_cast<std::streamsize>(block.size()))) filler.flush();
  // Then byte by byte, so that not even a small write fits.
  filler.clear();
  while (filler.put('x')) filler.flush();
}

TEST(DiskFull, IsSaidAndLeavesNothingHalfWritten) {
  SmallDisk disk;
  if (!disk.mounted()) GTEST_SKIP() << disk.whyNot();
  const TempDir& mount_point = disk.dir();
  const fs::path data = mount_point.path() / "data";
  std::string first_scene;
  {
    ServerProcess server({"--data-dir", data.string()});
    auto client = server.client();
    first_scene = createScene(client, boxScene(5.0)).at("id");
    fillDisk(mount_point.path());

    const auto full = postJson(client, "/v1/scenes", boxScene(8.0));
    ASSERT_TRUE(full);
    EXPECT_EQ(full->status, 507) << full->body;
    const json error = json::parse(full->body).at("error");
    EXPECT_EQ(error.at("source"), "server");
    EXPECT_NE(error.at("message").get<std::string>().find("disk is full"), std::string::npos)
        << full->body;
    EXPECT_TRUE(filesIn(data / "fields", ".tmp.").empty());
    const json scenes = getJson(client, "/v1/scenes").at("scenes");
    ASSERT_EQ(scenes.size(), 1u);
    EXPECT_EQ(scenes[0].at("id"), first_scene);
    expectHealthy(server);
    EXPECT_EQ(server.stop(), 0);
  }
  // It starts again on the full disk and serves what it has.
  {
    ServerProcess server({"--data-dir", data.string()});
    auto client = server.client();
    const json scenes = getJson(client, "/v1/scenes").at("scenes");
    ASSERT_EQ(scenes.size(), 1u);
    EXPECT_EQ(scenes[0].at("id"), first_scene);
    // Once there is room again, writes succeed.
    fs::remove(mount_point.path() / "filler");
    createScene(client, boxScene(8.0));
    EXPECT_EQ(getJson(client, "/v1/scenes").at("scenes").size(), 2u);
  }
}

// A job's state as the SQLite file holds it (read beside the running server).
std::string storedJobState(const fs::path& db, const std::string& job) {
  sqlite3* raw = nullptr;
  if (sqlite3_open_v2(db.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(raw);
    return "unreadable";
  }
  std::string state = "missing";
  sqlite3_stmt* query = nullptr;
  if (sqlite3_prepare_v2(raw, "SELECT state FROM jobs WHERE id = ?", -1, &query, nullptr) ==
      SQLITE_OK) {
    sqlite3_bind_text(query, 1, job.c_str(), -1, SQLITE_TRANSIENT);
    if (sqlite3_step(query) == SQLITE_ROW) {
      state = reinterpret_cast<const char*>(sqlite3_column_text(query, 0));
    }
  }
  sqlite3_finalize(query);
  sqlite3_close(raw);
  return state;
}

bool open(const std::string& state) {
  return state == "queued" || state == "running";
}

// Waits (up to 60 s) until the stored job has ended; returns its state.
std::string waitUntilStoredEnded(const fs::path& db, const std::string& job) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  std::string state = storedJobState(db, job);
  while (open(state) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    state = storedJobState(db, job);
  }
  return state;
}

std::string acceptedJob(httplib::Client& client, const json& body) {
  const auto res = postJson(client, "/v1/plans", body);
  if (!res || res->status != 202) {
    throw std::runtime_error("plan not accepted: " + (res ? res->body : "no response"));
  }
  return json::parse(res->body).at("job");
}

// Plans accepted while the disk fills all end (their result stored, or failed with a disk-full
// error that is stored once there is room), the worker free; after a kill -9 with a job in
// flight the server starts on the full disk, serves what it has, and fails that job once there
// is room.
TEST(DiskFull, EveryJobAcceptedWhileTheDiskFillsEnds) {
  SmallDisk disk;
  if (!disk.mounted()) GTEST_SKIP() << disk.whyNot();
  const TempDir& mount_point = disk.dir();
  const fs::path data = mount_point.path() / "data";
  const fs::path db = data / "cast.db";
  const std::vector<std::string> args = {"--data-dir", data.string(), "--workers", "2"};
  std::vector<std::string> ended;  // jobs that ran while the disk filled
  std::string in_flight;
  std::string scene;
  {
    ServerProcess server(args);
    auto client = server.client();
    scene = createScene(client, boxScene(6.5)).at("id");
    // A search of 60 s running on one worker, three of 1.5 s each for the other: all accepted,
    // then the disk fills.
    in_flight = acceptedJob(client, planBody(scene, swappedBridgesGoal(), true, 60));
    waitForJob(client, in_flight, [](const json& j) { return j.at("state") == "running"; });
    for (int k = 0; k < 3; ++k) {
      ended.push_back(acceptedJob(client, planBody(scene, swappedBridgesGoal(), true, 1.5)));
    }
    fillDisk(mount_point.path());
    int disk_full = 0;
    for (const std::string& job : ended) {
      const json end = waitUntilFinished(client, job);
      ASSERT_EQ(end.at("state"), "failed") << end.dump();
      const std::string message = end.at("error").at("message");
      if (message.find("disk is full") != std::string::npos) {
        ++disk_full;
        EXPECT_EQ(end.at("error").at("source"), "server");
      } else {
        EXPECT_EQ(end.at("error").at("name"), "TIMED_OUT") << end.dump();
      }
    }
    EXPECT_GE(disk_full, 1) << "no result met the full disk";
    EXPECT_EQ(getJson(client, "/v1/jobs/" + in_flight).at("state"), "running");
    const std::string metrics = client.Get("/metrics")->body;
    EXPECT_NE(metrics.find("cast_workers_busy 1\n"), std::string::npos) << metrics;
    EXPECT_NE(metrics.find("cast_queue_length 0\n"), std::string::npos) << metrics;
    server.kill9();
  }
  {
    // It starts on the full disk with a job in flight, and serves what it has.
    ServerProcess server(args);
    auto client = server.client();
    EXPECT_EQ(getJson(client, "/v1/scenes").at("scenes").size(), 1u);
    expectHealthy(server);
    fs::remove(mount_point.path() / "filler");
    // Once there is room: the interrupted job is failed, the others' ends are stored.
    EXPECT_EQ(waitUntilStoredEnded(db, in_flight), "failed");
    const json interrupted = getJson(client, "/v1/jobs/" + in_flight);
    EXPECT_NE(interrupted.at("error").at("message").get<std::string>().find("server stopped"),
              std::string::npos)
        << interrupted.dump();
    for (const std::string& job : ended) EXPECT_EQ(waitUntilStoredEnded(db, job), "failed");

    // Without a restart: a job whose end does not fit is kept failed, and stored once it fits.
    const std::string late = acceptedJob(client, planBody(scene, swappedBridgesGoal(), true, 1.5));
    fillDisk(mount_point.path());
    EXPECT_EQ(waitUntilFinished(client, late).at("state"), "failed");
    fs::remove(mount_point.path() / "filler");
    EXPECT_EQ(waitUntilStoredEnded(db, late), "failed");
    EXPECT_EQ(planTurn(client, scene, 0.2).at("status"), "succeeded");
  }
}

}  // namespace
