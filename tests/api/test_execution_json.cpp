// A plan's stored "optimized" record: every cost term's sigma round-trips by name, a record
// written before a term existed (only sigma_obstacle and sigma_self) still loads with the other
// terms at their defaults, and a bad sigma is refused at its path.

#include "cast/api/execution_json.hpp"

#include "api_error_of.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace cast::api {
namespace {

using json = nlohmann::json;

planning::PlanResult::Optimized twoStates(int dof) {
  planning::PlanResult::Optimized out;
  out.states = {Eigen::VectorXd::Zero(2 * dof), Eigen::VectorXd::Ones(2 * dof)};
  out.fixed_joints = {1};
  return out;
}

TEST(OptimizedJson, EveryTermsSigmaRoundTrips) {
  planning::PlanResult::Optimized optimized = twoStates(3);
  optimized.sigmas.set("obstacle", 0.005);
  optimized.sigmas.set("velocity", 0.5);
  const json stored = optimizedJson(optimized);
  for (const planning::CostTerm& term : planning::costTerms()) {
    EXPECT_TRUE(stored.contains("sigma_" + std::string(term.name))) << term.name;
  }
  const planning::PlanResult::Optimized back = optimizedFromJson(stored, 3);
  EXPECT_EQ(back.sigmas.values(), optimized.sigmas.values());
  EXPECT_EQ(back.states, optimized.states);
  EXPECT_EQ(back.fixed_joints, optimized.fixed_joints);
}

TEST(OptimizedJson, ARecordFromBeforeTheListLoadsWithDefaults) {
  json old = optimizedJson(twoStates(3));
  for (const planning::CostTerm& term : planning::costTerms()) {
    old.erase("sigma_" + std::string(term.name));
  }
  old["sigma_obstacle"] = 0.01;  // the two sigmas stored plans had
  old["sigma_self"] = 0.005;
  const planning::PlanResult::Optimized back = optimizedFromJson(old, 3);
  const planning::TermSigmas defaults;
  EXPECT_EQ(back.sigmas["obstacle"], 0.01);
  EXPECT_EQ(back.sigmas["self"], 0.005);
  EXPECT_EQ(back.sigmas["limits"], defaults["limits"]);
  EXPECT_EQ(back.sigmas["velocity"], defaults["velocity"]);
}

TEST(OptimizedJson, ABadSigmaIsRefusedAtItsPath) {
  json stored = optimizedJson(twoStates(3));
  stored["sigma_self"] = -1.0;
  const ApiError error = testing::apiErrorOf([&] { optimizedFromJson(stored, 3); });
  EXPECT_EQ(error.path(), "/optimized/sigma_self");
  EXPECT_NE(std::string(error.what()).find("expected a positive number"), std::string::npos);
}

}  // namespace
}  // namespace cast::api
