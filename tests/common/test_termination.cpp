#include "cast/common/termination.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

namespace {

using cast::StopReason;
using cast::Termination;
using Clock = Termination::Clock;

TEST(Termination, TheDefaultNeverStops) {
  const Termination never;
  EXPECT_EQ(never.reason(), StopReason::kNone);
  EXPECT_EQ(never.reasonAfter(1'000'000), StopReason::kNone);
  EXPECT_FALSE(never.stopping());
  EXPECT_FALSE(never.deadline().has_value());
  EXPECT_FALSE(never.maxIterations().has_value());
  EXPECT_FALSE(never.hasCancel());
  EXPECT_EQ(never.secondsLeft(7.5), 7.5);
}

TEST(Termination, EachConditionGivesItsReason) {
  const Termination past = Termination::at(Clock::now() - std::chrono::seconds(1));
  EXPECT_EQ(past.reason(), StopReason::kDeadline);
  EXPECT_TRUE(past.pastDeadline());
  EXPECT_EQ(past.secondsLeft(7.5), 0.0);
  const Termination later = Termination::at(Clock::now() + std::chrono::hours(1));
  EXPECT_EQ(later.reason(), StopReason::kNone);
  EXPECT_GT(later.secondsLeft(0.0), 3500.0);

  std::atomic<bool> flag{false};
  const Termination cancel = Termination::onCancel(flag);
  EXPECT_EQ(cancel.reason(), StopReason::kNone);
  flag = true;
  EXPECT_EQ(cancel.reason(), StopReason::kCancelled);
  EXPECT_TRUE(cancel.cancelled());

  const Termination cap = Termination::afterIterations(3);
  EXPECT_EQ(cap.reason(), StopReason::kNone);  // not counting iterations: the cap does not apply
  EXPECT_EQ(cap.reasonAfter(2), StopReason::kNone);
  EXPECT_EQ(cap.reasonAfter(3), StopReason::kIterations);
  EXPECT_EQ(Termination::afterIterations(0).reasonAfter(0), StopReason::kIterations);
}

TEST(Termination, AfterIsADeadlineFromNow) {
  EXPECT_EQ(Termination::after(0.0).reason(), StopReason::kDeadline);
  EXPECT_EQ(Termination::after(-5.0).reason(), StopReason::kDeadline);
  EXPECT_EQ(Termination::after(std::nan("")).reason(), StopReason::kDeadline);
  const Termination hour = Termination::after(3600.0);
  ASSERT_TRUE(hour.deadline().has_value());
  EXPECT_GT(*hour.deadline(), Clock::now() + std::chrono::minutes(59));
  EXPECT_LE(*hour.deadline(), Clock::now() + std::chrono::minutes(61));
  EXPECT_TRUE(Termination::after(1e300).deadline().has_value());  // clamped, no overflow
  EXPECT_FALSE(Termination::after(1e300).pastDeadline());
}

TEST(Termination, ANegativeIterationCapIsRefusedByName) {
  try {
    (void)Termination::afterIterations(-1);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "Termination: expected an iteration cap >= 0, got -1");
  }
}

TEST(Termination, CombinedTakesTheEarliestDeadlineEveryFlagAndTheSmallestCap) {
  const auto soon = Clock::now() + std::chrono::hours(1);
  const auto late = soon + std::chrono::hours(1);
  std::atomic<bool> a{false}, b{false};
  const Termination first =
      Termination::at(late) || Termination::onCancel(a) || Termination::afterIterations(10);
  const Termination second =
      Termination::at(soon) || Termination::onCancel(b) || Termination::afterIterations(4);
  for (const Termination& both : {first || second, second.orWith(first)}) {
    ASSERT_TRUE(both.deadline().has_value());
    EXPECT_EQ(*both.deadline(), soon);
    ASSERT_TRUE(both.maxIterations().has_value());
    EXPECT_EQ(*both.maxIterations(), 4);
    EXPECT_EQ(both.reasonAfter(3), StopReason::kNone);
    EXPECT_EQ(both.reasonAfter(4), StopReason::kIterations);
  }
  // A condition one side lacks comes from the other.
  const Termination cap_only = Termination() || Termination::afterIterations(7);
  EXPECT_EQ(cap_only.maxIterations().value_or(-1), 7);
  EXPECT_FALSE(cap_only.deadline().has_value());

  // Every flag stops it.
  const Termination both = first || second;
  EXPECT_FALSE(both.cancelled());
  b = true;
  EXPECT_EQ(both.reason(), StopReason::kCancelled);
  b = false;
  a = true;
  EXPECT_EQ(both.reason(), StopReason::kCancelled);
  a = false;

  // |= in place, and combining with itself changes nothing.
  Termination grown = Termination::afterIterations(9);
  grown |= Termination::at(soon);
  grown |= grown;
  EXPECT_EQ(grown.maxIterations().value_or(-1), 9);
  EXPECT_EQ(*grown.deadline(), soon);
  EXPECT_FALSE(grown.hasCancel());
}

TEST(Termination, ACancelComesBeforeADeadlineAndADeadlineBeforeTheCap) {
  std::atomic<bool> flag{true};
  const Termination all = Termination::afterIterations(0) ||
                          Termination::at(Clock::now() - std::chrono::seconds(1)) ||
                          Termination::onCancel(flag);
  EXPECT_EQ(all.reasonAfter(5), StopReason::kCancelled);
  flag = false;
  EXPECT_EQ(all.reasonAfter(5), StopReason::kDeadline);
  const Termination capped =
      Termination::afterIterations(0) || Termination::at(Clock::now() + std::chrono::hours(1));
  EXPECT_EQ(capped.reasonAfter(5), StopReason::kIterations);
}

TEST(Termination, ReasonsHaveNames) {
  EXPECT_STREQ(cast::stopReasonName(StopReason::kNone), "none");
  EXPECT_STREQ(cast::stopReasonName(StopReason::kDeadline), "deadline");
  EXPECT_STREQ(cast::stopReasonName(StopReason::kCancelled), "cancelled");
  EXPECT_STREQ(cast::stopReasonName(StopReason::kIterations), "iterations");
}

}  // namespace
