#pragma once
// A fixed team of threads for one optimize() call: run(task) calls task(t) for t = 0 .. size-1,
// t = 0 on the calling thread, and returns when all have finished. The threads are started once
// and reused by every linearization, so an iteration does not pay for thread creation.

#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace cast::graph::internal {

class WorkerTeam {
 public:
  /// @pre size >= 1.
  explicit WorkerTeam(int size);
  ~WorkerTeam();
  WorkerTeam(const WorkerTeam&) = delete;
  WorkerTeam& operator=(const WorkerTeam&) = delete;

  int size() const { return size_; }

  /// Runs task(t) on every member and waits for all. If tasks throw, the exception of the lowest
  /// t is rethrown after all have finished. Not reentrant. The task is passed by reference, never
  /// copied (no std::function, so no allocation per call).
  template <typename Task>
  void run(Task& task) {
    runErased(&task, [](void* erased, int t) { (*static_cast<Task*>(erased))(t); });
  }
  template <typename Task>
  void run(Task&& task) {
    run(task);  // an lvalue from here on
  }

 private:
  using Trampoline = void (*)(void*, int);
  void runErased(void* task, Trampoline call);
  void work(int index);

  int size_;
  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable start_;
  std::condition_variable done_;
  void* task_ = nullptr;
  Trampoline call_ = nullptr;
  std::uint64_t generation_ = 0;
  int pending_ = 0;
  bool stopping_ = false;
  std::vector<std::exception_ptr> errors_;
};

}  // namespace cast::graph::internal
