#include "store.hpp"

#include "sql.hpp"

#include <chrono>
#include <cstdlib>
#include <span>
#include <type_traits>
#include <utility>

namespace cast::server {

namespace {

using json = nlohmann::json;

// A schema's history on one engine: the tables a new database starts with (at `first` version)
// and the migrations after it, in order (migrations[i] takes version first + i to first + i + 1).
// Both engines end at kSchemaVersion with the same tables and columns.
struct SchemaHistory {
  const char* initial;
  int first;
  std::span<const char* const> migrations;
};

constexpr int kSchemaVersion = 5;

// SQLite: schema 1, and then each migration, so old and new files end alike.
constexpr const char* kSqliteSchema = R"sql(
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

constexpr const char* kSqliteMigrations[] = {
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
    // 3 -> 4: jobs held by leases: a job's owner and until when, the fence of its latest claim,
    // how often it was claimed, a cancel asked of its owner, the progress its owner reports and
    // how many results were stored for it; the index claims search.
    R"sql(
ALTER TABLE jobs ADD COLUMN owner TEXT;
ALTER TABLE jobs ADD COLUMN lease_until REAL NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN fence INTEGER NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN attempts INTEGER NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN cancel_requested INTEGER NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN progress TEXT;
ALTER TABLE jobs ADD COLUMN finishes INTEGER NOT NULL DEFAULT 0;
CREATE INDEX jobs_open ON jobs(state, created);
)sql",
    // 4 -> 5: an assembly's maneuvers offered to every server: where each starts, who plans it
    // (owner, lease, fence as jobs') and its result once planned elsewhere.
    R"sql(
CREATE TABLE assembly_maneuvers(assembly TEXT NOT NULL, idx INTEGER NOT NULL,
  start BLOB NOT NULL, goal BLOB, state TEXT NOT NULL, owner TEXT,
  lease_until REAL NOT NULL DEFAULT 0,
  fence INTEGER NOT NULL DEFAULT 0, result BLOB, created REAL NOT NULL,
  PRIMARY KEY(assembly, idx));
CREATE INDEX assembly_maneuvers_open ON assembly_maneuvers(state, created);
)sql",
};

// PostgreSQL: the same tables, from schema 3 (there is no older PostgreSQL database), texts as TEXT
// (JSON as written, so rows read alike on both engines), blobs as BYTEA.
constexpr const char* kPostgresSchema = R"sql(
CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS robots(id TEXT PRIMARY KEY, dof BIGINT NOT NULL,
  created DOUBLE PRECISION NOT NULL, source TEXT, job TEXT, fit TEXT, fit_error TEXT);
CREATE TABLE IF NOT EXISTS meshes(hash TEXT PRIMARY KEY, triangles BIGINT NOT NULL,
  data BYTEA NOT NULL);
CREATE TABLE IF NOT EXISTS mesh_sources(source TEXT PRIMARY KEY,
  mesh TEXT NOT NULL REFERENCES meshes(hash));
CREATE TABLE IF NOT EXISTS scenes(id TEXT PRIMARY KEY, robot TEXT NOT NULL,
  latest BIGINT NOT NULL, created DOUBLE PRECISION NOT NULL);
CREATE TABLE IF NOT EXISTS scene_revisions(scene TEXT NOT NULL REFERENCES scenes(id),
  revision BIGINT NOT NULL, field TEXT NOT NULL, created DOUBLE PRECISION NOT NULL,
  PRIMARY KEY(scene, revision));
CREATE TABLE IF NOT EXISTS revision_objects(scene TEXT NOT NULL, revision BIGINT NOT NULL,
  position BIGINT NOT NULL, object TEXT NOT NULL, mesh TEXT NOT NULL REFERENCES meshes(hash),
  frame TEXT NOT NULL, PRIMARY KEY(scene, revision, object),
  FOREIGN KEY(scene, revision) REFERENCES scene_revisions(scene, revision));
CREATE TABLE IF NOT EXISTS plans(id TEXT NOT NULL, revision BIGINT NOT NULL,
  robot TEXT NOT NULL, scene TEXT, scene_revision BIGINT NOT NULL, status TEXT NOT NULL,
  request TEXT NOT NULL, result TEXT, trajectory BYTEA, created DOUBLE PRECISION NOT NULL,
  updated DOUBLE PRECISION NOT NULL, optimized TEXT, PRIMARY KEY(id, revision));
CREATE TABLE IF NOT EXISTS assemblies(id TEXT PRIMARY KEY, status TEXT NOT NULL,
  request TEXT NOT NULL, result TEXT, created DOUBLE PRECISION NOT NULL,
  updated DOUBLE PRECISION NOT NULL);
CREATE TABLE IF NOT EXISTS jobs(id TEXT PRIMARY KEY, kind TEXT NOT NULL, target TEXT NOT NULL,
  state TEXT NOT NULL, error TEXT, created DOUBLE PRECISION NOT NULL,
  updated DOUBLE PRECISION NOT NULL);
CREATE TABLE IF NOT EXISTS executions(id TEXT PRIMARY KEY, plan TEXT NOT NULL,
  state TEXT NOT NULL, created DOUBLE PRECISION NOT NULL, updated DOUBLE PRECISION NOT NULL);
CREATE TABLE IF NOT EXISTS execution_measurements(
  execution TEXT NOT NULL REFERENCES executions(id), batch BIGINT NOT NULL,
  measurements TEXT NOT NULL, created DOUBLE PRECISION NOT NULL, PRIMARY KEY(execution, batch));
CREATE TABLE IF NOT EXISTS execution_remainders(
  execution TEXT NOT NULL REFERENCES executions(id), revision BIGINT NOT NULL,
  batch BIGINT NOT NULL, start_s DOUBLE PRECISION NOT NULL,
  start_gp_s DOUBLE PRECISION NOT NULL, trajectory BYTEA NOT NULL, report TEXT NOT NULL,
  created DOUBLE PRECISION NOT NULL, PRIMARY KEY(execution, revision));
)sql";

constexpr const char* kPostgresMigrations[] = {
    // 3 -> 4: as SQLite's.
    R"sql(
ALTER TABLE jobs ADD COLUMN owner TEXT;
ALTER TABLE jobs ADD COLUMN lease_until DOUBLE PRECISION NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN fence BIGINT NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN attempts BIGINT NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN cancel_requested BIGINT NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN progress TEXT;
ALTER TABLE jobs ADD COLUMN finishes BIGINT NOT NULL DEFAULT 0;
CREATE INDEX jobs_open ON jobs(state, created);
)sql",
    // 4 -> 5: as SQLite's.
    R"sql(
CREATE TABLE assembly_maneuvers(assembly TEXT NOT NULL, idx BIGINT NOT NULL,
  start BYTEA NOT NULL, goal BYTEA, state TEXT NOT NULL, owner TEXT,
  lease_until DOUBLE PRECISION NOT NULL DEFAULT 0, fence BIGINT NOT NULL DEFAULT 0, result BYTEA,
  created DOUBLE PRECISION NOT NULL, PRIMARY KEY(assembly, idx));
CREATE INDEX assembly_maneuvers_open ON assembly_maneuvers(state, created);
)sql",
};

constexpr SchemaHistory kSqliteHistory{kSqliteSchema, 1, kSqliteMigrations};
constexpr SchemaHistory kPostgresHistory{kPostgresSchema, 3, kPostgresMigrations};
static_assert(kSqliteHistory.first + std::size(kSqliteMigrations) == kSchemaVersion);
static_assert(kPostgresHistory.first + std::size(kPostgresMigrations) == kSchemaVersion);

double now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string dump(const json& value) {
  return value.dump(-1, ' ', false, json::error_handler_t::replace);
}

// A statement on the connection of the call; binds are 1-based, columns 0-based.
struct Statement {
  Statement(sql::Connection& connection, std::string_view sql) : query(connection.prepare(sql)) {}

  Statement& bind(int i, const std::string& text) {
    query->bindText(i, text);
    return *this;
  }
  Statement& bind(int i, const char* text) { return bind(i, std::string(text)); }
  Statement& bind(int i, long long value) {
    query->bindInteger(i, value);
    return *this;
  }
  Statement& bind(int i, int value) { return bind(i, static_cast<long long>(value)); }
  Statement& bind(int i, std::size_t value) { return bind(i, static_cast<long long>(value)); }
  Statement& bind(int i, double value) {
    query->bindReal(i, value);
    return *this;
  }
  Statement& bindBlob(int i, const std::string& bytes) {
    query->bindBlob(i, bytes);
    return *this;
  }
  Statement& bind(int i, JobState state) { return bind(i, toString(state)); }
  Statement& bind(int i, JobKind kind) { return bind(i, toString(kind)); }
  Statement& bind(int i, ExecutionState state) { return bind(i, toString(state)); }
  Statement& bindNull(int i) {
    query->bindNull(i);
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
  bool step() { return query->step(); }
  /// Rows changed, once run.
  long long changes() { return query->changes(); }
  void run() {
    while (step()) {
    }
  }

  std::string text(int column) const { return query->text(column); }
  std::string blob(int column) const { return query->text(column); }
  long long integer(int column) const { return query->integer(column); }
  int int32(int column) const { return static_cast<int>(integer(column)); }
  double real(int column) const { return query->real(column); }
  json jsonColumn(int column) const {
    if (query->isNull(column)) return nullptr;
    return json::parse(text(column));
  }

  /// A state column: a text no server wrote is a StoreError.
  template <typename Enum>
  Enum state(int column, std::optional<Enum> (*parse)(std::string_view)) const {
    const std::string spelled = text(column);
    const std::optional<Enum> value = parse(spelled);
    if (!value) throw StoreError("database: unknown state or kind '" + spelled + "'");
    return *value;
  }

  std::unique_ptr<sql::Query> query;
};

// The one row reader: the rows of `sql` with `key` bound to its one parameter, each read by
// `read(const Statement&)`.
template <typename Read>
auto selectAll(sql::Connection& db, std::string_view sql, const std::string& key, Read read) {
  Statement select(db, sql);
  select.bind(1, key);
  std::vector<std::invoke_result_t<Read, const Statement&>> rows;
  while (select.step()) rows.push_back(read(std::as_const(select)));
  return rows;
}

// The first row, or nothing.
template <typename Read>
auto selectOne(sql::Connection& db, std::string_view sql, const std::string& key, Read read)
    -> std::optional<std::invoke_result_t<Read, const Statement&>> {
  Statement select(db, sql);
  select.bind(1, key);
  if (!select.step()) return std::nullopt;
  return read(std::as_const(select));
}

// BEGIN ... COMMIT on one connection; rolled back unless committed.
class Transaction {
 public:
  explicit Transaction(sql::Connection& db) : db_(db) { db_.begin(); }
  ~Transaction() {
    if (!committed_) db_.rollback();
  }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit() {
    db_.commit();
    committed_ = true;
  }

 private:
  sql::Connection& db_;
  bool committed_ = false;
};

constexpr std::string_view kSqlitePrefix = "sqlite:";

bool isPostgres(const std::string& location) {
  return location.rfind("postgresql://", 0) == 0 || location.rfind("postgres://", 0) == 0;
}

std::unique_ptr<sql::Connection> connect(const std::string& location) {
  if (isPostgres(location)) return sql::openPostgres(location);
  if (location.rfind(kSqlitePrefix, 0) == 0) {
    return sql::openSqlite(location.substr(kSqlitePrefix.size()));
  }
  throw StoreError("store '" + location +
                   "': expected sqlite:PATH or a postgresql:// connection URI");
}

// Creates the tables or migrates them to kSchemaVersion, in one transaction (on PostgreSQL under
// an advisory lock, so that replicas starting together do it once).
void prepareSchema(sql::Connection& db, const std::string& shown) {
  const SchemaHistory& history =
      db.engine() == sql::Engine::kSqlite ? kSqliteHistory : kPostgresHistory;
  Transaction transaction(db);
  if (db.engine() == sql::Engine::kPostgres)
    Statement(db, "SELECT pg_advisory_xact_lock(3630)").run();
  db.exec(history.initial);
  int schema = history.first;
  {
    Statement version(db, "SELECT value FROM meta WHERE key = 'schema'");
    if (version.step()) {
      schema = std::atoi(version.text(0).c_str());
      if (schema < history.first || schema > kSchemaVersion) {
        throw StoreError("database '" + shown + "' has schema " + version.text(0) +
                         ", this server reads schemas " + std::to_string(history.first) + " to " +
                         std::to_string(kSchemaVersion));
      }
    } else {
      Statement(db, "INSERT INTO meta(key, value) VALUES ('schema', ?)")
          .bind(1, std::to_string(history.first))
          .run();
    }
  }
  for (; schema < kSchemaVersion; ++schema) {
    db.exec(history.migrations[static_cast<std::size_t>(schema - history.first)]);
  }
  Statement(db, "UPDATE meta SET value = ? WHERE key = 'schema'")
      .bind(1, std::to_string(kSchemaVersion))
      .run();
  transaction.commit();
}

void insertMeshes(sql::Connection& db, const std::vector<NewMesh>& meshes) {
  for (const NewMesh& mesh : meshes) {
    Statement(db,
              "INSERT INTO meshes(hash, triangles, data) VALUES (?, ?, ?) ON CONFLICT DO NOTHING")
        .bind(1, mesh.hash)
        .bind(2, mesh.triangles)
        .bindBlob(3, mesh.data)
        .run();
  }
}

void insertPlan(sql::Connection& db, const StoredPlan& plan) {
  const double t = now();
  Statement insert(db,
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

void insertRemainder(sql::Connection& db, const std::string& execution,
                     const StoredRemainder& remainder) {
  Statement(db,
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

// A new job; held by job.owner (its lease from now) when it names one.
void insertJob(sql::Connection& db, const StoredJob& job, double lease_s) {
  const double t = now();
  Statement insert(db,
                   "INSERT INTO jobs(id, kind, target, state, error, created, updated, owner, "
                   "lease_until, fence, attempts) VALUES (?, ?, ?, ?, NULL, ?, ?, ?, ?, ?, ?)");
  insert.bind(1, job.id)
      .bind(2, job.kind)
      .bind(3, job.target)
      .bind(4, job.state)
      .bind(5, t)
      .bind(6, t)
      .bindTextOrNull(7, job.owner)
      .bind(8, job.owner.empty() ? 0.0 : t + lease_s)
      .bind(9, job.fence)
      .bind(10, job.owner.empty() ? 0 : 1)
      .run();
}

constexpr const char* kOpen = "state IN ('queued', 'running')";

// For the soft state (leases, progress) on PostgreSQL: the transaction commits without waiting
// for its WAL to reach the disk. Losing the last of them to a crash of the database only makes a
// lease expire early (fencing keeps the results right) or a progress report older.
void relaxCommit(sql::Connection& db) {
  if (db.engine() == sql::Engine::kPostgres) db.exec("SET LOCAL synchronous_commit TO OFF");
}

// The job's state (and error) by the holder of its fence, while it is unfinished; a final state
// counts a result stored. @throws StoreFenced when the fence is stale or the job has finished.
void writeJobState(sql::Connection& db, const StoredJob& job, JobState state, const json& error) {
  Statement update(db, std::string("UPDATE jobs SET state = ?, error = ?, updated = ?, "
                                   "finishes = finishes + ? WHERE id = ? AND fence = ? AND ") +
                           kOpen);
  update.bind(1, state)
      .bindNullable(2, error)
      .bind(3, now())
      .bind(4, isFinished(state) ? 1 : 0)
      .bind(5, job.id)
      .bind(6, job.fence)
      .run();
  if (update.changes() == 0) {
    throw StoreFenced("job '" + job.id + "' is no longer held with fence " +
                      std::to_string(job.fence) + ": another server claimed it, or it finished");
  }
}

constexpr const char* kJobColumns =
    "id, kind, target, state, error, owner, fence, attempts, cancel_requested, progress, finishes";

StoredJob jobRow(const Statement& row) {
  StoredJob job;
  job.id = row.text(0);
  job.kind = row.state(1, &jobKindFromString);
  job.target = row.text(2);
  job.state = row.state(3, &jobStateFromString);
  job.error = row.jsonColumn(4);
  job.owner = row.text(5);
  job.fence = row.integer(6);
  job.attempts = row.int32(7);
  job.cancel_requested = row.integer(8) != 0;
  job.progress = row.jsonColumn(9);
  job.finishes = row.int32(10);
  return job;
}

}  // namespace

std::string storeLocationShown(const std::string& location) {
  return isPostgres(location) ? sql::redactedConninfo(location) : location;
}

// A connection lent to one call; back to the pool when the call ends.
class Store::Lease {
 public:
  explicit Lease(Store& store) : store_(store), connection_(store.take()) {}
  ~Lease() { store_.give(std::move(connection_)); }
  Lease(const Lease&) = delete;
  Lease& operator=(const Lease&) = delete;
  sql::Connection& operator*() { return *connection_; }

 private:
  Store& store_;
  std::unique_ptr<sql::Connection> connection_;
};

Store::Store(const std::string& location, int connections, double lease_s)
    : location_(location),
      capacity_(isPostgres(location) ? std::max(1, connections) : 1),
      shared_(isPostgres(location)),
      lease_s_(lease_s) {
  std::unique_ptr<sql::Connection> first = connect(location_);
  prepareSchema(*first, storeLocationShown(location_));
  idle_.push_back(std::move(first));
  open_ = 1;
}

Store::~Store() = default;

std::unique_ptr<sql::Connection> Store::take() {
  std::unique_lock lock(pool_mutex_);
  pool_free_.wait(lock, [&] { return !idle_.empty() || open_ < capacity_; });
  if (!idle_.empty()) {
    std::unique_ptr<sql::Connection> connection = std::move(idle_.back());
    idle_.pop_back();
    return connection;
  }
  ++open_;
  lock.unlock();
  try {
    return connect(location_);
  } catch (...) {
    lock.lock();
    --open_;
    pool_free_.notify_one();
    throw;
  }
}

void Store::give(std::unique_ptr<sql::Connection> connection) {
  {
    const std::lock_guard lock(pool_mutex_);
    idle_.push_back(std::move(connection));
  }
  pool_free_.notify_one();
}

namespace {

constexpr const char* kRobotColumns = "id, dof, source, job, fit, fit_error";

StoredRobot robotRow(const Statement& row) {
  return {row.text(0), row.int32(1),      row.jsonColumn(2),
          row.text(3), row.jsonColumn(4), row.jsonColumn(5)};
}

}  // namespace

std::optional<std::pair<std::string, std::size_t>> Store::meshOfSource(const std::string& source) {
  Lease db(*this);
  return selectOne(*db,
                   "SELECT m.hash, m.triangles FROM mesh_sources s JOIN meshes m "
                   "ON m.hash = s.mesh WHERE s.source = ?",
                   source, [](const Statement& row) {
                     return std::make_pair(row.text(0), static_cast<std::size_t>(row.integer(1)));
                   });
}

void Store::createRobot(const StoredRobot& robot, const std::vector<NewMesh>& meshes,
                        const std::vector<std::pair<std::string, std::string>>& sources,
                        const StoredJob& job) {
  Lease db(*this);
  Transaction transaction(*db);
  {
    Statement exists(*db, "SELECT 1 FROM robots WHERE id = ?");
    exists.bind(1, robot.id);
    if (exists.step()) throw StoreConflict("robot '" + robot.id + "' exists");
  }
  insertMeshes(*db, meshes);
  for (const auto& [source, mesh] : sources) {
    Statement(*db, "INSERT INTO mesh_sources(source, mesh) VALUES (?, ?) ON CONFLICT DO NOTHING")
        .bind(1, source)
        .bind(2, mesh)
        .run();
  }
  Statement(*db,
            "INSERT INTO robots(id, dof, created, source, job, fit, fit_error) "
            "VALUES (?, ?, ?, ?, ?, NULL, NULL)")
      .bind(1, robot.id)
      .bind(2, robot.dof)
      .bind(3, now())
      .bind(4, dump(robot.source))
      .bind(5, job.id)
      .run();
  insertJob(*db, job, lease_s_);
  transaction.commit();
}

void Store::refitRobot(const std::string& id, const StoredJob& job) {
  Lease db(*this);
  Transaction transaction(*db);
  Statement(*db, "UPDATE robots SET job = ?, fit = NULL, fit_error = NULL WHERE id = ?")
      .bind(1, job.id)
      .bind(2, id)
      .run();
  insertJob(*db, job, lease_s_);
  transaction.commit();
}

void Store::finishRobotFit(const std::string& id, const StoredJob& job, JobState state,
                           const json& fit, const json& error) {
  Lease db(*this);
  Transaction transaction(*db);
  writeJobState(*db, job, state, error);
  Statement(*db, "UPDATE robots SET fit = ?, fit_error = ? WHERE id = ? AND job = ?")
      .bindNullable(1, fit)
      .bindNullable(2, error)
      .bind(3, id)
      .bind(4, job.id)
      .run();
  transaction.commit();
}

std::optional<StoredRobot> Store::robot(const std::string& id) {
  Lease db(*this);
  return selectOne(*db,
                   (std::string("SELECT ") + kRobotColumns + " FROM robots WHERE id = ?").c_str(),
                   id, robotRow);
}

std::vector<StoredRobot> Store::uploadedRobots() {
  Lease db(*this);
  Statement select(*db, (std::string("SELECT ") + kRobotColumns +
                         " FROM robots WHERE source IS NOT NULL "
                         "ORDER BY id")
                            .c_str());
  std::vector<StoredRobot> robots;
  while (select.step()) robots.push_back(robotRow(select));
  return robots;
}

void Store::deleteRobot(const std::string& id) {
  Lease db(*this);
  Transaction transaction(*db);
  // What a stored scene or plan refers to stays: their answers and executions rebuild on it.
  for (const char* table : {"scenes", "plans"}) {
    Statement used(
        *db,
        (std::string("SELECT id FROM ") + table + " WHERE robot = ? ORDER BY id LIMIT 1").c_str());
    used.bind(1, id);
    if (used.step()) {
      throw StoreConflict("robot '" + id + "' is used by " +
                          (std::string(table) == "scenes" ? "scene '" : "plan '") + used.text(0) +
                          "'");
    }
  }
  Statement(*db, "DELETE FROM robots WHERE id = ? AND source IS NOT NULL").bind(1, id).run();
  transaction.commit();
}

void Store::putRobot(const std::string& id, int dof) {
  Lease db(*this);
  Transaction transaction(*db);
  Statement(*db, "INSERT INTO robots(id, dof, created) VALUES (?, ?, ?) ON CONFLICT DO NOTHING")
      .bind(1, id)
      .bind(2, dof)
      .bind(3, now())
      .run();
  transaction.commit();
}

std::vector<StoredJob> Store::failInterruptedJobs(const json& error) {
  Lease db(*this);
  Transaction transaction(*db);
  std::vector<StoredJob> interrupted;
  {
    Statement select(*db, "SELECT id, kind, target FROM jobs WHERE state IN (?, ?)");
    select.bind(1, JobState::kQueued).bind(2, JobState::kRunning);
    while (select.step()) {
      interrupted.push_back({select.text(0), select.state(1, &jobKindFromString), select.text(2),
                             JobState::kFailed, error});
    }
  }
  const double t = now();
  Statement(*db,
            "UPDATE jobs SET state = ?, error = ?, updated = ?, finishes = finishes + 1, "
            "owner = NULL WHERE state IN (?, ?)")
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
    Statement(*db, sql)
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
  Lease db(*this);
  return selectOne(*db, "SELECT 1 FROM meshes WHERE hash = ?", hash,
                   [](const Statement&) { return true; })
      .has_value();
}

std::string Store::mesh(const std::string& hash) {
  Lease db(*this);
  std::optional<std::string> data = selectOne(*db, "SELECT data FROM meshes WHERE hash = ?", hash,
                                              [](const Statement& row) { return row.blob(0); });
  if (!data) throw StoreError("mesh " + hash + " is not stored");
  return std::move(*data);
}

void Store::putSceneRevision(const SceneRevision& revision, const std::vector<NewMesh>& meshes) {
  Lease db(*this);
  Transaction transaction(*db);
  const double t = now();
  {
    Statement latest(*db, "SELECT latest FROM scenes WHERE id = ?");
    latest.bind(1, revision.scene);
    const bool exists = latest.step();
    if (revision.revision == 1 ? exists : (!exists || latest.integer(0) != revision.revision - 1)) {
      throw StoreConflict("scene '" + revision.scene + "' changed meanwhile");
    }
  }
  if (revision.revision == 1) {
    Statement(*db, "INSERT INTO scenes(id, robot, latest, created) VALUES (?, ?, 1, ?)")
        .bind(1, revision.scene)
        .bind(2, revision.robot)
        .bind(3, t)
        .run();
  } else {
    Statement(*db, "UPDATE scenes SET latest = ? WHERE id = ?")
        .bind(1, revision.revision)
        .bind(2, revision.scene)
        .run();
  }
  insertMeshes(*db, meshes);
  Statement(*db, "INSERT INTO scene_revisions(scene, revision, field, created) VALUES (?, ?, ?, ?)")
      .bind(1, revision.scene)
      .bind(2, revision.revision)
      .bind(3, dump(revision.field))
      .bind(4, t)
      .run();
  int position = 0;
  for (const StoredObject& object : revision.objects) {
    Statement(*db,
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
  Lease db(*this);
  std::optional<SceneRevision> out = selectOne(
      *db, "SELECT robot, latest FROM scenes WHERE id = ?", id, [&](const Statement& row) {
        SceneRevision scene;
        scene.scene = id;
        scene.robot = row.text(0);
        scene.latest = row.int32(1);
        scene.revision = revision == 0 ? scene.latest : revision;
        return scene;
      });
  if (!out) return std::nullopt;
  Statement field(*db, "SELECT field FROM scene_revisions WHERE scene = ? AND revision = ?");
  field.bind(1, id).bind(2, out->revision);
  if (!field.step()) return std::nullopt;
  out->field = field.jsonColumn(0);
  Statement objects(*db,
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
  Lease db(*this);
  std::vector<SceneListing> out;
  Statement select(*db, "SELECT id, robot, latest FROM scenes ORDER BY created, id");
  while (select.step()) out.push_back({select.text(0), select.text(1), select.int32(2)});
  return out;
}

void Store::createPlan(const StoredPlan& plan, const StoredJob& job) {
  Lease db(*this);
  Transaction transaction(*db);
  insertPlan(*db, plan);
  insertJob(*db, job, lease_s_);
  transaction.commit();
}

void Store::createAssembly(const StoredAssembly& assembly, const StoredJob& job) {
  Lease db(*this);
  Transaction transaction(*db);
  const double t = now();
  Statement(*db,
            "INSERT INTO assemblies(id, status, request, result, created, updated) "
            "VALUES (?, ?, ?, NULL, ?, ?)")
      .bind(1, assembly.id)
      .bind(2, assembly.status)
      .bind(3, dump(assembly.request))
      .bind(4, t)
      .bind(5, t)
      .run();
  insertJob(*db, job, lease_s_);
  transaction.commit();
}

void Store::startJob(const StoredJob& job) {
  Lease db(*this);
  Transaction transaction(*db);
  writeJobState(*db, job, JobState::kRunning, nullptr);
  if (job.kind != JobKind::kRobot) {  // a robot's state follows from its fit and job
    const char* sql = job.kind == JobKind::kPlan
                          ? "UPDATE plans SET status = ?, updated = ? WHERE id = ?"
                          : "UPDATE assemblies SET status = ?, updated = ? WHERE id = ?";
    Statement(*db, sql).bind(1, JobState::kRunning).bind(2, now()).bind(3, job.target).run();
  }
  transaction.commit();
}

void Store::finishPlan(const StoredPlan& plan, const StoredJob& job, const json& error) {
  Lease db(*this);
  Transaction transaction(*db);
  writeJobState(*db, job, plan.status, error);
  Statement update(*db,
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
  transaction.commit();
}

void Store::finishAssembly(const StoredAssembly& assembly, const std::vector<StoredPlan>& plans,
                           const StoredJob& job, const json& error) {
  Lease db(*this);
  Transaction transaction(*db);
  writeJobState(*db, job, assembly.status, error);
  Statement(*db, "UPDATE assemblies SET status = ?, result = ?, updated = ? WHERE id = ?")
      .bind(1, assembly.status)
      .bindNullable(2, assembly.result)
      .bind(3, now())
      .bind(4, assembly.id)
      .run();
  for (const StoredPlan& plan : plans) insertPlan(*db, plan);
  Statement(*db, "DELETE FROM assembly_maneuvers WHERE assembly = ?").bind(1, assembly.id).run();
  transaction.commit();
}

std::optional<StoredPlan> Store::plan(const std::string& id) {
  Lease db(*this);
  return selectOne(
      *db,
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
  Lease db(*this);
  return selectOne(*db, "SELECT status, request, result FROM assemblies WHERE id = ?", id,
                   [&](const Statement& row) {
                     return StoredAssembly{id, row.state(0, &jobStateFromString), row.jsonColumn(1),
                                           row.jsonColumn(2)};
                   });
}

std::optional<StoredJob> Store::job(const std::string& id) {
  Lease db(*this);
  return selectOne(*db, std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?", id,
                   jobRow);
}

std::optional<StoredJob> Store::claimJob(const std::string& owner, const std::string& id) {
  Lease db(*this);
  Transaction transaction(*db);
  const double t = now();
  // The oldest claimable job, locked; on PostgreSQL others' claims skip it rather than wait.
  std::string select = std::string("SELECT id FROM jobs WHERE ") + kOpen +
                       " AND (owner IS NULL OR lease_until < ?)" +
                       (id.empty() ? "" : " AND id = ?") + " ORDER BY created, id LIMIT 1";
  if ((*db).engine() == sql::Engine::kPostgres) select += " FOR UPDATE SKIP LOCKED";
  Statement find(*db, select);
  find.bind(1, t);
  if (!id.empty()) find.bind(2, id);
  if (!find.step()) return std::nullopt;
  const std::string claimed = find.text(0);
  Statement(*db,
            "UPDATE jobs SET owner = ?, lease_until = ?, fence = fence + 1, "
            "attempts = attempts + 1, updated = ? WHERE id = ?")
      .bind(1, owner)
      .bind(2, t + lease_s_)
      .bind(3, t)
      .bind(4, claimed)
      .run();
  std::optional<StoredJob> job = selectOne(
      *db, std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?", claimed, jobRow);
  transaction.commit();
  return job;
}

LeaseRenewal Store::renewLeases(const std::string& owner,
                                const std::vector<std::pair<std::string, long long>>& held) {
  Lease db(*this);
  Transaction transaction(*db);
  relaxCommit(*db);
  const double until = now() + lease_s_;
  LeaseRenewal out;
  // Only the jobs it runs: one it gave up (its result could not be stored) lapses and is
  // claimed again.
  for (const auto& [id, fence] : held) {
    Statement renew(*db, std::string("UPDATE jobs SET lease_until = ? WHERE id = ? AND "
                                     "owner = ? AND fence = ? AND ") +
                             kOpen);
    renew.bind(1, until).bind(2, id).bind(3, owner).bind(4, fence).run();
    if (renew.changes() == 0) {
      out.lost.push_back(id);
      continue;
    }
    Statement cancel(*db, "SELECT cancel_requested FROM jobs WHERE id = ?");
    cancel.bind(1, id);
    if (cancel.step() && cancel.integer(0) != 0) out.cancel_requested.push_back(id);
  }
  transaction.commit();
  return out;
}

void Store::setJobProgress(const StoredJob& job, const json& progress) {
  Lease db(*this);
  Transaction transaction(*db);
  relaxCommit(*db);
  Statement(*db,
            std::string("UPDATE jobs SET progress = ? WHERE id = ? AND fence = ? AND ") + kOpen)
      .bind(1, dump(progress))
      .bind(2, job.id)
      .bind(3, job.fence)
      .run();
  transaction.commit();
}

std::optional<StoredJob> Store::requestCancel(const std::string& id) {
  Lease db(*this);
  Transaction transaction(*db);
  Statement(*db, std::string("UPDATE jobs SET cancel_requested = 1 WHERE id = ? AND ") + kOpen)
      .bind(1, id)
      .run();
  std::optional<StoredJob> job =
      selectOne(*db, std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?", id, jobRow);
  transaction.commit();
  return job;
}

void Store::releaseJob(const StoredJob& job) {
  Lease db(*this);
  Statement(*db, std::string("UPDATE jobs SET owner = NULL, lease_until = 0, fence = fence + 1, "
                             "attempts = attempts - 1 WHERE id = ? AND fence = ? AND ") +
                     kOpen)
      .bind(1, job.id)
      .bind(2, job.fence)
      .run();
}

namespace {

// A held maneuver's lease when its holder is the assembly's owner: the assembly job's lease
// covers it (another owner offers it again).
constexpr double kOwnersLease = 1e18;

}  // namespace

void Store::offerManeuver(const std::string& assembly, std::size_t index, const std::string& start,
                          const std::string& goal, const std::string& owner) {
  Lease db(*this);
  Statement offer(
      *db,
      "INSERT INTO assembly_maneuvers(assembly, idx, start, goal, state, owner, "
      "lease_until, fence, result, created) VALUES (?, ?, ?, ?, 'open', ?, ?, 1, NULL, ?) "
      "ON CONFLICT(assembly, idx) DO UPDATE SET start = excluded.start, "
      "goal = excluded.goal, state = 'open', owner = excluded.owner, "
      "lease_until = excluded.lease_until, fence = assembly_maneuvers.fence + 1, "
      "result = NULL");
  offer.bind(1, assembly).bind(2, static_cast<long long>(index)).bindBlob(3, start);
  offer.bindBlobOrNull(4, goal);
  if (owner.empty()) {
    offer.bindNull(5).bind(6, 0.0);
  } else {
    offer.bind(5, owner).bind(6, kOwnersLease);
  }
  offer.bind(7, now()).run();
}

bool Store::takeManeuver(const std::string& assembly, std::size_t index, const std::string& owner) {
  Lease db(*this);
  Statement take(*db,
                 "UPDATE assembly_maneuvers SET owner = ?, lease_until = ?, fence = fence + 1 "
                 "WHERE assembly = ? AND idx = ? AND state = 'open' AND owner IS NULL");
  take.bind(1, owner)
      .bind(2, kOwnersLease)
      .bind(3, assembly)
      .bind(4, static_cast<long long>(index))
      .run();
  return take.changes() == 1;
}

bool Store::reclaimManeuver(const std::string& assembly, std::size_t index,
                            const std::string& owner) {
  Lease db(*this);
  Statement take(*db,
                 "UPDATE assembly_maneuvers SET owner = ?, lease_until = ?, fence = fence + 1, "
                 "state = 'open' WHERE assembly = ? AND idx = ? AND (state = 'failed' OR "
                 "(state = 'open' AND owner IS NOT NULL AND lease_until < ?))");
  take.bind(1, owner)
      .bind(2, kOwnersLease)
      .bind(3, assembly)
      .bind(4, static_cast<long long>(index))
      .bind(5, now())
      .run();
  return take.changes() == 1;
}

std::optional<ClaimedManeuver> Store::claimManeuver(const std::string& owner) {
  Lease db(*this);
  Transaction transaction(*db);
  std::string select =
      "SELECT assembly, idx, goal FROM assembly_maneuvers WHERE state = 'open' AND "
      "owner IS NULL ORDER BY created, idx LIMIT 1";
  if ((*db).engine() == sql::Engine::kPostgres) select += " FOR UPDATE SKIP LOCKED";
  Statement find(*db, select);
  if (!find.step()) return std::nullopt;
  ClaimedManeuver claim{find.text(0), static_cast<std::size_t>(find.integer(1)), 0, find.blob(2)};
  Statement(*db,
            "UPDATE assembly_maneuvers SET owner = ?, lease_until = ?, fence = fence + 1 "
            "WHERE assembly = ? AND idx = ?")
      .bind(1, owner)
      .bind(2, now() + lease_s_)
      .bind(3, claim.assembly)
      .bind(4, static_cast<long long>(claim.index))
      .run();
  Statement fence(*db, "SELECT fence FROM assembly_maneuvers WHERE assembly = ? AND idx = ?");
  fence.bind(1, claim.assembly).bind(2, static_cast<long long>(claim.index));
  if (!fence.step()) return std::nullopt;
  claim.fence = fence.integer(0);
  transaction.commit();
  return claim;
}

std::vector<std::string> Store::maneuverStarts(const std::string& assembly, std::size_t count) {
  Lease db(*this);
  Statement rows(*db,
                 "SELECT idx, start FROM assembly_maneuvers WHERE assembly = ? AND idx < ? "
                 "ORDER BY idx");
  rows.bind(1, assembly).bind(2, static_cast<long long>(count));
  std::vector<std::string> starts;
  while (rows.step()) {
    if (rows.integer(0) != static_cast<long long>(starts.size())) break;
    starts.push_back(rows.blob(1));
  }
  if (starts.size() != count) {
    throw StoreError("assembly '" + assembly + "': the start of maneuver " +
                     std::to_string(starts.size()) + " is not stored");
  }
  return starts;
}

void Store::finishManeuver(const ClaimedManeuver& claim, const std::string& owner,
                           const std::string& result) {
  Lease db(*this);
  Statement finish(*db,
                   "UPDATE assembly_maneuvers SET state = ?, result = ?, owner = ? "
                   "WHERE assembly = ? AND idx = ? AND fence = ? AND owner = ? AND state = 'open'");
  finish.bind(1, std::string(result.empty() ? "failed" : "done")).bindBlobOrNull(2, result);
  if (result.empty()) {
    finish.bindNull(3);
  } else {
    finish.bind(3, owner);
  }
  finish.bind(4, claim.assembly)
      .bind(5, static_cast<long long>(claim.index))
      .bind(6, claim.fence)
      .bind(7, owner)
      .run();
  if (finish.changes() == 0) {
    throw StoreFenced("maneuver " + std::to_string(claim.index) + " of assembly '" +
                      claim.assembly + "' is no longer this server's: result not stored");
  }
}

std::optional<OfferedManeuver> Store::offeredManeuver(const std::string& assembly,
                                                      std::size_t index) {
  Lease db(*this);
  Statement row(*db,
                "SELECT state, owner, lease_until, result FROM assembly_maneuvers "
                "WHERE assembly = ? AND idx = ?");
  row.bind(1, assembly).bind(2, static_cast<long long>(index));
  if (!row.step()) return std::nullopt;
  OfferedManeuver out;
  const std::string state = row.text(0);
  out.state = state == "done"     ? OfferedManeuver::State::kDone
              : state == "failed" ? OfferedManeuver::State::kFailed
                                  : OfferedManeuver::State::kOpen;
  out.owner = row.text(1);
  out.lapsed =
      out.state == OfferedManeuver::State::kOpen && !out.owner.empty() && row.real(2) < now();
  out.result = row.blob(3);
  return out;
}

std::vector<ClaimedManeuver> Store::renewManeuvers(const std::string& owner,
                                                   const std::vector<ClaimedManeuver>& held) {
  Lease db(*this);
  Transaction transaction(*db);
  relaxCommit(*db);
  const double until = now() + lease_s_;
  std::vector<ClaimedManeuver> lost;
  for (const ClaimedManeuver& claim : held) {
    Statement renew(*db,
                    "UPDATE assembly_maneuvers SET lease_until = ? WHERE assembly = ? AND "
                    "idx = ? AND fence = ? AND owner = ? AND state = 'open'");
    renew.bind(1, until)
        .bind(2, claim.assembly)
        .bind(3, static_cast<long long>(claim.index))
        .bind(4, claim.fence)
        .bind(5, owner)
        .run();
    if (renew.changes() == 0) lost.push_back(claim);
  }
  transaction.commit();
  return lost;
}

std::pair<int, int> Store::openJobs() {
  Lease db(*this);
  Statement count(*db,
                  "SELECT coalesce(sum(CASE WHEN state = 'queued' THEN 1 ELSE 0 END), 0), "
                  "coalesce(sum(CASE WHEN state = 'running' THEN 1 ELSE 0 END), 0) FROM jobs "
                  "WHERE state IN ('queued', 'running')");
  if (!count.step()) return {0, 0};
  return {count.int32(0), count.int32(1)};
}

void Store::createExecution(const StoredExecution& execution, const StoredRemainder& first) {
  Lease db(*this);
  Transaction transaction(*db);
  const double t = now();
  Statement(*db, "INSERT INTO executions(id, plan, state, created, updated) VALUES (?, ?, ?, ?, ?)")
      .bind(1, execution.id)
      .bind(2, execution.plan)
      .bind(3, execution.state)
      .bind(4, t)
      .bind(5, t)
      .run();
  insertRemainder(*db, execution.id, first);
  transaction.commit();
}

void Store::addMeasurements(const std::string& execution, int batch, const json& measurements,
                            const std::optional<StoredRemainder>& remainder) {
  Lease db(*this);
  Transaction transaction(*db);
  const double t = now();
  Statement(*db,
            "INSERT INTO execution_measurements(execution, batch, measurements, created) "
            "VALUES (?, ?, ?, ?)")
      .bind(1, execution)
      .bind(2, batch)
      .bind(3, dump(measurements))
      .bind(4, t)
      .run();
  if (remainder) insertRemainder(*db, execution, *remainder);
  Statement(*db, "UPDATE executions SET updated = ? WHERE id = ?")
      .bind(1, t)
      .bind(2, execution)
      .run();
  transaction.commit();
}

void Store::endExecution(const std::string& id) {
  Lease db(*this);
  Statement(*db, "UPDATE executions SET state = ?, updated = ? WHERE id = ?")
      .bind(1, ExecutionState::kEnded)
      .bind(2, now())
      .bind(3, id)
      .run();
}

std::optional<StoredExecution> Store::execution(const std::string& id) {
  Lease db(*this);
  return selectOne(
      *db, "SELECT plan, state FROM executions WHERE id = ?", id, [&](const Statement& row) {
        return StoredExecution{id, row.text(0), row.state(1, &executionStateFromString)};
      });
}

std::optional<std::pair<ExecutionState, int>> Store::executionProgress(const std::string& id) {
  Lease db(*this);
  return selectOne(*db,
                   "SELECT state, (SELECT count(*) FROM execution_measurements WHERE execution = "
                   "executions.id) FROM executions WHERE id = ?",
                   id, [](const Statement& row) {
                     return std::make_pair(row.state(0, &executionStateFromString), row.int32(1));
                   });
}

std::vector<json> Store::measurementBatches(const std::string& execution) {
  Lease db(*this);
  return selectAll(*db,
                   "SELECT measurements FROM execution_measurements WHERE execution = ? "
                   "ORDER BY batch",
                   execution, [](const Statement& row) { return row.jsonColumn(0); });
}

std::optional<StoredRemainder> Store::latestRemainder(const std::string& execution) {
  Lease db(*this);
  return selectOne(*db,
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
