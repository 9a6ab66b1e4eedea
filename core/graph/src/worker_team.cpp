#include "worker_team.hpp"

namespace cast::graph::internal {

WorkerTeam::WorkerTeam(int size) : size_(size), errors_(static_cast<std::size_t>(size)) {
  threads_.reserve(static_cast<std::size_t>(size - 1));
  for (int t = 1; t < size; ++t) threads_.emplace_back([this, t] { work(t); });
}

WorkerTeam::~WorkerTeam() {
  {
    const std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  start_.notify_all();
  for (auto& thread : threads_) thread.join();
}

void WorkerTeam::runErased(void* task, Trampoline call) {
  if (size_ == 1) {
    call(task, 0);
    return;
  }
  {
    const std::lock_guard lock(mutex_);
    task_ = task;
    call_ = call;
    pending_ = size_ - 1;
    for (auto& error : errors_) error = nullptr;
    ++generation_;
  }
  start_.notify_all();
  try {
    call(task, 0);
  } catch (...) {
    errors_[0] = std::current_exception();
  }
  {
    std::unique_lock lock(mutex_);
    done_.wait(lock, [this] { return pending_ == 0; });
    task_ = nullptr;
    call_ = nullptr;
  }
  for (const auto& error : errors_) {
    if (error) std::rethrow_exception(error);
  }
}

void WorkerTeam::work(int index) {
  std::uint64_t seen = 0;
  for (;;) {
    void* task = nullptr;
    Trampoline call = nullptr;
    {
      std::unique_lock lock(mutex_);
      start_.wait(lock, [&] { return stopping_ || generation_ != seen; });
      if (stopping_) return;
      seen = generation_;
      task = task_;
      call = call_;
    }
    try {
      call(task, index);
    } catch (...) {
      errors_[static_cast<std::size_t>(index)] = std::current_exception();
    }
    {
      const std::lock_guard lock(mutex_);
      if (--pending_ == 0) done_.notify_one();
    }
  }
}

}  // namespace cast::graph::internal
