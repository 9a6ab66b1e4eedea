#pragma once
// When a long computation must stop: a deadline, cancel flags, an iteration cap, or any
// combination. Every solver that can run long (mesh import, the RRT seed, the optimizer, the
// incremental estimator, the certifier) takes one of these as its only stop condition, so a caller
// states its limits once and hands them down; combining two (`a || b`, OMPL's
// PlannerOrTerminationCondition) stops at whichever comes first: the earliest deadline, any of the
// cancel flags, the smallest iteration cap. A solver reports why it stopped as a StopReason in its
// status.
//
// Iteration caps mean something only to a solver that counts iterations (the batch optimizer,
// graph::optimize); the others ignore them. A Termination holds pointers to cancel flags it does
// not own: each flag must outlive every copy that is checked.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace cast {

/// Why a computation stopped early (kNone: it did not, or not because of its Termination).
enum class StopReason { kNone, kDeadline, kCancelled, kIterations };

inline const char* stopReasonName(StopReason reason) {
  switch (reason) {
    case StopReason::kNone: return "none";
    case StopReason::kDeadline: return "deadline";
    case StopReason::kCancelled: return "cancelled";
    case StopReason::kIterations: return "iterations";
  }
  return "unknown";
}

class Termination {
 public:
  using Clock = std::chrono::steady_clock;

  /// Never stops.
  Termination() = default;

  /// Stops once `deadline` has passed.
  static Termination at(Clock::time_point deadline) {
    Termination t;
    t.deadline_ = deadline;
    return t;
  }
  /// Stops `seconds` after now (a negative or NaN budget: at once; at most 1e9 s).
  static Termination after(double seconds) {
    const double budget = std::isnan(seconds) ? 0.0 : std::clamp(seconds, 0.0, 1e9);
    return at(Clock::now() +
              std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(budget)));
  }
  /// Stops once `flag` is true. Not owned: it must outlive the Termination and its copies.
  static Termination onCancel(const std::atomic<bool>& flag) {
    Termination t;
    t.cancel_.push_back(&flag);
    return t;
  }
  /// Stops after `iterations` iterations of a solver that counts them (0: before the first).
  /// @throws std::invalid_argument for a negative cap.
  static Termination afterIterations(int iterations) {
    if (iterations < 0) {
      throw std::invalid_argument("Termination: expected an iteration cap >= 0, got " +
                                  std::to_string(iterations));
    }
    Termination t;
    t.max_iterations_ = iterations;
    return t;
  }

  /// Both conditions: stops when either would (earliest deadline, every cancel flag, smallest
  /// iteration cap).
  Termination orWith(const Termination& other) const {
    Termination both = *this;
    both |= other;
    return both;
  }
  Termination& operator|=(const Termination& other) {
    if (&other == this) return *this;
    if (other.deadline_ && (!deadline_ || *other.deadline_ < *deadline_)) {
      deadline_ = other.deadline_;
    }
    for (const std::atomic<bool>* flag : other.cancel_) {
      if (std::find(cancel_.begin(), cancel_.end(), flag) == cancel_.end()) {
        cancel_.push_back(flag);
      }
    }
    if (other.max_iterations_ && (!max_iterations_ || *other.max_iterations_ < *max_iterations_)) {
      max_iterations_ = other.max_iterations_;
    }
    return *this;
  }
  friend Termination operator||(const Termination& a, const Termination& b) { return a.orWith(b); }

  /// Why a computation that is not counting iterations must stop now: kCancelled before
  /// kDeadline; kNone to go on.
  StopReason reason() const {
    if (cancelled()) return StopReason::kCancelled;
    if (pastDeadline()) return StopReason::kDeadline;
    return StopReason::kNone;
  }
  /// The same after `iterations` iterations: kCancelled, kDeadline, then kIterations.
  StopReason reasonAfter(int iterations) const {
    const StopReason now = reason();
    if (now != StopReason::kNone) return now;
    return reachedIterations(iterations) ? StopReason::kIterations : StopReason::kNone;
  }
  bool stopping() const { return reason() != StopReason::kNone; }

  bool cancelled() const {
    return std::any_of(cancel_.begin(), cancel_.end(),
                       [](const std::atomic<bool>* flag) { return flag->load(); });
  }
  bool pastDeadline() const { return deadline_ && Clock::now() >= *deadline_; }
  bool reachedIterations(int iterations) const {
    return max_iterations_ && iterations >= *max_iterations_;
  }

  /// Seconds until the deadline (>= 0), or `otherwise` without one.
  double secondsLeft(double otherwise) const {
    if (!deadline_) return otherwise;
    const double left = std::chrono::duration<double>(*deadline_ - Clock::now()).count();
    return left > 0.0 ? left : 0.0;
  }
  const std::optional<Clock::time_point>& deadline() const { return deadline_; }
  const std::optional<int>& maxIterations() const { return max_iterations_; }
  bool hasCancel() const { return !cancel_.empty(); }

 private:
  std::optional<Clock::time_point> deadline_;
  std::vector<const std::atomic<bool>*> cancel_;
  std::optional<int> max_iterations_;
};

}  // namespace cast
