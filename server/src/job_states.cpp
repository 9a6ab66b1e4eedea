#include "job_states.hpp"

#include <array>
#include <utility>

namespace cast::server {
namespace {

// Each enumerator with its spelling, in enumerator order.
constexpr std::array<std::pair<JobState, const char*>, 5> kJobStates = {{
    {JobState::kQueued, "queued"},
    {JobState::kRunning, "running"},
    {JobState::kSucceeded, "succeeded"},
    {JobState::kFailed, "failed"},
    {JobState::kCancelled, "cancelled"},
}};
constexpr std::array<std::pair<JobKind, const char*>, 3> kJobKinds = {{
    {JobKind::kPlan, "plan"},
    {JobKind::kAssembly, "assembly"},
    {JobKind::kRobot, "robot"},
}};
constexpr std::array<std::pair<ExecutionState, const char*>, 2> kExecutionStates = {{
    {ExecutionState::kRunning, "running"},
    {ExecutionState::kEnded, "ended"},
}};

template <typename Enum, std::size_t N>
const char* spelling(const std::array<std::pair<Enum, const char*>, N>& table, Enum value) {
  for (const auto& [e, text] : table) {
    if (e == value) return text;
  }
  return "unknown";  // not reached: every enumerator is in its table (tests/server)
}

template <typename Enum, std::size_t N>
std::optional<Enum> parse(const std::array<std::pair<Enum, const char*>, N>& table,
                          std::string_view text) {
  for (const auto& [e, spelled] : table) {
    if (text == spelled) return e;
  }
  return std::nullopt;
}

}  // namespace

const char* toString(JobState state) {
  return spelling(kJobStates, state);
}
const char* toString(JobKind kind) {
  return spelling(kJobKinds, kind);
}
const char* toString(ExecutionState state) {
  return spelling(kExecutionStates, state);
}

std::optional<JobState> jobStateFromString(std::string_view text) {
  return parse(kJobStates, text);
}
std::optional<JobKind> jobKindFromString(std::string_view text) {
  return parse(kJobKinds, text);
}
std::optional<ExecutionState> executionStateFromString(std::string_view text) {
  return parse(kExecutionStates, text);
}

}  // namespace cast::server
