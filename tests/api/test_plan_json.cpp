// Plan requests and answers as JSON: configurations in every accepted shape, goals, options,
// attached objects, each malformed field by its JSON pointer and code, and the encodings.

#include "api_error_of.hpp"
#include "cast/api/api_error.hpp"
#include "cast/api/json_parse.hpp"
#include "cast/api/plan_json.hpp"
#include "cast/api/trajectory_formats.hpp"
#include "support/bar_lab.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <tuple>

#include <cmath>

namespace cast::api {
namespace {

using json = nlohmann::json;

std::vector<int> allJoints() {
  std::vector<int> all(18);
  for (int i = 0; i < 18; ++i) all[static_cast<std::size_t>(i)] = i;
  return all;
}

json values(int n, double first = 0.0) {
  json out = json::array();
  for (int i = 0; i < n; ++i) out.push_back(first + 0.01 * i);
  return out;
}

template <typename F>
ApiError rejected(F&& f) {
  return testing::apiErrorOf(std::forward<F>(f));
}

json frame(double x, double y, double z) {
  return {{"dtype", "compas.geometry/Frame"},
          {"data", {{"point", {x, y, z}}, {"xaxis", {1, 0, 0}}, {"yaxis", {0, -1, 0}}}}};
}

json minimalRequest() {
  return {{"scene", "s_1"},
          {"start", {{"joint_values", values(18, 1.0)}}},
          {"goal", {{"robot1", {{"frame", frame(6, 3, 1.2)}}}}}};
}

TEST(PlanJson, ConfigurationsInEveryShape) {
  const auto all = allJoints();
  const Eigen::VectorXd plain =
      configurationFromJson({{"joint_values", values(18)}}, "/start", *testing::barLab(), all);
  EXPECT_DOUBLE_EQ(plain[17], 0.17);
  // compas 2.x and 1.x envelopes of a Configuration.
  const json data = {{"joint_values", values(18)}, {"joint_types", json::array()}};
  const Eigen::VectorXd v2 =
      configurationFromJson({{"dtype", "compas_robots/Configuration"}, {"data", data}}, "/start",
                            *testing::barLab(), all);
  const Eigen::VectorXd v1 =
      configurationFromJson({{"dtype", "compas.robots/Configuration"}, {"value", data}}, "/start",
                            *testing::barLab(), all);
  EXPECT_EQ(v2, plain);
  EXPECT_EQ(v1, plain);
  // Named, in reverse order: values land by name.
  const robot::Group& robot2 = *testing::barLab()->findGroup("robot2");
  json names = json::array();
  json reversed = json::array();
  for (int i = 8; i >= 0; --i) {
    names.push_back(
        testing::barLab()->actuatedJoint(robot2.q_indices[static_cast<std::size_t>(i)]).name);
    reversed.push_back(0.1 * i);
  }
  const Eigen::VectorXd named =
      configurationFromJson({{"joint_values", reversed}, {"joint_names", names}}, "/goal",
                            *testing::barLab(), robot2.q_indices);
  for (int i = 0; i < 9; ++i) EXPECT_DOUBLE_EQ(named[i], 0.1 * i);
}

TEST(PlanJson, BadConfigurationsNameTheField) {
  const auto all = allJoints();
  const ApiError count = rejected([&] {
    configurationFromJson({{"joint_values", values(17)}}, "/start", *testing::barLab(), all);
  });
  EXPECT_EQ(count.code(), ErrorCode::kInvalidRequest);
  EXPECT_EQ(count.path(), "/start/joint_values");
  EXPECT_NE(count.detail().find("expected 18 joint values, got 17"), std::string::npos);
  json with_null = values(18);
  with_null[4] = nullptr;
  EXPECT_EQ(
      rejected([&] {
        configurationFromJson({{"joint_values", with_null}}, "/start", *testing::barLab(), all);
      }).path(),
      "/start/joint_values/4");
  json names = json::array();
  for (int i = 0; i < 18; ++i) names.push_back(testing::barLab()->actuatedJoint(i).name);
  names[3] = names[2];
  EXPECT_NE(rejected([&] {
              configurationFromJson({{"joint_values", values(18)}, {"joint_names", names}},
                                    "/start", *testing::barLab(), all);
            })
                .detail()
                .find("given twice"),
            std::string::npos);
  names[3] = "robot3_joint_1";
  EXPECT_EQ(rejected([&] {
              configurationFromJson({{"joint_values", values(18)}, {"joint_names", names}},
                                    "/start", *testing::barLab(), all);
            }).path(),
            "/start/joint_names/3");
  EXPECT_EQ(rejected([&] {
              configurationFromJson({{"dtype", "compas.geometry/Frame"}, {"data", json::object()}},
                                    "/start", *testing::barLab(), all);
            }).path(),
            "/start/dtype");
}

TEST(PlanJson, GoalsByFrameConfigurationOrWholeRobot) {
  const auto goals = goalFromJson({{"robot1", {{"frame", frame(6, 3, 1.2)}}},
                                   {"robot2", {{"configuration", {{"joint_values", values(9)}}}}}},
                                  "/goal", *testing::barLab());
  ASSERT_EQ(goals.size(), 2u);
  ASSERT_TRUE(goals.at("robot1").tcp_frame.has_value());
  EXPECT_TRUE(goals.at("robot1").tcp_frame->translation().isApprox(Eigen::Vector3d(6, 3, 1.2)));
  EXPECT_TRUE(goals.at("robot1").tcp_frame->linear().col(1).isApprox(Eigen::Vector3d(0, -1, 0)));
  ASSERT_TRUE(goals.at("robot2").configuration.has_value());
  EXPECT_EQ(goals.at("robot2").configuration->size(), 9);
  const auto whole = goalFromJson({{"joint_values", values(18)}}, "/goal", *testing::barLab());
  ASSERT_EQ(whole.size(), 2u);
  EXPECT_DOUBLE_EQ((*whole.at("robot2").configuration)[0], 0.09);

  const ApiError unknown = rejected([&] {
    goalFromJson({{"robot3", {{"frame", frame(0, 0, 0)}}}}, "/goal", *testing::barLab());
  });
  EXPECT_EQ(unknown.code(), ErrorCode::kInvalidGroupName);
  EXPECT_EQ(unknown.path(), "/goal/robot3");
  EXPECT_EQ(rejected([&] {
              goalFromJson(
                  {{"robot1",
                    {{"frame", frame(0, 0, 0)}, {"configuration", {{"joint_values", values(9)}}}}}},
                  "/goal", *testing::barLab());
            }).path(),
            "/goal/robot1");
  EXPECT_EQ(rejected([&] {
              goalFromJson({{"robot1", {{"frame", frame(0, 0, 0)}, {"tool", "nail_gun"}}}}, "/goal",
                           *testing::barLab());
            }).path(),
            "/goal/robot1/tool");
  EXPECT_EQ(rejected([&] { goalFromJson(json::object(), "/goal", *testing::barLab()); }).path(),
            "/goal");
}

TEST(PlanJson, AFrameGoalKeepsGivenJointsWithinTheirRanges) {
  const robot::RobotModel& model = *testing::barLab();
  const int bridge = model.joints()[*model.findJoint("bridge1_joint_EA_X")].q_index;
  const auto goals = goalFromJson(
      {{"robot1",
        {{"frame", frame(6, 3, 1.2)}, {"joint_ranges", {{"bridge1_joint_EA_X", {-5.0, 4.5}}}}}}},
      "/goal", model);
  ASSERT_EQ(goals.at("robot1").joint_bounds.size(), 1u);
  // Met by the joint's limits (0 .. 13).
  EXPECT_EQ(goals.at("robot1").joint_bounds.at(bridge), std::make_pair(0.0, 4.5));
  const auto refused = [&](const json& ranges, const std::string& path) {
    EXPECT_EQ(rejected([&] {
                goalFromJson({{"robot1", {{"frame", frame(6, 3, 1.2)}, {"joint_ranges", ranges}}}},
                             "/goal", model);
              }).path(),
              path);
  };
  refused({{"bridge2_joint_EA_X", {0.0, 1.0}}}, "/goal/robot1/joint_ranges/bridge2_joint_EA_X");
  refused({{"bridge1_joint_EA_X", {2.0, 1.0}}}, "/goal/robot1/joint_ranges/bridge1_joint_EA_X");
  refused({{"bridge1_joint_EA_X", {20.0, 30.0}}}, "/goal/robot1/joint_ranges/bridge1_joint_EA_X");
  refused(json::array(), "/goal/robot1/joint_ranges");
  EXPECT_EQ(rejected([&] {
              goalFromJson({{"robot2",
                             {{"configuration", {{"joint_values", values(9)}}},
                              {"joint_ranges", json::object()}}}},
                           "/goal", model);
            }).path(),
            "/goal/robot2/joint_ranges");
}

TEST(PlanJson, OptionsAreCheckedAndApplied) {
  const planning::PlanOptions o = planOptionsFromJson({{"support_states", 21},
                                                       {"interpolation", 3},
                                                       {"clearance_m", 0.05},
                                                       {"sigma_obs", 0.01},
                                                       {"sigma_self", 0.03},
                                                       {"speed_scale", 0.5},
                                                       {"rate_hz", 100},
                                                       {"seed", 7},
                                                       {"time_limit_s", 12},
                                                       {"cable", false}},
                                                      "/options");
  EXPECT_EQ(o.gpmp.support_states, 21);
  EXPECT_EQ(o.gpmp.interpolation, 3);
  EXPECT_DOUBLE_EQ(o.clearance_m, 0.05);
  EXPECT_DOUBLE_EQ(o.gpmp.epsilon_obstacle_m, 0.05);  // the target is the optimizer's margin
  EXPECT_DOUBLE_EQ(o.gpmp.sigmas["obstacle"], 0.01);
  EXPECT_DOUBLE_EQ(o.gpmp.sigmas["self"], 0.03);
  EXPECT_DOUBLE_EQ(o.timing.speed_scale, 0.5);
  EXPECT_DOUBLE_EQ(o.timing.rate_hz, 100.0);
  EXPECT_EQ(o.rrt.seed, 7u);
  EXPECT_DOUBLE_EQ(o.time_limit_s, 12.0);
  EXPECT_FALSE(o.gpmp.cable);
  EXPECT_FALSE(o.require_cable);
  for (const auto& [key, value] : std::vector<std::pair<std::string, json>>{{"speed_scale", 1.5},
                                                                            {"speed_scale", 0},
                                                                            {"support_states", 2},
                                                                            {"interpolation", 0.5},
                                                                            {"rate_hz", "fast"},
                                                                            {"cable", 1},
                                                                            {"sigma_obs", -1},
                                                                            {"colour", 1}}) {
    const ApiError e = rejected([&] { planOptionsFromJson({{key, value}}, "/options"); });
    EXPECT_EQ(e.code(), ErrorCode::kInvalidRequest) << key;
    EXPECT_EQ(e.path(), "/options/" + key);
  }
}

TEST(PlanJson, OptionsThatMultiplyWorkOrMemoryAreBounded) {
  // Each bound named with the value (a speed scale of 1e-7 once grew the server by 240 MB/s).
  for (const auto& [key, value, expected] : std::vector<std::tuple<std::string, json, std::string>>{
           {"speed_scale", 1e-7, "expected a number in [0.01, 1.0], got 1e-07"},
           {"rate_hz", 0.5, "expected a number in [1.0, 1000.0], got 0.5"},
           {"rate_hz", 5000, "expected a number in [1.0, 1000.0], got 5000.0"},
           {"duration_s", 1e9, "expected a number in [0.1, 3600.0], got 1000000000.0"},
           {"clearance_m", 5, "expected a number in [0.0, 1.0], got 5.0"},
           {"sigma_obs", 1e-300, "expected a number in [1e-06, 1000.0], got 1e-300"}}) {
    const ApiError e = rejected([&] { planOptionsFromJson({{key, value}}, "/options"); });
    EXPECT_EQ(e.code(), ErrorCode::kInvalidRequest) << key;
    EXPECT_EQ(e.path(), "/options/" + key);
    EXPECT_EQ(e.detail(), expected) << key;
  }
  const ApiError points = rejected([&] {
    planOptionsFromJson({{"support_states", 1000}, {"interpolation", 100}}, "/options");
  });
  EXPECT_EQ(points.path(), "/options/interpolation");
  EXPECT_EQ(points.detail(),
            "support_states x (interpolation + 1) must be at most 20000, got 1000 x 101");
  EXPECT_NO_THROW(planOptionsFromJson({{"support_states", 1000}, {"interpolation", 19}}, "/o"));
}

TEST(PlanJson, RequestsAndTheirErrors) {
  json request = minimalRequest();
  request["attached"] = {{{"object", "beam"}, {"link", "robot1_tool0"}}};
  request["async"] = true;
  const SceneReference reference = sceneReferenceFromJson(request);
  EXPECT_EQ(reference.id, "s_1");
  EXPECT_FALSE(reference.inline_scene.has_value());
  const PlanRequest plan = planRequestFromJson(request, *testing::barLab(), {"beam", "table"});
  EXPECT_DOUBLE_EQ(plan.start[0], 1.0);
  EXPECT_TRUE(plan.async);
  ASSERT_EQ(plan.attached.size(), 1u);
  EXPECT_FALSE(plan.attached[0].X_LO.has_value());

  json no_start = minimalRequest();
  no_start.erase("start");
  EXPECT_EQ(rejected([&] { planRequestFromJson(no_start, *testing::barLab(), {}); }).path(),
            "/start");
  json unknown_field = minimalRequest();
  unknown_field["gaol"] = 1;
  EXPECT_EQ(rejected([&] { planRequestFromJson(unknown_field, *testing::barLab(), {}); }).path(),
            "/gaol");
  json unknown_object = minimalRequest();
  unknown_object["attached"] = {{{"object", "roof"}, {"link", "robot1_tool0"}}};
  const ApiError object =
      rejected([&] { planRequestFromJson(unknown_object, *testing::barLab(), {"beam"}); });
  EXPECT_EQ(object.code(), ErrorCode::kInvalidObjectName);
  EXPECT_EQ(object.path(), "/attached/0/object");
  json unknown_link = minimalRequest();
  unknown_link["attached"] = {{{"object", "beam"}, {"link", "robot1_hand"}}};
  const ApiError link =
      rejected([&] { planRequestFromJson(unknown_link, *testing::barLab(), {"beam"}); });
  EXPECT_EQ(link.code(), ErrorCode::kInvalidLinkName);
  EXPECT_EQ(link.path(), "/attached/0/link");
  json no_scene = minimalRequest();
  no_scene.erase("scene");
  EXPECT_EQ(rejected([&] { sceneReferenceFromJson(no_scene); }).path(), "/scene");
  json bad_revision = minimalRequest();
  bad_revision["revision"] = 0;
  EXPECT_EQ(rejected([&] { sceneReferenceFromJson(bad_revision); }).path(), "/revision");
}

TEST(PlanJson, Answers) {
  planning::TimedTrajectory trajectory;
  for (int k = 0; k < 3; ++k) {
    planning::TimedSample s;
    s.t = 1.25 * k;
    s.q = Eigen::VectorXd::Constant(18, 0.1 * k);
    s.qd = Eigen::VectorXd::Constant(18, 0.2);
    s.qdd = Eigen::VectorXd::Zero(18);
    trajectory.samples.push_back(s);
  }
  trajectory.duration_s = 2.5;

  planning::PlanResult failed;
  failed.status = planning::PlanStatus::kGoalInCollision;
  failed.message = "the goal configuration is in collision: robot1_gripper reaches 0.02 m";
  const json answer = planResultJson(*testing::barLab(), failed);
  EXPECT_EQ(answer.at("status"), "failed");
  EXPECT_EQ(answer.at("error").at("code"), -12);
  EXPECT_EQ(answer.at("error").at("name"), "GOAL_IN_COLLISION");
  EXPECT_EQ(answer.at("error").at("source"), "planner");
  EXPECT_FALSE(answer.contains("trajectory"));
  EXPECT_EQ(planErrorCode(planning::PlanStatus::kTimedOut), ErrorCode::kTimedOut);
  EXPECT_EQ(planErrorCode(planning::PlanStatus::kNoIkSolution), ErrorCode::kNoIkSolution);

  planning::PlanResult ok;
  ok.status = planning::PlanStatus::kSucceeded;
  ok.trajectory = trajectory;
  ok.goal = trajectory.samples.back().q;
  ok.certificate.obstacle.distance_m = 0.12;
  ok.certificate.tolerance_m = 0.001;
  ok.warnings = {"obstacle clearance 0.08 m is below the target 0.1 m"};
  const json success = planResultJson(*testing::barLab(), ok);
  EXPECT_EQ(success.at("status"), "succeeded");
  EXPECT_EQ(success.at("trajectory"), compasFabTrajectoryJson(*testing::barLab(), trajectory, 0.0));
  EXPECT_DOUBLE_EQ(success.at("duration_s"), 2.5);
  EXPECT_DOUBLE_EQ(success.at("mesh_clearance_m").at("obstacle"), 0.12);
  EXPECT_DOUBLE_EQ(success.at("mesh_clearance_tolerance_m"), 0.001);
  EXPECT_EQ(success.at("warnings").size(), 1u);
  for (const char* key : {"ik", "seed", "optimize", "certify", "total"}) {
    EXPECT_TRUE(success.at("timing_ms").contains(key)) << key;
  }
}

}  // namespace
}  // namespace cast::api
