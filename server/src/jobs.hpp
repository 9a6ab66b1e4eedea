#pragma once
// Planning work off the HTTP threads: a fixed pool of workers fed by a bounded queue (full ->
// the caller answers 429), and the live state of each job (state, progress, cancel flag) that
// GET /v1/jobs/{id}, its server-sent events and synchronous plans wait on.
//
// Thread-safety: Job and WorkerPool may be used from any thread at once (each guards its state
// with its own mutex; a Job's cancel flag is atomic). JobView is a plain value (a snapshot).

#include "job_states.hpp"
#include "store.hpp"

#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace cast::server {

/// A job as the API shows it: {"id", "kind", "state", "progress": {"stage", "fraction"},
/// "plan"|"assembly", "cancel_requested"?, "error"?}.
struct JobView {
  std::string id;
  JobKind kind = JobKind::kPlan;
  std::string target;  ///< the plan or assembly id
  JobState state = JobState::kQueued;
  std::string stage;
  double fraction = 0.0;
  bool cancel_requested = false;
  nlohmann::json error;       ///< null unless failed or cancelled
  std::uint64_t version = 0;  ///< grows with every change

  bool finished() const { return isFinished(state); }
  nlohmann::json toJson() const;
};

class Job {
 public:
  /// A job this server holds (stored.owner and stored.fence are its claim).
  explicit Job(StoredJob stored);

  const std::string& id() const { return stored_.id; }
  /// The job as this server holds it: the fence every write of it names.
  const StoredJob& stored() const { return stored_; }
  /// The planner's cancel flag (a Termination::onCancel in PlanOptions::termination).
  const std::atomic<bool>* cancelFlag() const { return &cancel_; }

  enum class CancelOutcome {
    kCancelled,  ///< it was queued: now cancelled (the caller records it)
    kRequested,  ///< it is running: it stops at the planner's next check
    kFinished,   ///< it had already finished
  };
  /// Cancels a queued job at once, asks a running one to stop.
  CancelOutcome cancel();
  bool cancelRequested() const { return cancel_.load(); }
  /// Queued -> running; false when it was cancelled while queued.
  bool start();
  void setProgress(const std::string& stage, double fraction);
  void finish(JobState state, nlohmann::json error);

  JobView view() const;
  /// The view once its version exceeds `seen`, the job has finished, or `timeout` passed.
  JobView waitForChange(std::uint64_t seen, std::chrono::milliseconds timeout) const;

 private:
  const StoredJob stored_;
  std::atomic<bool> cancel_{false};
  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;
  JobView view_;
};

class WorkerPool {
 public:
  /// `workers` threads; at most `workers + max_queue` tasks accepted and not yet finished.
  WorkerPool(int workers, int max_queue);
  /// Stops taking tasks, drops those not started, and joins the workers (running tasks finish).
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  /// Reserves room for one task; false when the queue is full. A reservation is used by
  /// submit() or given back by release().
  bool tryReserve();
  void release();
  /// Queues a task on a reservation. The task must not throw.
  void submit(std::function<void()> task);

  int workers() const { return static_cast<int>(threads_.size()); }
  int queued() const;   ///< waiting for a worker
  int running() const;  ///< on a worker now
  /// A Retry-After hint in seconds for a refused request: when a place is expected to free up
  /// for it. The running tasks' remaining times are estimated from the mean task time (or, past
  /// it, as long again as they have run); refusals since the last place freed are told the
  /// following places in turn, so that refused clients do not all retry into the same one.
  int retryAfterSeconds();

 private:
  void work(int worker);

  const int capacity_;
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::function<void()>> tasks_;
  int reserved_ = 0;  // accepted and not finished: reserved, queued or running
  int running_ = 0;
  std::vector<std::optional<std::chrono::steady_clock::time_point>> running_since_;  // per worker
  double mean_task_s_ = 1.0;  // of finished tasks, recent ones weighed more
  bool any_finished_ = false;
  int refusals_since_free_ = 0;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace cast::server
