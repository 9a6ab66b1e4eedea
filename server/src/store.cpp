#include "store.hpp"

#include <sqlite3.h>

#include <chrono>
#include <cstdlib>
#include <type_traits>
#include <utility>

namespace cast::server {

namespace {

// SQLITE_FULL as StoreFull (the HTTP layer answers 507), anything else as StoreError.
[[noreturn]] void throwStoreError(sqlite3* db, const std::string& message) {
  if ((sqlite3_extended_errcode(db) & 0xff) == SQLITE_FULL) throw StoreFull(message);
  throw StoreError(message);
}

using json = nlohmann::json;

constexpr int kSchemaVersion = 3;

constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS robots(id TEXT PRIMARY KEY, dof INTEGER NOT NULL,
  created REAL NOT NULL);
CREATE TABLE IF NOT EXISTS meshes(hash TEXT PRIMARY KEY, triangles INTEGER NOT NULL,
  data BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS scenes(id TEXT PRIMARY KEY, robot TEXT NOT NULL,
  latest INTEGER NOT NULL, created REAL NOT NULL);
CREATE TABLE IF NOT EXISTS scene_revisions(scene TEXT NOT NULL REFERENCES scenes(id),
  revision INTEGER NOT NULL, field TEXT NOT NULL, created REAL NOT NULL,
  PRIMARY KEY(scene, revision));
CREATE TABLE IF NOT EXISTS revision_objects(scene TEXT NOT NULL, revision INTEGER NOT NULL,
  position INTEGER NOT NULL, object TEXT NOT NULL, mesh TEXT NOT NULL REFERENCES meshes(hash),
  frame TEXT NOT NULL, PRIMARY KEY(scene, revision, object),
  FOREIGN KEY(scene, revision) REFERENCES scene_revisions(scene, revision));
CREATE TABLE IF NOT EXISTS plans(id TEXT NOT NULL, revision INTEGER NOT NULL,
  robot TEXT NOT NULL, scene TEXT,
  scene_revision INTEGER NOT NULL, status TEXT NOT NULL, request TEXT NOT NULL, result TEXT,
  trajectory BLOB, created REAL NOT NULL, updated REAL NOT NULL, PRIMARY KEY(id, revision));
CREATE TABLE IF NOT EXISTS assemblies(id TEXT PRIMARY KEY, status TEXT NOT NULL,
  request TEXT NOT NULL, result TEXT, created REAL NOT NULL, updated REAL NOT NULL);
CREATE TABLE IF NOT EXISTS jobs(id TEXT PRIMARY KEY, kind TEXT NOT NULL, target TEXT NOT NULL,
  state TEXT NOT NULL, error TEXT, created REAL NOT NULL, updated REAL NOT NULL);
)sql";

// Schema 3 (uploaded robots): what each migration adds to the schema before it, in order. A new
// database gets schema 1 and then every migration, so old and new files end alike.
constexpr const char* kMigrations[] = {
    // 1 -> 2: a plan's optimized support states; executions, their measurements and remainders.
    R"sql(
ALTER TABLE plans ADD COLUMN optimized TEXT;
CREATE TABLE executions(id TEXT PRIMARY KEY, plan TEXT NOT NULL, state TEXT NOT NULL,
  created REAL NOT NULL, updated REAL NOT NULL);
CREATE TABLE execution_measurements(execution TEXT NOT NULL REFERENCES executions(id),
  batch INTEGER NOT NULL, measurements TEXT NOT NULL, created REAL NOT NULL,
  PRIMARY KEY(execution, batch));
CREATE TABLE execution_remainders(execution TEXT NOT NULL REFERENCES executions(id),
  revision INTEGER NOT NULL, batch INTEGER NOT NULL, start_s REAL NOT NULL,
  start_gp_s REAL NOT NULL, trajectory BLOB NOT NULL, report TEXT NOT NULL,
  created REAL NOT NULL, PRIMARY KEY(execution, revision));
)sql",
    // 2 -> 3: uploaded robots: their files (source; NULL for a built-in cell), the job of their
    // latest fit and its report or error; what each uploaded mesh value became (mesh_sources:
    // the SHA-256 of the value as sent -> its stored mesh), so that it is imported once.
    R"sql(
ALTER TABLE robots ADD COLUMN source TEXT;
ALTER TABLE robots ADD COLUMN job TEXT;
ALTER TABLE robots ADD COLUMN fit TEXT;
ALTER TABLE robots ADD COLUMN fit_error TEXT;
CREATE TABLE mesh_sources(source TEXT PRIMARY KEY, mesh TEXT NOT NULL REFERENCES meshes(hash));
)sql",
};

double now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string dump(const json& value) {
  return value.dump(-1, ' ', false, json::error_handler_t::replace);
}

// A prepared statement; binds are 1-based, columns 0-based.
struct Statement {
  Statement(sqlite3* connection, const char* sql) : db(connection) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt, nullptr) != SQLITE_OK) fail("prepare");
  }
  ~Statement() { sqlite3_finalize(stmt); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int i, const std::string& text) {
    check(sqlite3_bind_text(stmt, i, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT));
    return *this;
  }
  Statement& bind(int i, const char* text) { return bind(i, std::string(text)); }
  Statement& bind(int i, long long value) {
    check(sqlite3_bind_int64(stmt, i, value));
    return *this;
  }
  Statement& bind(int i, int value) { return bind(i, static_cast<long long>(value)); }
  Statement& bind(int i, std::size_t value) { return bind(i, static_cast<long long>(value)); }
  Statement& bind(int i, double value) {
    check(sqlite3_bind_double(stmt, i, value));
    return *this;
  }
  Statement& bindBlob(int i, const std::string& bytes) {
    check(sqlite3_bind_blob64(stmt, i, bytes.data(), bytes.size(), SQLITE_TRANSIENT));
    return *this;
  }
  Statement& bind(int i, JobState state) { return bind(i, toString(state)); }
  Statement& bind(int i, JobKind kind) { return bind(i, toString(kind)); }
  Statement& bind(int i, ExecutionState state) { return bind(i, toString(state)); }
  Statement& bindNull(int i) {
    check(sqlite3_bind_null(stmt, i));
    return *this;
  }
  Statement& bindNullable(int i, const json& value) {
    return value.is_null() ? bindNull(i) : bind(i, dump(value));
  }
  /// An empty text or blob is stored as NULL (an inline plan's scene, a plan without trajectory).
  Statement& bindTextOrNull(int i, const std::string& text) {
    return text.empty() ? bindNull(i) : bind(i, text);
  }
  Statement& bindBlobOrNull(int i, const std::string& bytes) {
    return bytes.empty() ? bindNull(i) : bindBlob(i, bytes);
  }

  /// True while there is a row.
  bool step() {
    const int rc = sqlite3_step(stmt);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    fail("step");
  }
  void run() {
    while (step()) {
    }
  }

  std::string text(int column) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt, column));
    return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt, column)))
             : std::string();
  }
  std::string blob(int column) const {
    const auto* p = static_cast<const char*>(sqlite3_column_blob(stmt, column));
    return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt, column)))
             : std::string();
  }
  long long integer(int column) const { return sqlite3_column_int64(stmt, column); }
  int int32(int column) const { return static_cast<int>(integer(column)); }
  double real(int column) const { return sqlite3_column_double(stmt, column); }
  json jsonColumn(int column) const {
    if (sqlite3_column_type(stmt, column) == SQLITE_NULL) return nullptr;
    return json::parse(text(column));
  }

  void check(int rc) const {
    if (rc != SQLITE_OK) fail("bind");
  }
  [[noreturn]] void fail(const char* what) const {
    throwStoreError(db, std::string("database ") + what + ": " + sqlite3_errmsg(db));
  }

  /// A state column: a text no server wrote is a StoreError.
  template <typename Enum>
  Enum state(int column, std::optional<Enum> (*parse)(std::string_view)) const {
    const std::string spelled = text(column);
    const std::optional<Enum> value = parse(spelled);
    if (!value) throw StoreError("database: unknown state or kind '" + spelled + "'");
    return *value;
  }

  sqlite3* db;
  sqlite3_stmt* stmt = nullptr;
};

// The one row reader: the rows of `sql` with `key` bound to its one parameter, each read by
// `read(const Statement&)`. The caller holds the store's mutex.
template <typename Read>
auto selectAll(sqlite3* db, const char* sql, const std::string& key, Read read) {
  Statement select(db, sql);
  select.bind(1, key);
  std::vector<std::invoke_result_t<Read, const Statement&>> rows;
  while (select.step()) rows.push_back(read(std::as_const(select)));
  return rows;
}

// The first row, or nothing.
template <typename Read>
auto selectOne(sqlite3* db, const char* sql, const std::string& key, Read read)
    -> std::optional<std::invoke_result_t<Read, const Statement&>> {
  Statement select(db, sql);
  select.bind(1, key);
  if (!select.step()) return std::nullopt;
  return read(std::as_const(select));
}

}  // namespace

// BEGIN IMMEDIATE ... COMMIT; rolls back unless committed.
class Store::Transaction {
 public:
  explicit Transaction(Store& store) : store_(store) { store_.exec("BEGIN IMMEDIATE"); }
  ~Transaction() {
    if (!committed_) sqlite3_exec(store_.db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit() {
    store_.exec("COMMIT");
    committed_ = true;
  }

 private:
  Store& store_;
  bool committed_ = false;
};

Store::Store(const std::filesystem::path& file) {
  if (sqlite3_open_v2(file.c_str(), &db_,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                      nullptr) != SQLITE_OK) {
    const std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw StoreError("cannot open database '" + file.string() + "': " + why);
  }
  try {
    sqlite3_busy_timeout(db_, 5000);
    exec("PRAGMA journal_mode=WAL");
    exec("PRAGMA synchronous=FULL");
    exec("PRAGMA foreign_keys=ON");
    Transaction transaction(*this);
    exec(kSchema);
    int schema = 1;
    {
      Statement version(db_, "SELECT value FROM meta WHERE key = 'schema'");
      if (version.step()) {
        schema = std::atoi(version.text(0).c_str());
        if (schema < 1 || schema > kSchemaVersion) {
          throw StoreError("database '" + file.string() + "' has schema " + version.text(0) +
                           ", this server reads schemas 1 to " + std::to_string(kSchemaVersion));
        }
      } else {
        Statement(db_, "INSERT INTO meta(key, value) VALUES ('schema', '1')").run();
      }
    }
    for (; schema < kSchemaVersion; ++schema) exec(kMigrations[schema - 1]);
    Statement(db_, "UPDATE meta SET value = ? WHERE key = 'schema'")
        .bind(1, std::to_string(kSchemaVersion))
        .run();
    transaction.commit();
  } catch (...) {
    sqlite3_close(db_);
    db_ = nullptr;
    throw;
  }
}

Store::~Store() {
  sqlite3_close(db_);
}

void Store::exec(const char* sql) {
  char* message = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &message) != SQLITE_OK) {
    const std::string why = message ? message : sqlite3_errmsg(db_);
    sqlite3_free(message);
    throwStoreError(db_, "database: " + why);
  }
}

void Store::insertMeshes(const std::vector<NewMesh>& meshes) {
  for (const NewMesh& mesh : meshes) {
    Statement(db_, "INSERT OR IGNORE INTO meshes(hash, triangles, data) VALUES (?, ?, ?)")
        .bind(1, mesh.hash)
        .bind(2, mesh.triangles)
        .bindBlob(3, mesh.data)
        .run();
  }
}

namespace {

constexpr const char* kRobotColumns = "id, dof, source, job, fit, fit_error";

StoredRobot robotRow(const Statement& row) {
  return {row.text(0), row.int32(1),      row.jsonColumn(2),
          row.text(3), row.jsonColumn(4), row.jsonColumn(5)};
}

}  // namespace

std::optional<std::pair<std::string, std::size_t>> Store::meshOfSource(const std::string& source) {
  const std::lock_guard lock(mutex_);
  return selectOne(db_,
                   "SELECT m.hash, m.triangles FROM mesh_sources s JOIN meshes m "
                   "ON m.hash = s.mesh WHERE s.source = ?",
                   source, [](const Statement& row) {
                     return std::make_pair(row.text(0), static_cast<std::size_t>(row.integer(1)));
                   });
}

void Store::createRobot(const StoredRobot& robot, const std::vector<NewMesh>& meshes,
                        const std::vector<std::pair<std::string, std::string>>& sources,
                        const StoredJob& job) {
  const std::lock_guard lock(mutex_);
  Transaction transaction(*this);
  {
    Statement exists(db_, "SELECT 1 FROM robots WHERE id = ?");
    exists.bind(1, robot.id);
    if (exists.step()) throw StoreConflict("robot '" + robot.id + "' exists");
  }
  insertMeshes(meshes);
  for (const auto& [source, mesh] : sources) {
    Statement(db_, "INSERT OR IGNORE INTO mesh_sources(source, mesh) VALUES (?, ?)")
        .bind(1, source)
        .bind(2, mesh)
        .run();
  }
  Statement(db_,
            "INSERT INTO robots(id, dof, created, source, job, fit, fit_error) "
            "VALUES (?, ?, ?, ?, ?, NULL, NULL)")
      .bind(1, robot.id)
      .bind(2, robot.dof)
      .bind(3, now())
      .bind(4, dump(robot.source))
      .bind(5, job.id)
      .run();
  insertJob(job);
  transaction.commit();
}

void Store::refitRobot(const std::string& id, const StoredJob& job) {
  const std::lock_guard lock(mutex_);
  Transaction transaction(*this);
  Statement(db_, "UPDATE robots SET job = ?, fit = NULL, fit_error = NULL WHERE id = ?")
      .bind(1, job.id)
      .bind(2, id)
      .run();
  insertJob(job);
  transaction.commit();
}

void Store::finishRobotFit(const std::string& id, const std::string& job_id, JobState state,
                           const json& fit, const json& error) {
  const std::lock_guard lock(mutex_);
  Transaction transaction(*this);
  Statement(db_, "UPDATE robots SET fit = ?, fit_error = ? WHERE id = ? AND job = ?")
      .bindNullable(1, fit)
      .bindNullable(2, error)
      .bind(3, id)
      .bind(4, job_id)
      .run();
  updateJob(job_id, state, error);
  transaction.commit();
}

std::optional<StoredRobot> Store::robot(const std::string& id) {
  const std::lock_guard lock(mutex_);
  return selectOne(db_,
                   (std::string("SELECT ") + kRobotColumns + " FROM robots WHERE id = ?").c_str(),
                   id, robotRow);
}

std::vector<StoredRobot> Store::uploadedRobots() {
  const std::lock_guard lock(mutex_);
  Statement select(db_, (std::string("SELECT ") + kRobotColumns +
                         " FROM robots WHERE source IS NOT NULL "
                         "ORDER BY id")
                            .c_str());
  std::vector<StoredRobot> robots;
  while (select.step()) robots.push_back(robotRow(select));
  return robots;
}

void Store::deleteRobot(const std::string& id) {
  const std::lock_guard lock(mutex_);
  Transaction transaction(*this);
  // What a stored scene or plan refers to stays: their answers and executions rebuild on it.
  for (const char* table : {"scenes", "plans"}) {
    Statement used(
        db_,
        (std::string("SELECT id FROM ") + table + " WHERE robot = ? ORDER BY id LIMIT 1").c_str());
    used.bind(1, id);
    if (used.step()) {
      throw StoreConflict("robot '" + id + "' is used by " +
                          (std::string(table) == "scenes" ? "scene '" : "plan '") + used.text(0) +
                          "'");
    }
  }
  Statement(db_, "DELETE FROM robots WHERE id = ? AND source IS NOT NULL").bind(1, id).run();
  transaction.commit();
}

void Store::putRobot(const std::string& id, int dof) {
  const std::lock_guard lock(mutex_);
  Transaction transaction(*this);
  Statement(db_, "INSERT OR IGNORE INTO robots(id, dof, created) VALUES (?, ?, ?)")
      .bind(1, id)
      .bind(2, dof)
      .bind(3, now())
      .run();
  transaction.commit();
}

std::vector<StoredJob> Store::failInterruptedJobs(const json& error) {
  const std::lock_guard lock(mutex_);
  Transaction transaction(*this);
  std::vector<StoredJob> interrupted;
  {
    Statement select(db_, "SELECT id, kind, target FROM jobs WHERE state IN (?, ?)");
    select.bind(1, JobState::kQueued).bind(2, JobState::kRunning);
    while (select.step()) {
      interrupted.push_back({select.text(0), select.state(1, &jobKindFromString), select.text(2),
                             JobState::kFailed, error});
    }
  }
  const double t = now();
  Statement(db_, "UPDATE jobs SET state = ?, error = ?, updated = ? WHERE state IN (?, ?)")
      .bind(1, JobState::kFailed)
      .bind(2, dump(error))
      .bind(3, t)
      .bind(4, JobState::kQueued)
      .bind(5, JobState::kRunning)
      .run();
  for (const StoredJob& job : interrupted) {
    if (job.kind == JobKind::kRobot) continue;  // its robot stays unfitted: fitted again
    const char* sql = job.kind == JobKind::kPlan
                          ? "UPDATE plans SET status = ?, result = ?, updated = ? "
                            "WHERE id = ? AND status IN (?, ?)"
                          : "UPDATE assemblies SET status = ?, result = ?, updated = ? "
                            "WHERE id = ? AND status IN (?, ?)";
    Statement(db_, sql)
        .bind(1, JobState::kFailed)
        .bind(2, dump({{"status", toString(JobState::kFailed)}, {"error", error}}))
        .bind(3, t)
        .bind(4, job.target)
        .bind(5, JobState::kQueued)
        .bind(6, JobState::kRunning)
        .run();
  }
  transaction.commit();
  return interrupted;
}

bool Store::hasMesh(const std::string& hash) {
  const std::lock_guard lock(mutex_);
  return selectOne(db_, "SELECT 1 FROM meshes WHERE hash = ?", hash,
                   [](const Statement&) { return true; })
      .has_value();
}

std::string Store::mesh(const std::string& hash) {
  const std::lock_guard lock(mutex_);
  std::optional<std::string> data = selectOne(db_, "SELECT data FROM meshes WHERE hash = ?", hash,
                                              [](const Statement& row) { return row.blob(0); });
  if (!data) throw StoreError("mesh " + hash + " is not stored");
  return std::move(*data);
}

void Store::putSceneRevision(const SceneRevision& revision, const std::vector<NewMesh>& meshes) {
  const std::lock_guard lock(mutex_);
  Transaction transaction(*this);
  const double t = now();
  {
    Statement latest(db_, "SELECT latest FROM scenes WHERE id = ?");
    latest.bind(1, revision.scene);
    const bool exists = latest.step();
    if (revision.revision == 1 ? exists : (!exists || latest.integer(0) != revision.revision - 1)) {
      throw StoreConflict("scene '" + revision.scene + "' changed meanwhile");
    }
  }
  if (revision.revision == 1) {
    Statement(db_, "INSERT INTO scenes(id, robot, latest, created) VALUES (?, ?, 1, ?)")
        .bind(1, revision.scene)
        .bind(2, revision.robot)
        .bind(3, t)
        .run();
  } else {
    Statement(db_, "UPDATE scenes SET latest = ? WHERE id = ?")
        .bind(1, revision.revision)
        .bind(2, revision.scene)
        .run();
  }
  insertMeshes(meshes);
  Statement(db_, "INSERT INTO scene_revisions(scene, revision, field, created) VALUES (?, ?, ?, ?)")
      .bind(1, revision.scene)
      .bind(2, revision.revision)
      .bind(3, dump(revision.field))
      .bind(4, t)
      .run();
  int position = 0;
  for (const StoredObject& object : revision.objects) {
    Statement(db_,
              "INSERT INTO revision_objects(scene, revision, position, object, mesh, frame) "
              "VALUES (?, ?, ?, ?, ?, ?)")
        .bind(1, revision.scene)
        .bind(2, revision.revision)
        .bind(3, position++)
        .bind(4, object.id)
        .bind(5, object.mesh)
        .bind(6, dump({{"frame", object.frame}, {"triangles", object.triangles}}))
        .run();
  }
  transaction.commit();
}

std::optional<SceneRevision> Store::sceneRevision(const std::string& id, int revision) {
  const std::lock_guard lock(mutex_);
  std::optional<SceneRevision> out = selectOne(
      db_, "SELECT robot, latest FROM scenes WHERE id = ?", id, [&](const Statement& row) {
        SceneRevision scene;
        scene.scene = id;
        scene.robot = row.text(0);
        scene.latest = row.int32(1);
        scene.revision = revision == 0 ? scene.latest : revision;
        return scene;
      });
  if (!out) return std::nullopt;
  Statement field(db_, "SELECT field FROM scene_revisions WHERE scene = ? AND revision = ?");
  field.bind(1, id).bind(2, out->revision);
  if (!field.step()) return std::nullopt;
  out->field = field.jsonColumn(0);
  Statement objects(db_,
                    "SELECT object, mesh, frame FROM revision_objects WHERE scene = ? AND "
                    "revision = ? ORDER BY position");
  objects.bind(1, id).bind(2, out->revision);
  while (objects.step()) {
    const json extra = objects.jsonColumn(2);
    out->objects.push_back({objects.text(0), objects.text(1), extra.at("frame"),
                            extra.at("triangles").get<std::size_t>()});
  }
  return out;
}

std::vector<SceneListing> Store::scenes() {
  const std::lock_guard lock(mutex_);
  std::vector<SceneListing> out;
  Statement select(db_, "SELECT id, robot, latest FROM scenes ORDER BY created, id");
  while (select.step()) out.push_back({select.text(0), select.text(1), select.int32(2)});
  return out;
}

void Store::insertPlan(const StoredPlan& plan) {
  const double t = now();
  Statement insert(db_,
                   "INSERT INTO plans(id, revision, robot, scene, scene_revision, status, "
                   "request, result, trajectory, created, updated, optimized) "
                   "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  insert.bind(1, plan.id)
      .bind(2, plan.revision)
      .bind(3, plan.robot)
      .bindTextOrNull(4, plan.scene)
      .bind(5, plan.scene_revision)
      .bind(6, plan.status)
      .bind(7, dump(plan.request))
      .bindNullable(8, plan.result)
      .bindBlobOrNull(9, plan.trajectory)
      .bind(10, t)
      .bind(11, t)
      .bindNullable(12, plan.optimized)
      .run();
}

void Store::updateJob(const std::string& id, JobState state, const json& error) {
  Statement(db_, "UPDATE jobs SET state = ?, error = ?, updated = ? WHERE id = ?")
      .bind(1, state)
      .bindNullable(2, error)
      .bind(3, now())
      .bind(4, id)
      .run();
}

void Store::insertJob(const StoredJob& job) {
  const double t = now();
  Statement(db_,
            "INSERT INTO jobs(id, kind, target, state, error, created, updated) "
            "VALUES (?, ?, ?, ?, NULL, ?, ?)")
      .bind(1, job.id)
      .bind(2, job.kind)
      .bind(3, job.target)
      .bind(4, job.state)
      .bind(5, t)
      .bind(6, t)
      .run();
}

void Store::createPlan(const StoredPlan& plan, const StoredJob& job) {
  const std::lock_guard lock(mutex_);
  Transaction transaction(*this);
  insertPlan(plan);
  insertJob(job);
  transaction.commit();
}

void Store::createAssembly(const StoredAssembly& assembly, const StoredJob& job) {
  const std::lock_guard lock(mutex_);
  Transaction transaction(*this);
  const double t = now();
  Statement(db_,
            "INSERT INTO assemblies(id, status, request, result, created, updated) "
            "VALUES (?, ?, ?, NULL, ?, ?)")
      .bind(1, assembly.id)
      .bind(2, assembly.status)
      .bind(3, dump(assembly.request))
      .bind(4, t)
      .bind(5, t)
      .run();
  insertJob(job);
  transaction.commit();
}

void Store::startJob(const StoredJob& job) {
  const std::lock_guard lock(mutex_);
  Transaction transaction(*this);
  updateJob(job.id, JobState::kRunning, nullptr);
  if (job.kind != JobKind::kRobot) {  // a robot's state follows from its fit and job
    const char* sql = job.kind == JobKind::kPlan
                          ? "UPDATE plans SET status = ?, updated = ? WHERE id = ?"
                          : "UPDATE assemblies SET status = ?, updated = ? WHERE id = ?";
    Statement(db_, sql).bind(1, JobState::kRunning).bind(2, now()).bind(3, job.target).run();
  }
  transaction.commit();
}

void Store::finishPlan(const StoredPlan& plan, const std::string& job_id, const json& error) {
  const std::lock_guard lock(mutex_);
  Transaction transaction(*this);
  Statement update(db_,
                   "UPDATE plans SET status = ?, result = ?, trajectory = ?, updated = ?, "
                   "optimized = ? WHERE id = ? AND revision = ?");
  update.bind(1, plan.status)
      .bindNullable(2, plan.result)
      .bindBlobOrNull(3, plan.trajectory)
      .bind(4, now())
      .bindNullable(5, plan.optimized)
      .bind(6, plan.id)
      .bind(7, plan.revision)
      .run();
  if (!job_id.empty()) updateJob(job_id, plan.status, error);
  transaction.commit();
}

void Store::finishAssembly(const StoredAssembly& assembly, const std::vector<StoredPlan>& plans,
                           const std::string& job_id, const json& error) {
  const std::lock_guard lock(mutex_);
  Transaction transaction(*this);
  Statement(db_, "UPDATE assemblies SET status = ?, result = ?, updated = ? WHERE id = ?")
      .bind(1, assembly.status)
      .bindNullable(2, assembly.result)
      .bind(3, now())
      .bind(4, assembly.id)
      .run();
  for (const StoredPlan& plan : plans) insertPlan(plan);
  updateJob(job_id, assembly.status, error);
  transaction.commit();
}

std::optional<StoredPlan> Store::plan(const std::string& id) {
  const std::lock_guard lock(mutex_);
  return selectOne(
      db_,
      "SELECT revision, robot, scene, scene_revision, status, request, result, trajectory, "
      "optimized FROM plans WHERE id = ? ORDER BY revision DESC LIMIT 1",
      id, [&](const Statement& row) {
        StoredPlan plan;
        plan.id = id;
        plan.revision = row.int32(0);
        plan.robot = row.text(1);
        plan.scene = row.text(2);
        plan.scene_revision = row.int32(3);
        plan.status = row.state(4, &jobStateFromString);
        plan.request = row.jsonColumn(5);
        plan.result = row.jsonColumn(6);
        plan.trajectory = row.blob(7);
        plan.optimized = row.jsonColumn(8);
        return plan;
      });
}

std::optional<StoredAssembly> Store::assembly(const std::string& id) {
  const std::lock_guard lock(mutex_);
  return selectOne(db_, "SELECT status, request, result FROM assemblies WHERE id = ?", id,
                   [&](const Statement& row) {
                     return StoredAssembly{id, row.state(0, &jobStateFromString), row.jsonColumn(1),
                                           row.jsonColumn(2)};
                   });
}

std::optional<StoredJob> Store::job(const std::string& id) {
  const std::lock_guard lock(mutex_);
  return selectOne(db_, "SELECT kind, target, state, error FROM jobs WHERE id = ?", id,
                   [&](const Statement& row) {
                     return StoredJob{id, row.state(0, &jobKindFromString), row.text(1),
                                      row.state(2, &jobStateFromString), row.jsonColumn(3)};
                   });
}

void Store::createExecution(const StoredExecution& execution, const StoredRemainder& first) {
  const std::lock_guard lock(mutex_);
  Transaction transaction(*this);
  const double t = now();
  Statement(db_, "INSERT INTO executions(id, plan, state, created, updated) VALUES (?, ?, ?, ?, ?)")
      .bind(1, execution.id)
      .bind(2, execution.plan)
      .bind(3, execution.state)
      .bind(4, t)
      .bind(5, t)
      .run();
  insertRemainder(execution.id, first);
  transaction.commit();
}

void Store::insertRemainder(const std::string& execution, const StoredRemainder& remainder) {
  Statement(db_,
            "INSERT INTO execution_remainders(execution, revision, batch, start_s, start_gp_s, "
            "trajectory, report, created) VALUES (?, ?, ?, ?, ?, ?, ?, ?)")
      .bind(1, execution)
      .bind(2, remainder.revision)
      .bind(3, remainder.batch)
      .bind(4, remainder.start_s)
      .bind(5, remainder.start_gp_s)
      .bindBlob(6, remainder.trajectory)
      .bind(7, dump(remainder.report))
      .bind(8, now())
      .run();
}

void Store::addMeasurements(const std::string& execution, int batch, const json& measurements,
                            const std::optional<StoredRemainder>& remainder) {
  const std::lock_guard lock(mutex_);
  Transaction transaction(*this);
  const double t = now();
  Statement(db_,
            "INSERT INTO execution_measurements(execution, batch, measurements, created) "
            "VALUES (?, ?, ?, ?)")
      .bind(1, execution)
      .bind(2, batch)
      .bind(3, dump(measurements))
      .bind(4, t)
      .run();
  if (remainder) insertRemainder(execution, *remainder);
  Statement(db_, "UPDATE executions SET updated = ? WHERE id = ?")
      .bind(1, t)
      .bind(2, execution)
      .run();
  transaction.commit();
}

void Store::endExecution(const std::string& id) {
  const std::lock_guard lock(mutex_);
  Statement(db_, "UPDATE executions SET state = ?, updated = ? WHERE id = ?")
      .bind(1, ExecutionState::kEnded)
      .bind(2, now())
      .bind(3, id)
      .run();
}

std::optional<StoredExecution> Store::execution(const std::string& id) {
  const std::lock_guard lock(mutex_);
  return selectOne(
      db_, "SELECT plan, state FROM executions WHERE id = ?", id, [&](const Statement& row) {
        return StoredExecution{id, row.text(0), row.state(1, &executionStateFromString)};
      });
}

std::vector<json> Store::measurementBatches(const std::string& execution) {
  const std::lock_guard lock(mutex_);
  return selectAll(db_,
                   "SELECT measurements FROM execution_measurements WHERE execution = ? "
                   "ORDER BY batch",
                   execution, [](const Statement& row) { return row.jsonColumn(0); });
}

std::optional<StoredRemainder> Store::latestRemainder(const std::string& execution) {
  const std::lock_guard lock(mutex_);
  return selectOne(db_,
                   "SELECT revision, batch, start_s, start_gp_s, trajectory, report FROM "
                   "execution_remainders WHERE execution = ? ORDER BY revision DESC LIMIT 1",
                   execution, [](const Statement& row) {
                     StoredRemainder remainder;
                     remainder.revision = row.int32(0);
                     remainder.batch = row.int32(1);
                     remainder.start_s = row.real(2);
                     remainder.start_gp_s = row.real(3);
                     remainder.trajectory = row.blob(4);
                     remainder.report = row.jsonColumn(5);
                     return remainder;
                   });
}

}  // namespace cast::server
