// sql::Connection on PostgreSQL through libpq (sql.hpp). Parameters go in binary (texts as their
// bytes, integers as int8, reals as float8, blobs as bytea) and rows come back binary, so that
// blobs travel as bytes, not as hex.

#include "sql.hpp"

#include <libpq-fe.h>

#include <bit>
#include <cstring>
#include <functional>
#include <vector>

namespace cast::server::sql {

namespace {

// The type OIDs of pg_type that the store binds and reads.
constexpr Oid kBool = 16, kBytea = 17, kInt8 = 20, kInt2 = 21, kInt4 = 23, kText = 25,
              kFloat4 = 700, kFloat8 = 701;

std::uint64_t fromBigEndian(const char* p, int bytes) {
  std::uint64_t value = 0;
  for (int i = 0; i < bytes; ++i) value = (value << 8) | static_cast<unsigned char>(p[i]);
  return value;
}

std::string toBigEndian(std::uint64_t value) {
  std::string out(8, '\0');
  for (int i = 7; i >= 0; --i, value >>= 8) out[static_cast<std::size_t>(i)] = char(value & 0xff);
  return out;
}

// `?` outside quoted literals and identifiers becomes $1, $2, ... in order.
std::string numberedParameters(std::string_view sql) {
  std::string out;
  out.reserve(sql.size() + 16);
  int next = 0;
  char quote = 0;
  for (const char c : sql) {
    if (quote != 0) {
      if (c == quote) quote = 0;
    } else if (c == '\'' || c == '"') {
      quote = c;
    } else if (c == '?') {
      out += '$';
      out += std::to_string(++next);
      continue;
    }
    out += c;
  }
  return out;
}

// Whether a failed statement failed because the connection is gone: an error libpq made itself
// (no SQLSTATE: the server closed the connection, a write to it failed), class 08, the server
// shutting down or starting (57P01-57P03), or a connection no longer good.
bool connectionLost(PGconn* conn, const PGresult* result) {
  const char* state = result ? PQresultErrorField(result, PG_DIAG_SQLSTATE) : nullptr;
  const std::string code = state ? state : "";
  return code.empty() || code.rfind("08", 0) == 0 || code == "57P01" || code == "57P02" ||
         code == "57P03" || PQstatus(conn) == CONNECTION_BAD;
}

// Why a statement failed, as the store's error types: a disk full (53100) is StoreFull, a unique
// key taken (23505) StoreConflict, a connection gone StoreUnavailable.
[[noreturn]] void fail(PGconn* conn, const PGresult* result, const std::string& what) {
  const char* state = result ? PQresultErrorField(result, PG_DIAG_SQLSTATE) : nullptr;
  const std::string code = state ? state : "";
  std::string why = result ? PQresultErrorMessage(result) : "";
  if (why.empty()) why = PQerrorMessage(conn);
  while (!why.empty() && (why.back() == '\n' || why.back() == ' ')) why.pop_back();
  const std::string message = "database " + what + ": " + why;
  if (code == "53100") throw StoreFull(message);
  if (code == "23505") throw StoreConflict(message);
  if (connectionLost(conn, result)) throw StoreUnavailable(message);
  throw StoreError(message);
}

struct ResultDeleter {
  void operator()(PGresult* result) const { PQclear(result); }
};
using Result = std::unique_ptr<PGresult, ResultDeleter>;

class PostgresConnection;

// Runs `send` on the connection and checks its result; see PostgresConnection::run.
Result runOn(PostgresConnection& connection, const std::function<PGresult*(PGconn*)>& send,
             const char* what);

class PostgresQuery final : public Query {
 public:
  PostgresQuery(PostgresConnection& connection, std::string_view sql)
      : connection_(connection), sql_(numberedParameters(sql)) {}

  Query& bindText(int i, std::string_view text) override {
    return set(i, kText, std::string(text));
  }
  Query& bindBlob(int i, std::string_view bytes) override {
    return set(i, kBytea, std::string(bytes));
  }
  Query& bindInteger(int i, std::int64_t value) override {
    return set(i, kInt8, toBigEndian(static_cast<std::uint64_t>(value)));
  }
  Query& bindReal(int i, double value) override {
    return set(i, kFloat8, toBigEndian(std::bit_cast<std::uint64_t>(value)));
  }
  Query& bindNull(int i) override {
    slot(i);
    params_[static_cast<std::size_t>(i - 1)] = Param{};
    return *this;
  }

  bool step() override {
    if (!result_) run();
    return ++row_ < PQntuples(result_.get());
  }
  std::int64_t changes() override {
    if (!result_) run();
    const char* tuples = PQcmdTuples(result_.get());
    return tuples && *tuples ? std::stoll(tuples) : 0;
  }

  bool isNull(int column) const override { return PQgetisnull(result_.get(), row_, column) != 0; }
  std::string text(int column) const override {
    return std::string(PQgetvalue(result_.get(), row_, column),
                       static_cast<std::size_t>(PQgetlength(result_.get(), row_, column)));
  }
  std::int64_t integer(int column) const override {
    if (isNull(column)) return 0;
    const char* p = PQgetvalue(result_.get(), row_, column);
    switch (PQftype(result_.get(), column)) {
      case kInt8: return static_cast<std::int64_t>(fromBigEndian(p, 8));
      case kInt4: return static_cast<std::int32_t>(fromBigEndian(p, 4));
      case kInt2: return static_cast<std::int16_t>(fromBigEndian(p, 2));
      case kBool: return *p != 0;
      default:
        throw StoreError("database: column " + std::to_string(column) + " is not an integer");
    }
  }
  double real(int column) const override {
    if (isNull(column)) return 0.0;
    const char* p = PQgetvalue(result_.get(), row_, column);
    switch (PQftype(result_.get(), column)) {
      case kFloat8: return std::bit_cast<double>(fromBigEndian(p, 8));
      case kFloat4: return std::bit_cast<float>(static_cast<std::uint32_t>(fromBigEndian(p, 4)));
      default: return static_cast<double>(integer(column));
    }
  }

 private:
  struct Param {
    Oid type = 0;
    bool null = true;
    std::string bytes;
  };

  void slot(int i) {
    if (i < 1) throw StoreError("database bind: parameter " + std::to_string(i));
    if (params_.size() < static_cast<std::size_t>(i)) params_.resize(static_cast<std::size_t>(i));
  }
  Query& set(int i, Oid type, std::string bytes) {
    slot(i);
    params_[static_cast<std::size_t>(i - 1)] = Param{type, false, std::move(bytes)};
    return *this;
  }

  void run() {
    std::vector<Oid> types;
    std::vector<const char*> values;
    std::vector<int> lengths, formats;
    for (const Param& p : params_) {
      types.push_back(p.type);
      values.push_back(p.null ? nullptr : p.bytes.data());
      lengths.push_back(static_cast<int>(p.bytes.size()));
      formats.push_back(1);
    }
    result_ = runOn(
        connection_,
        [&](PGconn* conn) {
          return PQexecParams(conn, sql_.c_str(), static_cast<int>(params_.size()), types.data(),
                              values.data(), lengths.data(), formats.data(), 1);
        },
        "statement");
  }

  PostgresConnection& connection_;
  std::string sql_;
  std::vector<Param> params_;
  Result result_;
  int row_ = -1;
};

class PostgresConnection final : public Connection {
 public:
  explicit PostgresConnection(const std::string& conninfo) : conninfo_(conninfo) {
    conn_ = PQconnectdb(conninfo.c_str());
    if (PQstatus(conn_) != CONNECTION_OK) {
      const std::string why = conn_ ? PQerrorMessage(conn_) : "out of memory";
      PQfinish(conn_);
      throw StoreUnavailable("cannot connect to PostgreSQL '" + redactedConninfo(conninfo) +
                             "': " + trimmed(why));
    }
    configure();
  }
  ~PostgresConnection() override { PQfinish(conn_); }
  PostgresConnection(const PostgresConnection&) = delete;
  PostgresConnection& operator=(const PostgresConnection&) = delete;

  Engine engine() const override { return Engine::kPostgres; }

  std::unique_ptr<Query> prepare(std::string_view sql) override {
    return std::make_unique<PostgresQuery>(*this, sql);
  }
  void exec(std::string_view script) override {
    const std::string text(script);
    run([&](PGconn* conn) { return PQexec(conn, text.c_str()); }, "script");
  }

  // Sends a statement and checks its result. A connection found dropped (the server restarted
  // since its last use) is reconnected first; and a statement that fails because the connection
  // dropped is sent once more on a new one when it was not inside a transaction (a BEGIN, or a
  // read: nothing of it can have been done twice; the store runs no single-statement write that
  // is not idempotent outside a transaction).
  Result run(const std::function<PGresult*(PGconn*)>& send, const char* what) {
    ready();
    const bool outside = PQtransactionStatus(conn_) == PQTRANS_IDLE;
    Result result(send(conn_));
    if (!ok(result) && outside && connectionLost(conn_, result.get())) {
      reconnect();
      result.reset(send(conn_));
    }
    if (!ok(result)) fail(conn_, result.get(), what);
    return result;
  }
  void begin() override { exec("BEGIN"); }
  void commit() override { exec("COMMIT"); }
  void rollback() noexcept override {
    if (PQstatus(conn_) != CONNECTION_OK) return;
    PQclear(PQexec(conn_, "ROLLBACK"));
  }

 private:
  static bool ok(const Result& result) {
    const ExecStatusType status = result ? PQresultStatus(result.get()) : PGRES_FATAL_ERROR;
    return status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK;
  }
  static std::string trimmed(std::string text) {
    while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
    return text;
  }

  // A connection that dropped (the server restarted) is reconnected before its next statement;
  // one left inside a transaction by a failure is rolled back.
  void ready() {
    if (PQstatus(conn_) != CONNECTION_OK) reconnect();
  }
  void reconnect() {
    PQreset(conn_);
    if (PQstatus(conn_) != CONNECTION_OK) {
      throw StoreUnavailable("cannot reconnect to PostgreSQL '" + redactedConninfo(conninfo_) +
                             "': " + trimmed(PQerrorMessage(conn_)));
    }
    configure();
  }

  void configure() {
    PQsetNoticeProcessor(
        conn_, [](void*, const char*) {}, nullptr);
    const Result result(PQexec(conn_, "SET client_min_messages = warning"));
    if (!result || PQresultStatus(result.get()) != PGRES_COMMAND_OK) {
      fail(conn_, result.get(), "configure");
    }
  }

  std::string conninfo_;
  PGconn* conn_ = nullptr;
};

Result runOn(PostgresConnection& connection, const std::function<PGresult*(PGconn*)>& send,
             const char* what) {
  return connection.run(send, what);
}

}  // namespace

std::unique_ptr<Connection> openPostgres(const std::string& conninfo) {
  return std::make_unique<PostgresConnection>(conninfo);
}

std::string redactedConninfo(const std::string& conninfo) {
  std::string out = conninfo;
  // URI form: scheme://user:password@host
  const std::size_t scheme = out.find("://");
  if (scheme != std::string::npos) {
    const std::size_t at = out.find('@', scheme + 3);
    const std::size_t colon = out.find(':', scheme + 3);
    if (at != std::string::npos && colon != std::string::npos && colon < at) {
      out.replace(colon + 1, at - colon - 1, "***");
    }
  }
  // key=value form and URI query parameters: password=...
  for (std::size_t at = out.find("password="); at != std::string::npos;
       at = out.find("password=", at + 1)) {
    const std::size_t start = at + 9;
    std::size_t end = out.find_first_of(" &", start);
    if (end == std::string::npos) end = out.size();
    out.replace(start, end - start, "***");
  }
  return out;
}

}  // namespace cast::server::sql
