// The trajectory formats of GET /v1/plans/{id}/trajectory on real timed trajectories of bar_lab:
// the format names, resampling (endpoints, grid, exact reproduction, agreement with the timed
// path), both compas_fab envelopes, the rrc instructions (units, zones, speeds, sync) and CSV.

#include "api_error_of.hpp"
#include "cast/api/api_error.hpp"
#include "cast/api/trajectory_formats.hpp"
#include "cast/planning/gpmp.hpp"
#include "cast/planning/time_parameterization.hpp"
#include "cast/robot/kinematics.hpp"
#include "support/bar_lab.hpp"

#include <gtest/gtest.h>

#include <iomanip>
#include <sstream>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

namespace cast::api {
namespace {

using json = nlohmann::json;

const robot::RobotModel& barLab() {
  return *testing::barLab();
}

template <typename F>
ApiError rejected(F&& f) {
  return testing::apiErrorOf(std::forward<F>(f));
}

// Both robots inside the cell, arms bent, within every limit.
Eigen::VectorXd startConfiguration() {
  Eigen::VectorXd q(18);
  q << 4.0, 3.0, 0.5, 0.1, 0.2, -0.3, 0.4, 0.5, -0.6,  // robot1
      9.0, 4.0, 0.6, -0.1, 0.3, -0.2, 0.1, 0.6, 0.2;   // robot2
  return q;
}

// Rest to rest from start to goal: 6 support states along a smoothstep, interior knot velocities
// by central differences, timed at the default speed scale.
planning::TimedTrajectory restToRest(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                                     double rate_hz = 50.0) {
  std::vector<Eigen::VectorXd> states;
  const int n = 6;
  for (int i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) / (n - 1);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(36);
    x.head(18) = start + s * s * (3.0 - 2.0 * s) * (goal - start);
    states.push_back(x);
  }
  planning::TimingOptions options;
  options.rate_hz = rate_hz;
  return planning::timeParameterize(barLab(), planning::velocitiesFromPositions(states, 1.0), 1.0,
                                    options);
}

// robot1 moves every joint to round values, robot2 stays.
Eigen::VectorXd robot1Goal() {
  Eigen::VectorXd q = startConfiguration();
  q.head(9) << 4.25, 2.5, 0.3, 0.5, 0.35, -0.75, -0.25, 1.0, 1.5;
  return q;
}

Eigen::VectorXd bothRobotsGoal() {
  Eigen::VectorXd q = robot1Goal();
  q.tail(9) << 8.5, 4.4, 0.9, 0.2, 0.1, -0.5, -0.3, 0.9, 0.0;
  return q;
}

std::vector<double> numbers(const json& array) {
  return array.get<std::vector<double>>();
}

TEST(TrajectoryFormats, FormatNamesAndTheErrorForOthers) {
  EXPECT_EQ(trajectoryFormatFromString("compas_fab", "/query/format"),
            TrajectoryFormat::kCompasFab);
  EXPECT_EQ(trajectoryFormatFromString("compas_fab_0.28", "/query/format"),
            TrajectoryFormat::kCompasFab028);
  // The old name of the compas 1.x envelope stays an alias.
  EXPECT_EQ(trajectoryFormatFromString("compas_fab1", "/query/format"),
            TrajectoryFormat::kCompasFab028);
  EXPECT_EQ(trajectoryFormatFromString("rrc", "/query/format"), TrajectoryFormat::kRrc);
  EXPECT_EQ(trajectoryFormatFromString("csv", "/query/format"), TrajectoryFormat::kCsv);

  const ApiError xml = rejected([] { trajectoryFormatFromString("xml", "/query/format"); });
  EXPECT_EQ(xml.code(), ErrorCode::kInvalidRequest);
  EXPECT_EQ(xml.path(), "/query/format");
  EXPECT_EQ(xml.detail(), "expected one of compas_fab, compas_fab_0.28, rrc, csv, got 'xml'");
  // Exact spelling only.
  EXPECT_EQ(rejected([] { trajectoryFormatFromString("CSV", "/f"); }).detail(),
            "expected one of compas_fab, compas_fab_0.28, rrc, csv, got 'CSV'");
  EXPECT_EQ(rejected([] { trajectoryFormatFromString("", "/f"); }).path(), "/f");
  // A long value is echoed cut after 64 characters.
  const std::string long_text(200, 'x');
  EXPECT_EQ(
      rejected([&] { trajectoryFormatFromString(long_text, "/f"); }).detail(),
      "expected one of compas_fab, compas_fab_0.28, rrc, csv, got '" + std::string(64, 'x') + "...'");
}

TEST(TrajectoryFormats, ResamplingAtTheInputsRateReproducesIt) {
  const planning::TimedTrajectory input = restToRest(startConfiguration(), bothRobotsGoal());
  ASSERT_GT(input.samples.size(), 20u);
  const planning::TimedTrajectory same = resampleTrajectory(input, 50.0);
  ASSERT_EQ(same.samples.size(), input.samples.size());
  for (std::size_t k = 0; k < input.samples.size(); ++k) {
    EXPECT_EQ(same.samples[k].t, input.samples[k].t) << k;
    EXPECT_EQ(same.samples[k].q, input.samples[k].q) << k;
    EXPECT_EQ(same.samples[k].qd, input.samples[k].qd) << k;
    EXPECT_EQ(same.samples[k].qdd, input.samples[k].qdd) << k;
  }
  EXPECT_EQ(same.duration_s, input.duration_s);
  EXPECT_EQ(same.velocity_usage, input.velocity_usage);
  EXPECT_EQ(same.acceleration_usage, input.acceleration_usage);
}

TEST(TrajectoryFormats, ResamplingKeepsTheEndsAndTheGrid) {
  const planning::TimedTrajectory input = restToRest(startConfiguration(), bothRobotsGoal());
  const double duration = input.duration_s;
  for (const double rate : {1.0, 7.0, 10.0, 200.0, 1000.0}) {
    const planning::TimedTrajectory out = resampleTrajectory(input, rate);
    const std::size_t expected = static_cast<std::size_t>(std::ceil(duration * rate - 1e-6)) + 1;
    ASSERT_EQ(out.samples.size(), expected) << rate;
    EXPECT_EQ(out.samples.front().t, 0.0);
    EXPECT_EQ(out.samples.front().q, input.samples.front().q);
    EXPECT_EQ(out.samples.back().t, duration);
    EXPECT_EQ(out.samples.back().q, input.samples.back().q);  // exactly the goal
    EXPECT_EQ(out.samples.back().qd, input.samples.back().qd);
    EXPECT_EQ(out.duration_s, duration);
    for (std::size_t k = 1; k < out.samples.size(); ++k) {
      const double step = out.samples[k].t - out.samples[k - 1].t;
      if (k + 1 < out.samples.size()) {
        EXPECT_NEAR(step, 1.0 / rate, 1e-12) << rate << " " << k;
      } else {
        EXPECT_GT(step, 0.0);
        EXPECT_LE(step, 1.0 / rate + 1e-12);
      }
    }
  }
}

TEST(TrajectoryFormats, ResamplingIsBoundedInSamples) {
  // A 600 s trajectory (two samples are enough to resample) at 1000 Hz would be 600001 samples.
  planning::TimedTrajectory long_one;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(18);
  long_one.samples = {{0.0, zero, zero, zero}, {600.0, zero, zero, zero}};
  long_one.duration_s = 600.0;
  const ApiError e = rejected([&] { resampleTrajectory(long_one, 1000.0); });
  EXPECT_EQ(e.path(), "/query/rate_hz");
  EXPECT_EQ(e.detail(), "at most 333 Hz for this 600 s trajectory (200000 samples), got 1000");
  EXPECT_EQ(resampleTrajectory(long_one, 333.0).samples.size(), 199801u);
}

TEST(TrajectoryFormats, WindowsPageATrajectory) {
  const planning::TimedTrajectory whole = restToRest(startConfiguration(), robot1Goal());
  const double end = whole.samples.back().t;
  ASSERT_GT(end, 2.0);
  // Two pages at 100 Hz, split at 1.005 s (between the 50 Hz samples), are the whole at 100 Hz.
  const planning::TimedTrajectory all = resampleTrajectory(whole, 100.0);
  const planning::TimedTrajectory first = resampleTrajectory(trajectoryWindow(whole, 0.0, 1.005), 100.0);
  const planning::TimedTrajectory second =
      resampleTrajectory(trajectoryWindow(whole, 1.01, end + 5.0), 100.0);
  EXPECT_NEAR(first.samples.front().t, 0.0, 1e-12);
  EXPECT_NEAR(first.samples.back().t, 1.005, 1e-12);
  EXPECT_NEAR(second.samples.front().t, 1.01, 1e-12);
  EXPECT_NEAR(second.samples.back().t, end, 1e-12);  // to_s past the end: the end
  // Every 100 Hz sample of the whole is on one of the pages, with the same values.
  std::vector<planning::TimedSample> paged = first.samples;
  paged.pop_back();  // 1.005 s: off the 100 Hz grid
  paged.insert(paged.end(), second.samples.begin(), second.samples.end());
  ASSERT_EQ(paged.size(), all.samples.size());
  for (std::size_t i = 0; i < paged.size(); ++i) {
    EXPECT_NEAR(paged[i].t, all.samples[i].t, 1e-9) << i;
    EXPECT_LT((paged[i].q - all.samples[i].q).norm(), 1e-9) << i;
    EXPECT_LT((paged[i].qd - all.samples[i].qd).norm(), 1e-9) << i;
  }
  EXPECT_EQ(rejected([&] { trajectoryWindow(whole, -1.0, 2.0); }).path(), "/query/from_s");
  EXPECT_EQ(rejected([&] { trajectoryWindow(whole, end, end + 1.0); }).path(), "/query/from_s");
  EXPECT_EQ(rejected([&] { trajectoryWindow(whole, 1.0, 1.0); }).path(), "/query/to_s");

  // A 600 s trajectory that cannot be had at 1000 Hz whole comes in 100 s pages.
  planning::TimedTrajectory long_one;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(18);
  long_one.samples = {{0.0, zero, zero, zero}, {600.0, zero, zero, zero}};
  long_one.duration_s = 600.0;
  EXPECT_EQ(resampleTrajectory(trajectoryWindow(long_one, 100.0, 200.0), 1000.0).samples.size(),
            100001u);
}

std::string exactText(double x) {
  std::ostringstream out;
  out << std::setprecision(17) << x;
  return out.str();
}

TEST(TrajectoryFormats, PosesAtTimesAreTheForwardKinematicsOfTheResampledPath) {
  const planning::TimedTrajectory whole = restToRest(startConfiguration(), bothRobotsGoal());
  const double end = whole.samples.back().t;
  const robot::RobotModel& model = barLab();
  const int gripper = *model.findLink("robot1_gripper");
  const std::vector<int> links = {gripper};
  // 0.37 s lies between the 50 Hz samples: the pose is that of the 1000 Hz resampling there.
  const json poses =
      trajectoryPosesJson(model, whole, "0,0.37," + exactText(end), links).at("poses");
  ASSERT_EQ(poses.size(), 3u);
  const planning::TimedTrajectory fine = resampleTrajectory(whole, 1000.0);
  const std::vector<std::pair<double, Eigen::VectorXd>> expected = {
      {0.0, whole.samples.front().q}, {0.37, fine.samples[370].q}, {end, whole.samples.back().q}};
  robot::KinematicsWorkspace ws(model);
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const json& pose = poses[i];
    EXPECT_DOUBLE_EQ(pose.at("t").get<double>(), expected[i].first);
    const std::vector<double> q = numbers(pose.at("joint_values"));
    EXPECT_LT((Eigen::Map<const Eigen::VectorXd>(q.data(), 18) - expected[i].second).norm(), 1e-9);
    robot::forwardKinematics(model, ws, expected[i].second);
    const std::vector<double> point = numbers(pose.at("links").at("robot1_gripper").at("frame").at("point"));
    EXPECT_LT((Eigen::Map<const Eigen::Vector3d>(point.data()) - ws.X_WL(gripper).translation()).norm(), 1e-9);
    EXPECT_EQ(pose.at("links").size(), 1u);  // only the links asked for
    const robot::Tool& tool = model.tools().front();
    const std::vector<double> tcp = numbers(pose.at("tools").at(tool.name).at("frame").at("point"));
    EXPECT_LT((Eigen::Map<const Eigen::Vector3d>(tcp.data()) - (ws.X_WL(tool.link) * tool.X_LT).translation()).norm(), 1e-9);
  }
  // Every link when none are named.
  EXPECT_EQ(trajectoryPosesJson(model, whole, "1", {}).at("poses")[0].at("links").size(),
            model.links().size());
  // Bad times, named at /query/t.
  for (const std::string& bad : {std::string(""), std::string("1,x"), std::string("-1"),
                                 exactText(end + 1.0), std::string("1,,2")}) {
    const ApiError e = rejected([&] { trajectoryPosesJson(model, whole, bad, links); });
    EXPECT_EQ(e.path(), "/query/t") << bad;
  }
  std::string many = "0";
  for (std::size_t i = 0; i < kMaxPoseTimes; ++i) many += ",0";
  EXPECT_EQ(rejected([&] { trajectoryPosesJson(model, whole, many, links); }).detail(),
            "at most 1000 times per request");
}

TEST(TrajectoryFormats, ResamplingFollowsTheTimedPathContinuously) {
  // The same path timed directly at 200 Hz. Between two 50 Hz samples the Hermite spline through
  // their q and qd follows the timed path closely (the path is smooth; its path acceleration is
  // piecewise constant, so qdd is followed less closely than q and qd).
  const Eigen::VectorXd start = startConfiguration();
  const Eigen::VectorXd goal = bothRobotsGoal();
  const planning::TimedTrajectory at50 = restToRest(start, goal, 50.0);
  const planning::TimedTrajectory at200 = restToRest(start, goal, 200.0);
  const planning::TimedTrajectory resampled = resampleTrajectory(at50, 200.0);
  ASSERT_EQ(resampled.samples.size(), at200.samples.size());
  double qdd_peak = 0.0;
  double qd_peak = 0.0;
  int inside = 0;
  for (std::size_t k = 0; k < at200.samples.size(); ++k) {
    const planning::TimedSample& r = resampled.samples[k];
    const planning::TimedSample& p = at200.samples[k];
    EXPECT_NEAR(r.t, p.t, 1e-12);
    qdd_peak = std::max(qdd_peak, p.qdd.cwiseAbs().maxCoeff());
    qd_peak = std::max(qd_peak, p.qd.cwiseAbs().maxCoeff());
    EXPECT_LT((r.q - p.q).cwiseAbs().maxCoeff(), 1e-5) << p.t;
    EXPECT_LT((r.qd - p.qd).cwiseAbs().maxCoeff(), 1e-3) << p.t;
    // Away from the steps of the path acceleration the acceleration agrees too.
    if ((r.qdd - p.qdd).cwiseAbs().maxCoeff() < 1e-3) ++inside;
  }
  EXPECT_GT(inside, static_cast<int>(at200.samples.size()) / 2);
  ASSERT_GT(qdd_peak, 0.1);  // the path does accelerate
  // Continuity: no step larger than the peak speed allows, and qd is the derivative of q (a
  // central difference is within h/2 max|qdd| of it).
  const auto& s = resampled.samples;
  for (std::size_t k = 1; k + 1 < s.size(); ++k) {
    const double h = s[k + 1].t - s[k].t;
    EXPECT_LE((s[k + 1].q - s[k].q).cwiseAbs().maxCoeff(), qd_peak * h + 1e-9) << k;
    if (k + 2 < s.size()) {  // uniform steps
      const Eigen::VectorXd difference = (s[k + 1].q - s[k - 1].q) / (2.0 * h);
      EXPECT_LE((difference - s[k].qd).cwiseAbs().maxCoeff(), 0.5 * h * qdd_peak + 1e-9) << k;
    }
  }
}

TEST(TrajectoryFormats, ResamplingRejectsBadRatesAndInputs) {
  const planning::TimedTrajectory input = restToRest(startConfiguration(), robot1Goal());
  for (const double rate : {0.5, 0.0, -50.0, 1000.5, std::numeric_limits<double>::infinity(),
                            std::numeric_limits<double>::quiet_NaN()}) {
    const ApiError e = rejected([&] { resampleTrajectory(input, rate); });
    EXPECT_EQ(e.code(), ErrorCode::kInvalidRequest) << rate;
    EXPECT_EQ(e.path(), "/query/rate_hz") << rate;
  }
  EXPECT_EQ(rejected([&] { resampleTrajectory(input, 0.5); }).detail(),
            "expected a rate in [1, 1000] Hz, got 0.5");
  EXPECT_NO_THROW(resampleTrajectory(input, 1.0));
  EXPECT_NO_THROW(resampleTrajectory(input, 1000.0));
  EXPECT_THROW(resampleTrajectory(planning::TimedTrajectory{}, 50.0), std::invalid_argument);
  planning::TimedTrajectory backwards = input;
  backwards.samples[3].t = backwards.samples[2].t;
  EXPECT_THROW(resampleTrajectory(backwards, 50.0), std::invalid_argument);
  // One sample is its own resampling.
  planning::TimedTrajectory still;
  still.samples.push_back(input.samples.front());
  const planning::TimedTrajectory one = resampleTrajectory(still, 50.0);
  ASSERT_EQ(one.samples.size(), 1u);
  EXPECT_EQ(one.samples.front().q, input.samples.front().q);
}

TEST(TrajectoryFormats, CompasFabInBothEnvelopes) {
  const planning::TimedTrajectory trajectory =
      resampleTrajectory(restToRest(startConfiguration(), robot1Goal()), 10.0);
  const json v2 = compasFabTrajectoryJson(barLab(), trajectory, 0.5);
  EXPECT_EQ(v2.at("dtype"), "compas_fab.robots/JointTrajectory");
  const json& data = v2.at("data");
  const json& points = data.at("points");
  ASSERT_EQ(points.size(), trajectory.samples.size());
  const planning::TimedSample& second = trajectory.samples[1];
  EXPECT_EQ(points[1].at("time_from_start").at("secs"), 0);
  EXPECT_EQ(points[1].at("time_from_start").at("nsecs"), 100000000);  // 10 Hz
  EXPECT_EQ(numbers(points[1].at("joint_values")),
            std::vector<double>(second.q.begin(), second.q.end()));
  EXPECT_EQ(numbers(points[1].at("velocities")),
            std::vector<double>(second.qd.begin(), second.qd.end()));
  EXPECT_EQ(numbers(points[1].at("accelerations")),
            std::vector<double>(second.qdd.begin(), second.qdd.end()));
  EXPECT_TRUE(points[1].at("effort").empty());
  EXPECT_EQ(points[0].at("joint_types")[0], 2);  // bridge1_joint_EA_X is prismatic
  EXPECT_EQ(points[0].at("joint_types")[3], 0);  // robot1_joint_1 is revolute
  EXPECT_EQ(points[0].at("joint_names")[4], "robot1_joint_2");
  EXPECT_EQ(data.at("joint_names")[9], "bridge2_joint_EA_X");
  EXPECT_DOUBLE_EQ(data.at("start_configuration").at("joint_values")[0], 4.0);
  EXPECT_DOUBLE_EQ(data.at("fraction"), 1.0);
  EXPECT_DOUBLE_EQ(data.at("planning_time"), 0.5);
  EXPECT_TRUE(data.at("attributes").is_object());
  const double end = trajectory.duration_s;
  const json& last_time = points.back().at("time_from_start");
  EXPECT_NEAR(last_time.at("secs").get<double>() + last_time.at("nsecs").get<double>() * 1e-9, end,
              1e-9);

  const json v1 = compasFab028TrajectoryJson(barLab(), trajectory, 0.5);
  EXPECT_EQ(v1.at("dtype"), "compas_fab.robots/JointTrajectory");
  EXPECT_FALSE(v1.contains("data"));
  const json& value = v1.at("value");
  EXPECT_TRUE(value.at("attached_collision_meshes").is_array());
  EXPECT_TRUE(value.at("attached_collision_meshes").empty());
  json without_meshes = value;
  without_meshes.erase("attached_collision_meshes");
  EXPECT_EQ(without_meshes, data);  // the same body as 2.x
}

TEST(TrajectoryFormats, RrcInstructionsInDegreesAndMillimetres) {
  const planning::TimedTrajectory trajectory =
      resampleTrajectory(restToRest(startConfiguration(), robot1Goal()), 10.0);
  const std::size_t n = trajectory.samples.size();
  ASSERT_GT(n, 5u);
  const json rrc = rrcTrajectoryJson(barLab(), trajectory);
  const json& robot1 = rrc.at("robots").at("robot1");
  const json& robot2 = rrc.at("robots").at("robot2");
  EXPECT_EQ(robot1.at("namespace"), "rob1");
  EXPECT_EQ(robot2.at("namespace"), "rob2");

  // robot1 moves: one instruction per sample after the start, Z5 between, FINE at the goal.
  const json& moves = robot1.at("instructions");
  ASSERT_EQ(moves.size(), n - 1);
  for (std::size_t i = 0; i < moves.size(); ++i) {
    EXPECT_EQ(moves[i].at("instruction"), "MoveToJoints");
    EXPECT_EQ(moves[i].at("zone"), i + 1 == moves.size() ? "FINE" : "Z5") << i;
    EXPECT_GT(moves[i].at("speed").get<double>(), 0.0) << i;
    EXPECT_EQ(moves[i].at("joints").size(), 6u);
    EXPECT_EQ(moves[i].at("ext_axes").size(), 3u);
  }
  const json& goal = moves.back();
  EXPECT_EQ(numbers(goal.at("joints")),
            (std::vector<double>{28.6479, 20.0535, -42.9718, -14.3239, 57.2958, 85.9437}));
  EXPECT_EQ(numbers(goal.at("ext_axes")), (std::vector<double>{4250.0, 2500.0, 300.0}));
  // Instruction i goes to sample i + 1, rounded to 1e-4 deg and 0.01 mm.
  const Eigen::VectorXd& q1 = trajectory.samples[1].q;
  for (int j = 0; j < 6; ++j) {
    EXPECT_NEAR(moves[0].at("joints")[j].get<double>(), q1[3 + j] * 180.0 / std::numbers::pi,
                0.5e-4 + 1e-9);
  }
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(moves[0].at("ext_axes")[a].get<double>(), q1[a] * 1000.0, 0.005 + 1e-9);
  }

  // robot2 stays: a single FINE instruction where it stands.
  const json& stays = robot2.at("instructions");
  ASSERT_EQ(stays.size(), 1u);
  EXPECT_EQ(stays[0].at("zone"), "FINE");
  EXPECT_EQ(numbers(stays[0].at("joints")),
            (std::vector<double>{-5.7296, 17.1887, -11.4592, 5.7296, 34.3775, 11.4592}));
  EXPECT_EQ(numbers(stays[0].at("ext_axes")), (std::vector<double>{9000.0, 4000.0, 600.0}));
  EXPECT_DOUBLE_EQ(stays[0].at("speed"), 1.0);

  // Both wait for each other at their last instructions.
  ASSERT_EQ(rrc.at("sync").size(), 1u);
  const json& end = rrc.at("sync")[0];
  EXPECT_EQ(end.at("name"), "end");
  EXPECT_EQ(end.at("instructions").at("robot1"), n - 2);
  EXPECT_EQ(end.at("instructions").at("robot2"), 0);

  // Another zone between the points; the last stays FINE.
  RrcOptions options;
  options.zone = "Z10";
  const json z10 = rrcTrajectoryJson(barLab(), trajectory, options);
  EXPECT_EQ(z10.at("robots").at("robot1").at("instructions")[0].at("zone"), "Z10");
  EXPECT_EQ(z10.at("robots").at("robot1").at("instructions").back().at("zone"), "FINE");
  options.zone = "z7";
  EXPECT_THROW(rrcTrajectoryJson(barLab(), trajectory, options), std::invalid_argument);
}

TEST(TrajectoryFormats, RrcSpeedOfAKnownGantryMove) {
  // robot1's Y carriage moves 0.5 m from rest to rest: at 0.25 x 1 m/s and 0.25 x 1 m/s^2 it
  // accelerates for 1 s over 0.125 m, cruises 0.25 m in 1 s and brakes for 1 s: 3 s, and both the
  // TCP and the gantry move at 250 mm/s in every cruising segment.
  const Eigen::VectorXd start = startConfiguration();
  Eigen::VectorXd goal = start;
  goal[1] += 0.5;  // robot1_joint_EA_Y
  const planning::TimedTrajectory trajectory =
      planning::timeParameterize(barLab(), planning::straightLine(start, goal, 5, 4.0), 1.0);
  ASSERT_NEAR(trajectory.duration_s, 3.0, 0.05);
  const planning::TimedTrajectory at10 = resampleTrajectory(trajectory, 10.0);
  const json rrc = rrcTrajectoryJson(barLab(), at10);
  const json& moves = rrc.at("robots").at("robot1").at("instructions");
  ASSERT_EQ(moves.size(), at10.samples.size() - 1);
  // Each segment's speed is what it covers in its 0.1 s (rounded up to 0.1 mm/s): about
  // 250 mm/s while cruising (the timing keeps 1 % inside the limits), never more.
  int cruising = 0;
  for (std::size_t i = 0; i < moves.size(); ++i) {
    const double covered = 1e3 * (at10.samples[i + 1].q[1] - at10.samples[i].q[1]);
    const double dt = at10.samples[i + 1].t - at10.samples[i].t;
    const double speed = moves[i].at("speed").get<double>();
    EXPECT_GE(speed, covered / dt - 1e-6) << i;
    EXPECT_LE(speed, 250.0 + 0.1) << i;
    if (speed >= 245.0) ++cruising;
  }
  EXPECT_GE(cruising, 8);  // about 1 s of cruising at 10 Hz
  EXPECT_DOUBLE_EQ(moves.back().at("ext_axes")[1], 3500.0);
  EXPECT_EQ(rrc.at("robots").at("robot2").at("instructions").size(), 1u);
  EXPECT_EQ(rrc.at("sync")[0].at("instructions").at("robot1"), moves.size() - 1);
}

TEST(TrajectoryFormats, RrcSpeedsNeverHoldTheRobotsBack) {
  // Both robots move rest to rest: equal instruction lists, and at each instruction's speed
  // every robot covers its segment (TCP and gantry) no slower than the timed trajectory does.
  const planning::TimedTrajectory trajectory =
      resampleTrajectory(restToRest(startConfiguration(), bothRobotsGoal()), 20.0);
  const json rrc = rrcTrajectoryJson(barLab(), trajectory);
  const std::size_t n = trajectory.samples.size();
  robot::KinematicsWorkspace ws(barLab());
  for (const char* name : {"robot1", "robot2"}) {
    const json& moves = rrc.at("robots").at(name).at("instructions");
    ASSERT_EQ(moves.size(), n - 1) << name;
    EXPECT_EQ(rrc.at("sync")[0].at("instructions").at(name), n - 2);
    const robot::Tool& tool = *barLab().findToolOfGroup(name);
    const int x_axis = barLab().findGroup(name)->q_indices[0];  // EA_X, EA_Y, EA_Z first
    double peak_speed = 0.0;
    for (std::size_t i = 0; i < moves.size(); ++i) {
      const planning::TimedSample& a = trajectory.samples[i];
      const planning::TimedSample& b = trajectory.samples[i + 1];
      robot::forwardKinematics(barLab(), ws, a.q);
      const Eigen::Vector3d p_a = (ws.X_WL(tool.link) * tool.X_LT).translation();
      robot::forwardKinematics(barLab(), ws, b.q);
      const Eigen::Vector3d p_b = (ws.X_WL(tool.link) * tool.X_LT).translation();
      const double gantry = (b.q.segment<3>(x_axis) - a.q.segment<3>(x_axis)).norm();
      const double needed = 1000.0 * std::max((p_b - p_a).norm(), gantry) / (b.t - a.t);
      const double speed = moves[i].at("speed").get<double>();
      EXPECT_GE(speed, std::max(needed, 1.0) - 1e-9) << name << " " << i;
      EXPECT_LT(speed, std::max(needed, 1.0) + 0.1 + 1e-9) << name << " " << i;
      EXPECT_DOUBLE_EQ(std::round(speed * 10.0) / 10.0, speed);  // to 0.1 mm/s
      peak_speed = std::max(peak_speed, speed);
    }
    EXPECT_GT(peak_speed, 50.0) << name;
  }
}

TEST(TrajectoryFormats, RrcNeedsGantryArmsWithTools) {
  // One prismatic joint: no gantry-and-arm group to write.
  robot::Link root;
  root.name = "base";
  robot::Link slider_link;
  slider_link.name = "carriage";
  slider_link.parent_joint = 0;
  robot::Joint slider;
  slider.name = "slider";
  slider.type = robot::JointType::kPrismatic;
  slider.parent_link = 0;
  slider.child_link = 1;
  slider.X_PJ = Eigen::Isometry3d::Identity();
  slider.axis_J = Eigen::Vector3d::UnitX();
  slider.limits = {0.0, 1.0, 1.0, 1.0};
  slider.q_index = 0;
  const robot::RobotModel rail("rail", {root, slider_link}, {slider}, {{"arm", {0}}}, {});
  planning::TimedTrajectory trajectory;
  for (int k = 0; k < 2; ++k) {
    trajectory.samples.push_back({0.5 * k, Eigen::VectorXd::Constant(1, 0.2 * k),
                                  Eigen::VectorXd::Zero(1), Eigen::VectorXd::Zero(1)});
  }
  const ApiError e = rejected([&] { rrcTrajectoryJson(rail, trajectory); });
  EXPECT_EQ(e.code(), ErrorCode::kInvalidRequest);
  EXPECT_EQ(e.path(), "/query/format");
  EXPECT_NE(e.detail().find("group 'arm' has joint 'slider'"), std::string::npos) << e.detail();
  // Samples of the wrong size for the model.
  EXPECT_THROW(rrcTrajectoryJson(barLab(), trajectory), std::invalid_argument);
  EXPECT_THROW(csvTrajectory(barLab(), trajectory), std::invalid_argument);
  // The CSV of that little robot, exactly.
  EXPECT_EQ(csvTrajectory(rail, trajectory), "t,slider\n0,0\n0.5,0.2\n");
}

TEST(TrajectoryFormats, CsvRowsReadBackExactly) {
  const planning::TimedTrajectory trajectory =
      resampleTrajectory(restToRest(startConfiguration(), bothRobotsGoal()), 10.0);
  const std::string csv = csvTrajectory(barLab(), trajectory);
  ASSERT_FALSE(csv.empty());
  EXPECT_EQ(csv.back(), '\n');
  EXPECT_EQ(csv.find('\r'), std::string::npos);
  EXPECT_EQ(csv.find(' '), std::string::npos);
  std::istringstream lines(csv);
  std::string line;
  ASSERT_TRUE(std::getline(lines, line));
  std::string header = "t";
  for (int i = 0; i < 18; ++i) header += "," + barLab().actuatedJoint(i).name;
  EXPECT_EQ(line, header);
  EXPECT_EQ(
      line.rfind("t,bridge1_joint_EA_X,robot1_joint_EA_Y,robot1_joint_EA_Z,robot1_joint_1,", 0),
      0u);
  std::size_t rows = 0;
  while (std::getline(lines, line)) {
    ASSERT_LT(rows, trajectory.samples.size());
    const planning::TimedSample& s = trajectory.samples[rows];
    std::vector<double> values;
    std::istringstream fields(line);
    std::string field;
    while (std::getline(fields, field, ',')) {
      char* end = nullptr;
      values.push_back(std::strtod(field.c_str(), &end));
      EXPECT_EQ(*end, '\0') << field;
    }
    ASSERT_EQ(values.size(), 19u) << rows;
    EXPECT_EQ(values[0], s.t) << rows;  // shortest round-trip text: exact
    for (int i = 0; i < 18; ++i) EXPECT_EQ(values[1 + i], s.q[i]) << rows << " " << i;
    ++rows;
  }
  EXPECT_EQ(rows, trajectory.samples.size());
}

}  // namespace
}  // namespace cast::api
