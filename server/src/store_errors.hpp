#pragma once
// What a store call throws (store.hpp); the HTTP layer answers them (507, 409, 503).

#include <stdexcept>

namespace cast::server {

/// The database cannot be opened, is of another schema, or a statement failed.
class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The disk (or the database's quota) is full: nothing of the failed write was stored.
class StoreFull : public StoreError {
 public:
  using StoreError::StoreError;
};

/// A write lost a race (the scene's latest revision is no longer the one it was based on) or
/// names an id that is taken: nothing of it was stored.
class StoreConflict : public StoreError {
 public:
  using StoreError::StoreError;
};

/// A write of a job's state or result by a server that no longer holds the job (another server
/// claimed it after its lease expired, or it has finished): nothing of it was stored.
class StoreFenced : public StoreConflict {
 public:
  using StoreConflict::StoreConflict;
};

/// The database cannot be reached now (a PostgreSQL server restarting, the network): nothing of
/// the failed call was stored, and the same call may succeed when retried.
class StoreUnavailable : public StoreError {
 public:
  using StoreError::StoreError;
};

}  // namespace cast::server
