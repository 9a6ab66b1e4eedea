#pragma once
// Executions of stored plans with streamed joint measurements (API.md "Executions"). Each live
// execution keeps the plan's estimator (planning::TrajectoryEstimator) and the remainder offered
// last; a measurement batch is mapped from execution time to GP time through that remainder's
// timing, the executed past is fixed, the batch is folded in incrementally, and the rest of the
// motion is re-planned and checked conservatively (planning::planRemainder). Only a checked
// remainder is offered; a failed check keeps the previous one and the answer says why.
//
// The mesh-level certificate of each offered remainder (planning::MeshCertifier, as for plans)
// follows in the background, one at a time, the newest remainder of an execution first; it shows
// in the status and the events.
//
// Durable: every accepted batch, and the remainder it led to, is one transaction. After a
// restart an execution is rebuilt on first use from its plan and replays its batches in order,
// reaching the same estimate (every step is deterministic and thread-count independent). On a
// store shared by several servers a batch may reach any of them: each request first checks the
// copy it holds against the store (its batch count and state) and rebuilds a copy that another
// server has moved on; a batch that another server stored first is refused (409) and the copy
// that folded it in dropped.
//
// Thread-safety: every public member function may be called from any thread at once. The map of
// live executions has one mutex; each execution has its own, held for a whole update, status or
// end, so the batches of one execution are folded in one at a time and in order while different
// executions update in parallel. The background certifier thread takes executions from its own
// queue (queue_mutex_).

#include "plan_service.hpp"
#include "reply.hpp"
#include "store.hpp"

#include <nlohmann/json_fwd.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

namespace cast::server {

class ExecutionService {
 public:
  /// A measurement whose joints are further than this from the trajectory being executed (rad
  /// or m, any joint) is refused as far from the plan (422).
  static constexpr double kMaxDeviation = 0.25;
  /// Executions held in memory at once (each keeps its plan's estimator and scene, a few MB):
  /// ended ones make room first; beyond it a new execution is 429.
  static constexpr std::size_t kMaxLive = 32;

  ExecutionService(Store& store, PlanService& plans);
  ~ExecutionService();

  /// POST /v1/plans/{id}/executions: 201 with the execution and the plan's trajectory as the
  /// first remainder; 404 unknown plan, 409 a plan that cannot be executed, 429 when kMaxLive
  /// executions are running.
  Reply start(const std::string& plan, const std::optional<std::string>& format);
  /// POST /v1/executions/{id}/measurements?format=: 200 with the update; 404, 409 (ended, or
  /// times not after the last measurement), 422 (far from the plan or in collision).
  Reply measure(const std::string& id, const nlohmann::json& body,
                const std::optional<std::string>& format);
  /// GET /v1/executions/{id}.
  Reply status(const std::string& id);
  /// DELETE /v1/executions/{id}: ends it (200); 409 when it had ended.
  Reply end(const std::string& id);

  /// What an event stream sees: the execution's version (one per update, certificate or end)
  /// and the event that made it ("update", "certificate" or "ended", its data).
  struct Event {
    std::uint64_t version = 0;
    std::string name;
    nlohmann::json data;
    bool ended = false;
  };
  /// The latest event once the version differs from `seen` (or `timeout` passed: then the same
  /// version). @throws api::ApiError kNotFound.
  Event waitForEvent(const std::string& id, std::optional<std::uint64_t> seen,
                     std::chrono::milliseconds timeout);

 private:
  struct Execution;
  /// The execution held in memory, rebuilt from the store when it is not (or, on a shared
  /// store, when another server has moved it on). @throws api::ApiError kNotFound.
  std::shared_ptr<Execution> find(const std::string& id);
  Event waitForSharedEvent(const std::string& id, std::optional<std::uint64_t> seen,
                           std::chrono::milliseconds timeout);
  // With mutex_ held: drops ended executions from memory until there is room for one more;
  // false when every held one is running.
  bool makeRoom();
  void offerForCertificate(const std::shared_ptr<Execution>& execution);
  void certifyLoop();

  Store& store_;
  PlanService& plans_;
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Execution>> live_;
  // The background certificates: executions whose newest remainder awaits one.
  std::mutex queue_mutex_;
  std::condition_variable queue_changed_;
  std::deque<std::shared_ptr<Execution>> queue_;
  std::atomic<bool> stopping_{false};
  std::thread certifier_;  // last: started after, joined before, everything above
};

}  // namespace cast::server
