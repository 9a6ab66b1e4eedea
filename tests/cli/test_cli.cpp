// The `cast` binary, run as a user runs it: JSON on stdout, exit status, one line on stderr.

#include "support/command.hpp"
#include "support/doc_block.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

using CliResult = cast::testing::CommandRun;

std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

CliResult cast(const std::string& args) {
  return cast::testing::runCommand(std::string(CAST_CLI) + " " + args);
}

std::string zeros(int n) {
  std::string text;
  for (int i = 0; i < n; ++i) text += (i ? ",0" : "0");
  return text;
}

void expectUsageError(const CliResult& run, const std::string& fragment) {
  EXPECT_EQ(run.status, 2);
  EXPECT_TRUE(run.out.empty()) << run.out;
  EXPECT_NE(run.err.find(fragment), std::string::npos) << run.err;
  EXPECT_EQ(run.err.find('\n'), run.err.size() - 1) << "expected exactly one line: " << run.err;
}

TEST(CastCli, RobotShowPrintsTheModel) {
  const CliResult run = cast("robot show");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json robot = nlohmann::json::parse(run.out);
  EXPECT_EQ(robot.at("id"), "bar_lab");
  EXPECT_EQ(robot.at("dof"), 18);
  EXPECT_EQ(robot.at("joints").size(), 18u);
  EXPECT_EQ(robot.at("joints")[9].at("name"), "bridge2_joint_EA_X");
  EXPECT_DOUBLE_EQ(robot.at("joints")[9].at("upper").get<double>(), 14.4);
  EXPECT_EQ(robot.at("tools").at("robot1").at("tcp").at("point"), nlohmann::json({0.0, 0.0, 0.3}));
  for (const char* key : {"groups", "links"}) EXPECT_TRUE(robot.contains(key)) << key;
}

// `cast options` regenerates the plan options block of docs/API.md: it prints exactly that block.
TEST(CastCli, OptionsPrintsTheDocsTable) {
  const CliResult run = cast("options");
  ASSERT_EQ(run.status, 0) << run.err;
  const std::optional<std::string> doc =
      cast::testing::docBlock(std::string(CAST_SOURCE_DIR) + "/docs/API.md", "plan-options");
  ASSERT_TRUE(doc.has_value());
  EXPECT_EQ(run.out, *doc);
  expectUsageError(cast("options --markdown"), "options: takes no arguments, got '--markdown'");
}

TEST(CastCli, RobotShowAcceptsAUrdfPath) {
  const CliResult run = cast(std::string("robot show --robot ") + CAST_BAR_LAB_URDF);
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_EQ(nlohmann::json::parse(run.out).at("dof"), 18);
}

// A cell of compas_fab's robot library as its users have it (../shared/robots): its package://
// meshes are found by name beside its urdf/ folder or beside the cell's folder, or given.
TEST(CastCli, RobotShowLoadsALibraryCellWithItsPackages) {
  const std::string robots = std::string(CAST_SOURCE_DIR) + "/../shared/robots";
  if (!std::filesystem::is_directory(robots)) GTEST_SKIP() << "no " << robots;
  for (const std::string cell : {"abb_irb4600_40_255", "ur10e_robot"}) {
    const CliResult run =
        cast("robot show --robot " + robots + "/" + cell + "/urdf/robot_description.urdf");
    ASSERT_EQ(run.status, 0) << run.err;
    EXPECT_EQ(nlohmann::json::parse(run.out).at("dof"), 6) << cell;
  }
  const std::string ur = robots + "/ur10e_robot/urdf/robot_description.urdf";
  const CliResult given = cast("robot show --robot " + ur +
                               " --package-dir ur_description=" + robots + "/ur_description");
  EXPECT_EQ(given.status, 0) << given.err;
  expectUsageError(cast("robot show --robot " + ur + " --package-dir ur_description=/nowhere"),
                   "not found (looked for /nowhere/meshes/ur10e/collision/base.stl)");
  expectUsageError(cast("robot show --robot " + ur + " --package-dir ur_description"),
                   "--package-dir: expected NAME=DIR, got 'ur_description'");
  expectUsageError(cast("robot show --package-dir a=/b"),
                   "--package-dir: only for a --robot given as a .urdf file");
  // A library cell shown with its SRDF (compas_fab's layout: ROBOT/urdf/ and the SRDF beside).
  auto withSrdf = [&](const std::string& cell) {
    const std::string dir = robots + "/" + cell;
    const CliResult shown = cast("robot show --robot " + dir + "/urdf/robot_description.urdf" +
                                 " --srdf " + dir + "/robot_description_semantic.srdf");
    EXPECT_EQ(shown.status, 0) << shown.err;
    return shown.status == 0 ? nlohmann::json::parse(shown.out) : nlohmann::json::object();
  };
  // The ABB: the chain base_link..tool0 is the group 'manipulator'.
  const nlohmann::json abb = withSrdf("abb_irb4600_40_255");
  ASSERT_TRUE(abb.contains("groups"));
  EXPECT_EQ(abb.at("groups").at("manipulator").size(), 6u);
  expectUsageError(cast("robot show --srdf x.srdf"),
                   "--srdf: only for a --robot given as a .urdf file");
  // The panda with its SRDF: primitive collision shapes, the mimic finger following the first
  // (7 + 1 joints), its end effectors as tools, its group states and disabled pairs.
  const nlohmann::json model = withSrdf("panda");
  ASSERT_TRUE(model.contains("dof"));
  EXPECT_EQ(model.at("dof").get<int>(), 8);
  for (const nlohmann::json& joint : model.at("joints")) {
    EXPECT_NE(joint.at("name").get<std::string>(), "panda_finger_joint2");
  }
  EXPECT_EQ(model.at("groups").at("panda_arm").size(), 7u);
  EXPECT_EQ(model.at("tools").at("panda_manipulator").at("name"), "panda_hand_tcp");
  EXPECT_DOUBLE_EQ(
      model.at("group_states").at("panda_arm").at("ready").at("panda_joint4").get<double>(),
      -2.356194490192345);
  EXPECT_GT(model.at("disabled_collisions").size(), 100u);
}

TEST(CastCli, FkOfOneLink) {
  // robot1 at x 2, y 3, z 1 with joint_1 = pi/2 (see tests/robot/test_forward_kinematics.cpp).
  const CliResult run =
      cast("fk --joints 2,3,1,1.5707963267948966," + zeros(14) + " --link robot1_tool0");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json links = nlohmann::json::parse(run.out).at("links");
  ASSERT_EQ(links.size(), 1u);
  const nlohmann::json& frame = links.at("robot1_tool0").at("frame");
  const double expected[3] = {2.0, 1.593, 2.101};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(frame.at("point")[i].get<double>(), expected[i], 1e-9);
  }
  EXPECT_NEAR(frame.at("xaxis")[1].get<double>(), 0.0, 1e-9);
  EXPECT_NEAR(frame.at("xaxis")[2].get<double>(), 1.0, 1e-9);
  const nlohmann::json& matrix = links.at("robot1_tool0").at("matrix");
  EXPECT_NEAR(matrix[1][3].get<double>(), 1.593, 1e-9);
  EXPECT_EQ(matrix[3], nlohmann::json({0.0, 0.0, 0.0, 1.0}));
}

TEST(CastCli, FkOfAllLinksByDefault) {
  const CliResult run = cast("fk --joints " + zeros(18));
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json links = nlohmann::json::parse(run.out).at("links");
  EXPECT_EQ(links.size(), 27u);
  EXPECT_TRUE(links.contains("robot2_nailgun"));
}

TEST(CastCli, WrongJointCount) {
  expectUsageError(cast("fk --joints " + zeros(17)), "expected 18 joint values, got 17");
}

TEST(CastCli, NonFiniteJointValue) {
  expectUsageError(cast("fk --joints nan," + zeros(17)), "value 1 ('nan') is not a finite number");
  expectUsageError(cast("fk --joints 0,inf," + zeros(16)), "value 2 ('inf')");
  expectUsageError(cast("fk --joints 0,abc," + zeros(16)), "value 2 ('abc')");
}

TEST(CastCli, UnknownLink) {
  expectUsageError(cast("fk --joints " + zeros(18) + " --link robot3_tool0"),
                   "unknown link 'robot3_tool0'");
}

TEST(CastCli, CableCommandsCheckTheirArguments) {
  expectUsageError(cast("cable simulate --arm robot3 --out /tmp/x"),
                   "bar_lab has no learned cable on 'robot3' (learned cables on: robot1, robot2)");
  expectUsageError(cast("cable simulate --arm robot1 --samples 2000000 --out /tmp/x"),
                   "--samples: expected 1..1000000");
  expectUsageError(cast("cable simulate --arm robot1 --samples ten --out /tmp/x"),
                   "--samples: expected a non-negative integer, got 'ten'");
  expectUsageError(cast("cable simulate --arm robot1"), "--out FILE is required");
  expectUsageError(cast("cable simulate --arm robot1 --setting free --out /tmp/x"),
                   "--setting: expected 'model' or 'paper', got 'free'");
  expectUsageError(cast("cable train /nonexistent/data.txt"), "cannot read cable data");
  expectUsageError(cast("cable fly"),
                   "expected 'cable simulate', 'cable train' or 'cable envelope'");
  expectUsageError(cast("cable envelope --arm robot1 --sectors 4 --overlap 2 --out /tmp/x"),
                   "--overlap: expected 0..1 for 4 sectors");
  expectUsageError(cast("cable envelope --arm robot1 --sectors 0 --out /tmp/x"),
                   "--sectors: expected 1..4096");
}

TEST(CastCli, UnknownRobot) {
  expectUsageError(cast("robot show --robot kuka_lab"),
                   "unknown robot 'kuka_lab' (known: bar_lab)");
  expectUsageError(cast("robot show --robot /nonexistent/x.urdf"), "not found");
}

TEST(CastCli, BadCommandLines) {
  expectUsageError(cast("fk"), "--joints v1,...,vN is required");
  expectUsageError(cast("fk --joints"), "option '--joints' needs a value");
  expectUsageError(cast("robot show --colour red"), "unknown option '--colour'");
  expectUsageError(cast("launch"), "unknown command 'launch'");
  expectUsageError(cast(""), "missing command");
}

TEST(CastCli, SpheresFollowTheJoints) {
  const CliResult zero = cast("spheres");
  ASSERT_EQ(zero.status, 0) << zero.err;
  const CliResult moved = cast("spheres --joints 2,0,0," + zeros(15));
  ASSERT_EQ(moved.status, 0) << moved.err;
  const nlohmann::json a = nlohmann::json::parse(zero.out);
  const nlohmann::json b = nlohmann::json::parse(moved.out);
  ASSERT_EQ(a.at("spheres").size(), b.at("spheres").size());
  EXPECT_LE(a.at("spheres").size(), 250u);
  for (std::size_t i = 0; i < a.at("spheres").size(); ++i) {
    const nlohmann::json& s = a.at("spheres")[i];
    const std::string link = s.at("link");
    const double shift = link.starts_with("robot1") || link == "bridge1" ? 2.0 : 0.0;
    EXPECT_NEAR(b.at("spheres")[i].at("center")[0].get<double>(),
                s.at("center")[0].get<double>() + shift, 1e-9)
        << link;
    EXPECT_GT(s.at("radius").get<double>(), 0.0);
  }
  const nlohmann::json& report = a.at("report");
  EXPECT_EQ(report.at("total").at("count").get<std::size_t>(), a.at("spheres").size());
  EXPECT_DOUBLE_EQ(report.at("total").at("coverage").get<double>(), 1.0);
  EXPECT_TRUE(report.at("links").contains("robot2_nailgun"));
  EXPECT_LE(report.at("obstacle_facing").at("protrusion_p95_m").get<double>(), 0.05);
  // Within the protrusion bound but the links whose <cast> budget caps them: the bridges (20),
  // the tools (26) and the flanges (4).
  int outside = 0;
  for (const auto& [link, figures] : report.at("links").items()) {
    const bool capped = link.starts_with("bridge") || link.ends_with("gripper") ||
                        link.ends_with("nailgun") || link.ends_with("link_6");
    if (!capped) {
      EXPECT_TRUE(figures.at("within_bound").get<bool>()) << link;
    }
    outside += figures.at("within_bound").get<bool>() ? 0 : 1;
  }
  EXPECT_EQ(report.at("total").at("links_outside_bound").get<int>(), outside);
}

TEST(CastCli, FieldOfTheExampleScene) {
  const std::string scene = std::string(CAST_SOURCE_DIR) + "/examples/post_and_lintel/scene.json";
  const CliResult run =
      cast("field " + scene + " --query 6.5,3.65,0.8 --query 6.0,3.65,1.2 --query 0,0,3");
  ASSERT_EQ(run.status, 0) << run.err;
  const nlohmann::json out = nlohmann::json::parse(run.out);
  EXPECT_DOUBLE_EQ(out.at("cell_m").get<double>(), 0.02);
  EXPECT_EQ(out.at("dims").size(), 3u);
  EXPECT_GT(out.at("build_ms").get<double>(), 0.0);
  const nlohmann::json& q = out.at("queries");
  ASSERT_EQ(q.size(), 3u);
  // Inside the base timber (top at z = 0.84), above it, and outside the grid (the floor).
  EXPECT_NEAR(q[0].at("distance").get<double>(), -0.04, 0.02);
  EXPECT_NEAR(q[1].at("distance").get<double>(), 0.36, 0.02);
  EXPECT_NEAR(q[1].at("gradient")[2].get<double>(), 1.0, 0.05);
  EXPECT_DOUBLE_EQ(q[2].at("distance").get<double>(), 3.0);

  const CliResult coarse = cast("field " + scene + " --cell 0.05 --query 6.0,3.65,1.2");
  ASSERT_EQ(coarse.status, 0) << coarse.err;
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(coarse.out).at("cell_m").get<double>(), 0.05);
}

TEST(CastCli, FieldErrors) {
  const std::string scene = std::string(CAST_SOURCE_DIR) + "/examples/post_and_lintel/scene.json";
  expectUsageError(cast("field /nonexistent.json --query 0,0,0"), "cannot read");
  expectUsageError(cast("field " + scene), "at least one --query");
  expectUsageError(cast("field " + scene + " --query 1,2"), "--query: expected x,y,z");
  expectUsageError(cast("field " + scene + " --cell -1 --query 1,2,3"), "--cell");
  const auto bad = std::filesystem::temp_directory_path() / "cast_cli_bad_scene.json";
  std::ofstream(bad) << R"({"objects": [{"id": "a"}]})";
  expectUsageError(cast("field " + bad.string() + " --query 0,0,0"), "/objects/0/mesh: missing");
  std::ofstream(bad) << R"({"objects": [)";
  expectUsageError(cast("field " + bad.string() + " --query 0,0,0"), "malformed JSON");
  std::filesystem::remove(bad);
}

TEST(CastCli, HelpListsTheCommands) {
  const CliResult run = cast("help");
  EXPECT_EQ(run.status, 0);
  EXPECT_NE(run.out.find("robot show"), std::string::npos);
  EXPECT_NE(run.out.find("fk "), std::string::npos);
}

nlohmann::json readJson(const std::string& file) {
  return nlohmann::json::parse(slurp(file));
}

// Request files written for one test, removed when the test binary exits.
std::string writeTemp(const std::string& name, const nlohmann::json& value) {
  struct Files {
    std::vector<std::filesystem::path> paths;
    ~Files() {
      for (const auto& p : paths) std::filesystem::remove(p);
    }
  };
  static Files written;
  const auto file =
      std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid()) + ".json");
  std::ofstream(file) << value.dump();
  written.paths.push_back(file);
  return file.string();
}

const std::string kExample = std::string(CAST_SOURCE_DIR) + "/examples/post_and_lintel/";

TEST(CastCli, PlanTheExampleRequest) {
  const CliResult run = cast("plan " + kExample + "plan.json");
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_NE(run.err.find("planning..."), std::string::npos) << run.err;
  const nlohmann::json out = nlohmann::json::parse(run.out);
  EXPECT_EQ(out.at("status"), "succeeded");
  const nlohmann::json request = readJson(kExample + "plan.json");
  const nlohmann::json& points = out.at("trajectory").at("data").at("points");
  ASSERT_GE(points.size(), 2u);
  EXPECT_EQ(points.front().at("joint_values"), request.at("start").at("joint_values"));
  EXPECT_GT(out.at("mesh_clearance_m").at("obstacle").get<double>(), 0.0);
  EXPECT_GT(out.at("duration_s").get<double>(), 0.0);
  // Timestamps strictly increase, at 50 Hz until the last.
  double previous = -1.0;
  for (const auto& p : points) {
    const double t = p.at("time_from_start").at("secs").get<double>() +
                     1e-9 * p.at("time_from_start").at("nsecs").get<double>();
    EXPECT_GT(t, previous);
    previous = t;
  }
}

TEST(CastCli, PlanFailuresAndBadRequests) {
  nlohmann::json request = readJson(kExample + "plan.json");
  request["goal"]["robot1"]["frame"]["data"]["point"] = {6.0, 3.0, -2.0};  // under the floor
  request["options"]["time_limit_s"] = 5;
  const CliResult failed = cast("plan " + writeTemp("cast_cli_unreachable", request));
  EXPECT_EQ(failed.status, 3) << failed.err;
  const nlohmann::json out = nlohmann::json::parse(failed.out);
  EXPECT_EQ(out.at("status"), "failed");
  EXPECT_EQ(out.at("error").at("name"), "NO_IK_SOLUTION");
  EXPECT_EQ(out.at("error").at("code"), -31);

  expectUsageError(cast("plan /nonexistent.json"), "cannot read");
  expectUsageError(cast("plan"), "expected one REQUEST.json");
  nlohmann::json short_start = readJson(kExample + "plan.json");
  short_start["start"]["joint_values"].erase(0);
  expectUsageError(cast("plan " + writeTemp("cast_cli_short", short_start)),
                   "/start/joint_values: expected 18 joint values, got 17");
  nlohmann::json by_id = readJson(kExample + "plan.json");
  by_id["scene"] = "s_1";
  expectUsageError(cast("plan " + writeTemp("cast_cli_by_id", by_id)), "needs an inline scene");
}

TEST(CastCli, AssembleTheFirstStepOfTheExample) {
  nlohmann::json assembly = readJson(kExample + "assembly.json");
  assembly["steps"] = nlohmann::json::array({assembly["steps"][0]});
  const std::size_t maneuvers = assembly["steps"][0]["maneuvers"].size();
  const auto out_dir = std::filesystem::temp_directory_path() /
                       ("cast_cli_trajectories_" + std::to_string(::getpid()));
  const std::string file = writeTemp("cast_cli_step1", assembly);
  const CliResult run =
      cast("assemble " + file + " --format table --workers 2 --out " + out_dir.string());
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_NE(run.out.find("Result: succeeded"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("| left column | 5 |"), std::string::npos) << run.out;  // 5 planned
  EXPECT_NE(
      run.err.find("[" + std::to_string(maneuvers) + "/" + std::to_string(maneuvers) + "] done"),
      std::string::npos)
      << run.err;
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(out_dir)) {
    ++files;
    if (entry.path().filename().string().rfind("01_", 0) == 0) {
      const nlohmann::json t = readJson(entry.path().string());
      EXPECT_EQ(t.at("dtype"), "compas_fab.robots/JointTrajectory");
      EXPECT_EQ(t.at("data").at("points")[0].at("joint_values"),
                assembly.at("start").at("joint_values"));
    }
  }
  EXPECT_EQ(files, maneuvers);
  // Planned on one worker, every trajectory is the same, to the last bit (its planning time
  // aside).
  const auto one_dir = out_dir.string() + "_one";
  const CliResult one = cast("assemble " + file + " --workers 1 --out " + one_dir);
  ASSERT_EQ(one.status, 0) << one.err;
  for (const auto& entry : std::filesystem::directory_iterator(out_dir)) {
    nlohmann::json a = readJson(entry.path().string());
    nlohmann::json b =
        readJson((std::filesystem::path(one_dir) / entry.path().filename()).string());
    a.at("data").erase("planning_time");
    b.at("data").erase("planning_time");
    EXPECT_FALSE(a.at("data").at("points").empty());
    EXPECT_EQ(a, b) << entry.path().filename();
  }
  std::filesystem::remove_all(out_dir);
  std::filesystem::remove_all(one_dir);
}

TEST(CastCli, AssembleExecutesOnTheSimulatedCell) {
  nlohmann::json assembly = readJson(kExample + "assembly.json");
  nlohmann::json step = assembly["steps"][0];
  step["maneuvers"] = nlohmann::json::array({step["maneuvers"][0]});
  step.erase("place");
  assembly["steps"] = nlohmann::json::array({step});
  const std::string file = writeTemp("cast_cli_execute", assembly);
  const CliResult run = cast("assemble " + file + " --format table --execute 5");
  ASSERT_EQ(run.status, 0) << run.err;
  const auto table = run.out.find(
      "## Execution on the simulated cell (planner in this process; every joint "
      "measured at 5 Hz");
  ASSERT_NE(table, std::string::npos) << run.out;
  EXPECT_NE(run.out.find("| 1 | left column | reach column_left | ", table), std::string::npos)
      << run.out;
  EXPECT_NE(run.out.find("| left column | 1 | ", table), std::string::npos) << run.out;
  expectUsageError(cast("assemble " + file + " --execute 0"), "--execute");
  expectUsageError(cast("assemble " + file + " --execute fast"), "--execute");
  expectUsageError(cast("assemble " + file + " --workers 0"), "--workers: expected 1..256");
  expectUsageError(cast("assemble " + file + " --workers two"),
                   "--workers: expected a non-negative integer, got 'two'");
}

TEST(CastCli, AssembleReportsJsonAndFailures) {
  nlohmann::json assembly = readJson(kExample + "assembly.json");
  nlohmann::json step = assembly["steps"][0];
  step["maneuvers"] = nlohmann::json::array({step["maneuvers"][0], step["maneuvers"][1]});
  step["maneuvers"][1]["scripted"]["delta"] = -0.5;  // down through the rack
  step.erase("place");
  assembly["steps"] = nlohmann::json::array({step});
  const CliResult run = cast("assemble " + writeTemp("cast_cli_into_rack", assembly));
  EXPECT_EQ(run.status, 3) << run.err;
  const nlohmann::json out = nlohmann::json::parse(run.out);
  EXPECT_EQ(out.at("status"), "failed");
  ASSERT_EQ(out.at("maneuvers").size(), 2u);
  EXPECT_EQ(out.at("maneuvers")[0].at("status"), "succeeded");
  EXPECT_EQ(out.at("maneuvers")[0].at("kind"), "planned");
  EXPECT_FALSE(out.at("maneuvers")[0].contains("trajectory"));
  EXPECT_EQ(out.at("maneuvers")[1].at("error").at("name"), "INVALID_MOTION_PLAN");
  EXPECT_NE(out.at("failure").get<std::string>().find("descend to column_left"), std::string::npos);
  EXPECT_GT(out.at("field_build_ms").get<double>(), 0.0);

  assembly["steps"][0]["place"] = {"beam"};
  expectUsageError(cast("assemble " + writeTemp("cast_cli_bad_place", assembly)),
                   "/steps/0/place/0");
  expectUsageError(cast("assemble " + kExample + "assembly.json --format yaml"), "--format");
}

}  // namespace
