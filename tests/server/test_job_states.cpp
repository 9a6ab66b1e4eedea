// Job states and kinds and execution states: each enumerator spelled once, as the API shows it
// and the database stores it, and read back from that spelling; any other text is nothing.

#include "job_states.hpp"
#include "jobs.hpp"

#include <gtest/gtest.h>

namespace {

using namespace cast::server;

TEST(JobStates, EverySpellingRoundTrips) {
  const std::vector<std::pair<JobState, std::string>> states = {
      {JobState::kQueued, "queued"},       {JobState::kRunning, "running"},
      {JobState::kSucceeded, "succeeded"}, {JobState::kFailed, "failed"},
      {JobState::kCancelled, "cancelled"},
  };
  for (const auto& [state, text] : states) {
    EXPECT_EQ(toString(state), text);
    EXPECT_EQ(jobStateFromString(text), state) << text;
  }
  for (const auto& [kind, text] : std::vector<std::pair<JobKind, std::string>>{
           {JobKind::kPlan, "plan"}, {JobKind::kAssembly, "assembly"}}) {
    EXPECT_EQ(toString(kind), text);
    EXPECT_EQ(jobKindFromString(text), kind) << text;
  }
  for (const auto& [state, text] : std::vector<std::pair<ExecutionState, std::string>>{
           {ExecutionState::kRunning, "running"}, {ExecutionState::kEnded, "ended"}}) {
    EXPECT_EQ(toString(state), text);
    EXPECT_EQ(executionStateFromString(text), state) << text;
  }
  for (const char* other : {"", "Queued", "done", "succeeded "}) {
    EXPECT_FALSE(jobStateFromString(other)) << other;
    EXPECT_FALSE(jobKindFromString(other)) << other;
    EXPECT_FALSE(executionStateFromString(other)) << other;
  }
  EXPECT_FALSE(isFinished(JobState::kQueued));
  EXPECT_FALSE(isFinished(JobState::kRunning));
  EXPECT_TRUE(isFinished(JobState::kSucceeded));
  EXPECT_TRUE(isFinished(JobState::kFailed));
  EXPECT_TRUE(isFinished(JobState::kCancelled));
}

// A job's JSON is the API's: kind and state spelled, the target under the kind's name.
TEST(JobStates, AJobShowsItsStateAndKindAsTheApiSpellsThem) {
  Job job({"j_1", JobKind::kAssembly, "a_1", JobState::kQueued, nullptr});
  nlohmann::json body = job.view().toJson();
  EXPECT_EQ(body.at("kind"), "assembly");
  EXPECT_EQ(body.at("state"), "queued");
  EXPECT_EQ(body.at("assembly"), "a_1");
  EXPECT_EQ(body.at("progress").at("stage"), "queued");
  EXPECT_EQ(job.cancel(), Job::CancelOutcome::kCancelled);
  body = job.view().toJson();
  EXPECT_EQ(body.at("state"), "cancelled");
  EXPECT_EQ(body.at("error"), nlohmann::json({{"code", -7},
                                              {"name", "PREEMPTED"},
                                              {"message", "cancelled before it started"},
                                              {"source", "server"}}));
  Job plan({"j_2", JobKind::kPlan, "p_2", JobState::kQueued, nullptr});
  ASSERT_TRUE(plan.start());
  plan.finish(JobState::kSucceeded, nullptr);
  body = plan.view().toJson();
  EXPECT_EQ(body.at("state"), "succeeded");
  EXPECT_EQ(body.at("plan"), "p_2");
  EXPECT_EQ(body.at("progress").at("fraction"), 1.0);
}

}  // namespace
