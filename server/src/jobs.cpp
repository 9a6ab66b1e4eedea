#include "jobs.hpp"

#include "reply.hpp"

#include <algorithm>
#include <cmath>
#include <queue>

namespace cast::server {

nlohmann::json JobView::toJson() const {
  nlohmann::json body = {{"id", id},
                         {"kind", toString(kind)},
                         {"state", toString(state)},
                         {"progress", {{"stage", stage}, {"fraction", fraction}}},
                         {toString(kind), target}};
  if (cancel_requested && !finished()) body["cancel_requested"] = true;
  if (!error.is_null()) body["error"] = error;
  return body;
}

Job::Job(StoredJob stored) : stored_(std::move(stored)) {
  view_.id = stored_.id;
  view_.kind = stored_.kind;
  view_.target = stored_.target;
  view_.state = JobState::kQueued;
  view_.stage = toString(JobState::kQueued);  // the stage of a job that waits is its state
}

Job::CancelOutcome Job::cancel() {
  const std::lock_guard lock(mutex_);
  if (view_.finished()) return CancelOutcome::kFinished;
  cancel_ = true;
  view_.cancel_requested = true;
  CancelOutcome outcome = CancelOutcome::kRequested;
  if (view_.state == JobState::kQueued) {
    view_.state = JobState::kCancelled;
    view_.stage = "done";
    view_.error =
        errorBody(api::ErrorCode::kPreempted, "cancelled before it started", kSourceServer)
            .at("error");
    outcome = CancelOutcome::kCancelled;
  }
  ++view_.version;
  changed_.notify_all();
  return outcome;
}

bool Job::start() {
  const std::lock_guard lock(mutex_);
  if (view_.state != JobState::kQueued) return false;
  view_.state = JobState::kRunning;
  view_.stage = "starting";
  ++view_.version;
  changed_.notify_all();
  return true;
}

void Job::setProgress(const std::string& stage, double fraction) {
  const std::lock_guard lock(mutex_);
  view_.stage = stage;
  view_.fraction = std::clamp(fraction, view_.fraction, 1.0);
  ++view_.version;
  changed_.notify_all();
}

void Job::finish(JobState state, nlohmann::json error) {
  const std::lock_guard lock(mutex_);
  view_.state = state;
  view_.stage = "done";
  if (state == JobState::kSucceeded) view_.fraction = 1.0;
  view_.error = std::move(error);
  ++view_.version;
  changed_.notify_all();
}

JobView Job::view() const {
  const std::lock_guard lock(mutex_);
  return view_;
}

JobView Job::waitForChange(std::uint64_t seen, std::chrono::milliseconds timeout) const {
  std::unique_lock lock(mutex_);
  changed_.wait_for(lock, timeout, [&] { return view_.version > seen || view_.finished(); });
  return view_;
}

WorkerPool::WorkerPool(int workers, int max_queue)
    : capacity_(workers + max_queue), running_since_(static_cast<std::size_t>(workers)) {
  for (int i = 0; i < workers; ++i) threads_.emplace_back([this, i] { work(i); });
}

WorkerPool::~WorkerPool() {
  {
    const std::lock_guard lock(mutex_);
    stopping_ = true;
    tasks_.clear();
  }
  ready_.notify_all();
  for (std::thread& t : threads_) t.join();
}

bool WorkerPool::tryReserve() {
  const std::lock_guard lock(mutex_);
  if (stopping_ || reserved_ >= capacity_) return false;
  ++reserved_;
  return true;
}

void WorkerPool::release() {
  const std::lock_guard lock(mutex_);
  --reserved_;
}

void WorkerPool::submit(std::function<void()> task) {
  {
    const std::lock_guard lock(mutex_);
    tasks_.push_back(std::move(task));
  }
  ready_.notify_one();
}

int WorkerPool::queued() const {
  const std::lock_guard lock(mutex_);
  return static_cast<int>(tasks_.size());
}

int WorkerPool::running() const {
  const std::lock_guard lock(mutex_);
  return running_;
}

int WorkerPool::retryAfterSeconds() {
  const std::lock_guard lock(mutex_);
  const auto now = std::chrono::steady_clock::now();
  // When each worker is expected to finish its current task (an idle one: now).
  std::priority_queue<double, std::vector<double>, std::greater<>> finishes;
  for (const auto& since : running_since_) {
    double remaining = 0.0;
    if (since) {
      const double elapsed = std::chrono::duration<double>(now - *since).count();
      remaining = elapsed < mean_task_s_ ? mean_task_s_ - elapsed : elapsed;
    }
    finishes.push(remaining);
  }
  if (finishes.empty()) return 1;
  // Every finish frees a place, and the worker goes on with the next task (queued, or one of the
  // refused clients'). This refusal is told the place after those promised since the last freed.
  const int place = std::min(++refusals_since_free_, 1000);
  double t = 0.0;
  for (int k = 0; k < place; ++k) {
    t = finishes.top();
    finishes.pop();
    finishes.push(t + mean_task_s_);
  }
  // Late rather than early: a retry before the place frees is refused again.
  return static_cast<int>(std::clamp(std::ceil(1.1 * t + 0.5), 1.0, 600.0));
}

void WorkerPool::work(int worker) {
  for (;;) {
    std::function<void()> task;
    {
      std::unique_lock lock(mutex_);
      ready_.wait(lock, [&] { return stopping_ || !tasks_.empty(); });
      if (stopping_) return;
      task = std::move(tasks_.front());
      tasks_.pop_front();
      ++running_;
      running_since_[static_cast<std::size_t>(worker)] = std::chrono::steady_clock::now();
    }
    const auto start = std::chrono::steady_clock::now();
    task();
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const std::lock_guard lock(mutex_);
    --running_;
    --reserved_;
    running_since_[static_cast<std::size_t>(worker)].reset();
    mean_task_s_ = any_finished_ ? 0.8 * mean_task_s_ + 0.2 * s : s;
    any_finished_ = true;
    refusals_since_free_ = 0;
  }
}

}  // namespace cast::server
