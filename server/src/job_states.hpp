#pragma once
// The states and kinds of jobs, plans, assemblies and executions, and their one spelling: the
// strings the API shows ("state" of GET /v1/jobs/{id}, "status" of a plan) and the database
// stores. Every conversion to or from those strings goes through here.

#include <optional>
#include <string>
#include <string_view>

namespace cast::server {

/// A job's state, and its plan's or assembly's status (they move together): queued -> running ->
/// succeeded | failed | cancelled (or queued -> cancelled).
enum class JobState { kQueued, kRunning, kSucceeded, kFailed, kCancelled };

/// What a job plans.
enum class JobKind { kPlan, kAssembly, kRobot };

/// An execution runs until DELETE ends it.
enum class ExecutionState { kRunning, kEnded };

/// "queued", "running", "succeeded", "failed", "cancelled".
const char* toString(JobState state);
/// "plan", "assembly", "robot" (a robot's fit): also the key of the job's target in its JSON
/// ({"kind": "plan", "plan": id}).
const char* toString(JobKind kind);
/// "running", "ended".
const char* toString(ExecutionState state);

/// The state spelled `text`, or nothing for any other text.
std::optional<JobState> jobStateFromString(std::string_view text);
std::optional<JobKind> jobKindFromString(std::string_view text);
std::optional<ExecutionState> executionStateFromString(std::string_view text);

/// Neither queued nor running.
inline bool isFinished(JobState state) {
  return state != JobState::kQueued && state != JobState::kRunning;
}

}  // namespace cast::server
