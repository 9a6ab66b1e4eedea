#pragma once
// The two SQL engines the store runs on, behind one small interface: a connection that runs
// statements written once for both, with `?` parameters (numbered in order; PostgreSQL's `$n`
// are made from them), and typed rows. Only store.cpp uses it; the engines' headers stay in
// sql_sqlite.cpp and sql_postgres.cpp.
//
// What differs between the engines is said here, not spread through the store:
//  - begin(): SQLite takes the write lock at once (BEGIN IMMEDIATE); PostgreSQL runs READ
//    COMMITTED, so a write that lost a race fails on a unique key (StoreConflict) instead.
//  - errors: a full disk is StoreFull; a unique key taken is StoreConflict; a connection that
//    is gone (PostgreSQL restarting, the network) is StoreUnavailable, and the next statement on
//    that connection reconnects first.
//  - types: integers are 64-bit, reals doubles, texts UTF-8 and blobs bytes in both.

#include "store_errors.hpp"

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace cast::server::sql {

enum class Engine { kSqlite, kPostgres };

/// One statement with its parameters bound (1-based) and, after step(), its current row
/// (columns 0-based). Not shared between threads.
class Query {
 public:
  virtual ~Query() = default;
  virtual Query& bindText(int i, std::string_view text) = 0;
  virtual Query& bindBlob(int i, std::string_view bytes) = 0;
  virtual Query& bindInteger(int i, std::int64_t value) = 0;
  virtual Query& bindReal(int i, double value) = 0;
  virtual Query& bindNull(int i) = 0;
  /// Runs the statement the first time; true while there is a row.
  virtual bool step() = 0;
  /// The rows the statement inserted, updated or deleted (after its last step()).
  virtual std::int64_t changes() = 0;
  virtual bool isNull(int column) const = 0;
  virtual std::string text(int column) const = 0;  ///< text or blob bytes; "" for NULL
  virtual std::int64_t integer(int column) const = 0;
  virtual double real(int column) const = 0;
};

/// A connection to one database. Not shared between threads (the store hands each call one).
class Connection {
 public:
  virtual ~Connection() = default;
  virtual Engine engine() const = 0;
  /// A statement (`?` parameters, no trailing semicolon needed).
  virtual std::unique_ptr<Query> prepare(std::string_view sql) = 0;
  /// A script of statements without parameters (the schema).
  virtual void exec(std::string_view script) = 0;
  virtual void begin() = 0;
  virtual void commit() = 0;
  /// Never throws: a rollback that fails leaves the connection to be reset.
  virtual void rollback() noexcept = 0;
};

/// The SQLite file (created if missing; its directory must exist): WAL, synchronous=FULL, foreign
/// keys on, a 5 s busy timeout. @throws StoreError.
std::unique_ptr<Connection> openSqlite(const std::string& file);

/// A PostgreSQL connection from a libpq URI or key=value string (`postgresql://user@host/db`).
/// @throws StoreUnavailable when the server cannot be reached, StoreError otherwise.
std::unique_ptr<Connection> openPostgres(const std::string& conninfo);

/// `conninfo` with any password in it replaced by "***", for messages and logs.
std::string redactedConninfo(const std::string& conninfo);

}  // namespace cast::server::sql
