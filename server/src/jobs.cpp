#include "jobs.hpp"

#include <algorithm>
#include <cmath>

namespace cast::server {

nlohmann::json JobView::toJson() const {
  nlohmann::json body = {{"id", id},
                         {"kind", kind},
                         {"state", state},
                         {"progress", {{"stage", stage}, {"fraction", fraction}}},
                         {kind, target}};
  if (cancel_requested && !finished()) body["cancel_requested"] = true;
  if (!error.is_null()) body["error"] = error;
  return body;
}

Job::Job(std::string id, std::string kind, std::string target) : id_(std::move(id)) {
  view_.id = id_;
  view_.kind = std::move(kind);
  view_.target = std::move(target);
  view_.state = "queued";
  view_.stage = "queued";
}

Job::CancelOutcome Job::cancel() {
  const std::lock_guard lock(mutex_);
  if (view_.finished()) return CancelOutcome::kFinished;
  cancel_ = true;
  view_.cancel_requested = true;
  CancelOutcome outcome = CancelOutcome::kRequested;
  if (view_.state == "queued") {
    view_.state = "cancelled";
    view_.stage = "done";
    view_.error = {{"code", -7},
                   {"name", "PREEMPTED"},
                   {"message", "cancelled before it started"},
                   {"source", "server"}};
    outcome = CancelOutcome::kCancelled;
  }
  ++view_.version;
  changed_.notify_all();
  return outcome;
}

bool Job::start() {
  const std::lock_guard lock(mutex_);
  if (view_.state != "queued") return false;
  view_.state = "running";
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

void Job::finish(const std::string& state, nlohmann::json error) {
  const std::lock_guard lock(mutex_);
  view_.state = state;
  view_.stage = "done";
  if (state == "succeeded") view_.fraction = 1.0;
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

WorkerPool::WorkerPool(int workers, int max_queue) : capacity_(workers + max_queue) {
  for (int i = 0; i < workers; ++i) threads_.emplace_back([this] { work(); });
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

int WorkerPool::retryAfterSeconds() const {
  const std::lock_guard lock(mutex_);
  // The time for the queue ahead to drain through the workers, at least a second.
  const double waiting = static_cast<double>(tasks_.size() + 1);
  const double s =
      mean_task_s_ * waiting / static_cast<double>(std::max<std::size_t>(threads_.size(), 1));
  return static_cast<int>(std::clamp(std::ceil(s), 1.0, 600.0));
}

void WorkerPool::work() {
  for (;;) {
    std::function<void()> task;
    {
      std::unique_lock lock(mutex_);
      ready_.wait(lock, [&] { return stopping_ || !tasks_.empty(); });
      if (stopping_) return;
      task = std::move(tasks_.front());
      tasks_.pop_front();
      ++running_;
    }
    const auto start = std::chrono::steady_clock::now();
    task();
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const std::lock_guard lock(mutex_);
    --running_;
    --reserved_;
    mean_task_s_ = 0.8 * mean_task_s_ + 0.2 * s;
  }
}

}  // namespace cast::server
