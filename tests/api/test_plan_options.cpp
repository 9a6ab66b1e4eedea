// The plan options' one table: docs/API.md shows it as the code renders it, every default is
// accepted, every option writes what it reads back, and each error names its field (by JSON
// pointer) and the value given.

#include "api_error_of.hpp"
#include "cast/api/plan_options.hpp"
#include "support/doc_block.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <tuple>

namespace cast::api {
namespace {

using json = nlohmann::json;
using testing::apiErrorOf;

TEST(PlanOptions, TheDocShowsTheTable) {
  const std::optional<std::string> doc =
      testing::docBlock(std::string(CAST_SOURCE_DIR) + "/docs/API.md", "plan-options");
  ASSERT_TRUE(doc.has_value()) << "docs/API.md has no plan-options markers";
  EXPECT_EQ(*doc, planOptionsMarkdown())
      << "docs/API.md's plan options differ from api/src/plan_options.cpp; paste `cast options` "
         "between the markers:\n"
      << planOptionsMarkdown();
}

TEST(PlanOptions, DefaultsAreAcceptedAndEveryOptionReadsBackWhatItWrites) {
  const planning::PlanOptions defaults;
  for (const PlanOption& option : planOptions()) {
    const double d = option.get(defaults);
    // The default, written as a request would, decodes to itself.
    const json given = option.type == PlanOption::Type::kBoolean   ? json(d != 0.0)
                       : option.type == PlanOption::Type::kInteger ? json(static_cast<long long>(d))
                                                                   : json(d);
    const planning::PlanOptions decoded = planOptionsFromJson({{option.name, given}}, "/options");
    EXPECT_EQ(option.get(decoded), d) << option.name;
    EXPECT_EQ(findPlanOption(option.name), &option);
    if (option.type == PlanOption::Type::kBoolean) continue;
    for (const double x : {option.lower_open ? option.upper / 2 : option.lower, option.upper}) {
      planning::PlanOptions o;
      option.set(o, x);
      EXPECT_EQ(option.get(o), x) << option.name;
    }
  }
  EXPECT_EQ(findPlanOption("colour"), nullptr);
}

TEST(PlanOptions, ErrorsNameTheFieldAndTheValue) {
  for (const auto& [key, value, expected] : std::vector<std::tuple<std::string, json, std::string>>{
           {"support_states", 2, "expected an integer in [3, 1000], got 2"},
           {"interpolation", 0.5, "expected an integer in [0, 100], got 0.5"},
           {"seed", -1, "expected an integer in [0, 2147483647], got -1"},
           {"time_limit_s", -1, "expected a number in (0.0, 3600.0], got -1.0"},
           {"time_limit_s", 0, "expected a number in (0.0, 3600.0], got 0.0"},
           {"time_limit_s", 4000, "expected a number in (0.0, 3600.0], got 4000.0"},
           {"rate_hz", "fast", "expected a finite number"},
           {"cable", 1, "expected true or false"},
           {"colour", 1, "unknown option 'colour'"}}) {
    const ApiError e = apiErrorOf([&] { planOptionsFromJson({{key, value}}, "/options"); });
    EXPECT_EQ(e.code(), ErrorCode::kInvalidRequest) << key;
    EXPECT_EQ(e.path(), "/options/" + key);
    EXPECT_EQ(e.detail(), expected) << key;
  }
  EXPECT_NO_THROW(planOptionsFromJson({{"time_limit_s", 3600}, {"cable", false}}, "/o"));
  EXPECT_NO_THROW(planOptionsFromJson({{"cable", true}}, "/o"));
  EXPECT_EQ(apiErrorOf([] { planOptionsFromJson(json::array(), "/options"); }).detail(),
            "expected an object of plan options");
}

// The cable term is on by default (where the robot has models); false turns it off; an explicit
// true also asks for models (the planner refuses a robot without them, naming the field).
TEST(PlanOptions, CableIsOnByDefaultAndAnExplicitTrueRequiresModels) {
  const planning::PlanOptions defaults = planOptionsFromJson(json::object(), "/o");
  EXPECT_TRUE(defaults.gpmp.cable);
  EXPECT_FALSE(defaults.require_cable);
  const planning::PlanOptions off = planOptionsFromJson({{"cable", false}}, "/o");
  EXPECT_FALSE(off.gpmp.cable);
  EXPECT_FALSE(off.require_cable);
  const planning::PlanOptions on = planOptionsFromJson({{"cable", true}}, "/o");
  EXPECT_TRUE(on.gpmp.cable);
  EXPECT_TRUE(on.require_cable);
}

TEST(PlanOptions, TheObstacleMarginFollowsTheClearanceTarget) {
  EXPECT_DOUBLE_EQ(planOptionsFromJson({{"clearance_m", 0.2}}, "/o").gpmp.epsilon_obstacle_m, 0.2);
  EXPECT_DOUBLE_EQ(planOptionsFromJson({{"clearance_m", 0.0}}, "/o").gpmp.epsilon_obstacle_m, 0.01);
  EXPECT_DOUBLE_EQ(planOptionsFromJson(json::object(), "/o").gpmp.epsilon_obstacle_m, 0.10);
}

}  // namespace
}  // namespace cast::api
