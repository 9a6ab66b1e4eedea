// Assembly files: the example decodes to its steps and maneuvers; every inconsistency (unknown
// joint of a group, placing what is not carried, picking twice, unknown ids) is caught with its
// JSON pointer before anything runs.

#include "api_error_of.hpp"
#include "cast/api/api_error.hpp"
#include "cast/api/assembly_json.hpp"
#include "cast/api/json_parse.hpp"
#include "support/bar_lab.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <sstream>

namespace cast::api {
namespace {

using json = nlohmann::json;

const json& example() {
  static const json value = [] {
    std::ifstream in(std::string(CAST_SOURCE_DIR) + "/examples/post_and_lintel/assembly.json");
    std::ostringstream text;
    text << in.rdbuf();
    return parseJson(text.str());
  }();
  return value;
}

const std::vector<std::string> kIds = {
    "table",       "base",         "clamp_left", "clamp_right",     "rack",
    "column_left", "column_right", "beam",       "building_column", "fence"};

ApiError rejected(const json& value) {
  return testing::apiErrorOf([&] { assemblyTaskFromJson(value, *testing::barLab(), kIds); });
}

TEST(AssemblyJson, TheExampleDecodes) {
  const Scene scene = assemblySceneFromJson(example());
  EXPECT_EQ(scene.robot, "bar_lab");
  EXPECT_EQ(scene.objects.size(), kIds.size());
  const planning::AssemblyTask task = assemblyTaskFromJson(example(), *testing::barLab(), kIds);
  ASSERT_EQ(task.steps.size(), 4u);
  EXPECT_EQ(task.steps[0].name, "left column");
  EXPECT_EQ(task.steps[0].place, std::vector<std::string>{"column_left"});
  EXPECT_TRUE(task.steps[3].place.empty());
  const planning::Maneuver& reach = task.steps[0].maneuvers[0];
  ASSERT_EQ(reach.goal.count("robot1"), 1u);
  EXPECT_TRUE(reach.goal.at("robot1").tcp_frame.has_value());
  EXPECT_FALSE(reach.scripted.has_value());
  const planning::Maneuver& lift = task.steps[0].maneuvers[2];
  ASSERT_TRUE(lift.pick.has_value());
  EXPECT_EQ(lift.pick->object, "column_left");
  EXPECT_EQ(lift.pick->link, "robot1_tool0");
  ASSERT_TRUE(lift.scripted.has_value());
  EXPECT_EQ(lift.scripted->joint, 2);  // robot1_joint_EA_Z, stacked index 2
  EXPECT_DOUBLE_EQ(lift.scripted->delta, 0.15);
  EXPECT_EQ(lift.allow_contact, std::vector<std::string>{"rack"});
  for (std::size_t s = 0; s < task.steps.size(); ++s) {
    EXPECT_EQ(task.steps[s].maneuvers.size(), example().at("steps")[s].at("maneuvers").size());
  }
  EXPECT_DOUBLE_EQ(task.start[9], 9.0);
  EXPECT_DOUBLE_EQ(task.options.clearance_m, 0.10);
}

TEST(AssemblyJson, InconsistenciesNameTheField) {
  json bad = example();
  bad["steps"][0]["maneuvers"][1]["scripted"]["joint"] = "robot2_joint_EA_Z";
  ApiError e = rejected(bad);
  EXPECT_EQ(e.code(), ErrorCode::kInvalidRequest);
  EXPECT_EQ(e.path(), "/steps/0/maneuvers/1/scripted/joint");

  bad = example();
  bad["steps"][0]["maneuvers"][1]["scripted"]["delta"] = 2.0;
  EXPECT_EQ(rejected(bad).path(), "/steps/0/maneuvers/1/scripted/delta");

  bad = example();
  bad["steps"][0]["place"] = {"beam"};
  e = rejected(bad);
  EXPECT_EQ(e.path(), "/steps/0/place/0");
  EXPECT_NE(e.detail().find("not carried"), std::string::npos);

  bad = example();
  bad["steps"][0]["maneuvers"][3]["pick"] = {{"object", "column_left"}, {"link", "robot1_tool0"}};
  EXPECT_NE(rejected(bad).detail().find("already carried"), std::string::npos);

  bad = example();
  bad["steps"][0]["maneuvers"][2]["allow_contact"] = {"rack", "roof"};
  e = rejected(bad);
  EXPECT_EQ(e.code(), ErrorCode::kInvalidObjectName);
  EXPECT_EQ(e.path(), "/steps/0/maneuvers/2/allow_contact/1");

  bad = example();
  bad["steps"][0]["maneuvers"][2]["pick"]["link"] = "robot1_hand";
  e = rejected(bad);
  EXPECT_EQ(e.code(), ErrorCode::kInvalidLinkName);
  EXPECT_EQ(e.path(), "/steps/0/maneuvers/2/pick/link");

  bad = example();
  bad["steps"][0]["maneuvers"][0]["scripted"] = bad["steps"][0]["maneuvers"][1]["scripted"];
  EXPECT_EQ(rejected(bad).path(), "/steps/0/maneuvers/0");

  bad = example();
  bad["steps"][1]["maneuvers"][0]["scripted"]["group"] = "robot9";
  e = rejected(bad);
  EXPECT_EQ(e.code(), ErrorCode::kInvalidGroupName);
  EXPECT_EQ(e.path(), "/steps/1/maneuvers/0/scripted/group");

  bad = example();
  bad["steps"] = json::array();
  EXPECT_EQ(rejected(bad).path(), "/steps");
  bad = example();
  bad["start"]["joint_values"].erase(0);
  EXPECT_EQ(rejected(bad).path(), "/start/joint_values");
}

}  // namespace
}  // namespace cast::api
