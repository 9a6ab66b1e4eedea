#pragma once
// When a solver call must stop early: a deadline, a cancel flag, or both. Every long-running
// solver (the optimizer, the incremental estimator, the certifier, the RRT seed) takes one of
// these instead of its own fields, so a caller sets the plan's or the request's limits once.

#include <atomic>
#include <chrono>
#include <optional>

namespace cast::graph {

struct Termination {
  using Clock = std::chrono::steady_clock;
  /// Stop once this time has passed (none: no deadline).
  std::optional<Clock::time_point> deadline;
  /// Stop once *cancel is true (null: never). The flag must outlive the call.
  const std::atomic<bool>* cancel = nullptr;

  bool cancelled() const { return cancel != nullptr && cancel->load(); }
  bool pastDeadline() const { return deadline && Clock::now() >= *deadline; }
  bool stopping() const { return cancelled() || pastDeadline(); }
  /// Seconds until the deadline (>= 0), or `otherwise` without one.
  double secondsLeft(double otherwise) const {
    if (!deadline) return otherwise;
    const double left = std::chrono::duration<double>(*deadline - Clock::now()).count();
    return left > 0.0 ? left : 0.0;
  }
};

}  // namespace cast::graph
