// Executions over HTTP on the real server: a plan is executed with streamed measurements; each
// accepted batch re-plans the rest; times that do not increase and measurements far from the
// plan are refused with typed errors and leave no trace; the mesh certificate of a new remainder
// follows in the background; after a restart the execution resumes from its stored plan and
// measurements with the same estimate; DELETE ends it, and its event stream says so.

#include "cast/planning/simulated_cell.hpp"
#include "cast/robot/builtin_robots.hpp"
#include "scene_fixtures.hpp"
#include "support/command.hpp"

#include <Eigen/Core>

#include <chrono>
#include <fstream>
#include <iostream>
#include <cmath>
#include <thread>

namespace {

using namespace cast_test;
using cast::testing::CommandRun;
using cast::testing::runCommand;

// The configuration of a compas_fab trajectory at time t (the nearest point at or before it).
std::vector<double> configurationAt(const json& trajectory, double t) {
  std::vector<double> q;
  const json& data = trajectory.contains("data") ? trajectory.at("data") : trajectory;
  for (const json& point : data.at("points")) {
    const double at = point.at("time_from_start").at("secs").get<double>() +
                      1e-9 * point.at("time_from_start").at("nsecs").get<double>();
    if (at > t + 1e-9 && !q.empty()) break;
    q = point.at("joint_values").get<std::vector<double>>();
  }
  return q;
}

// The time of the trajectory's last point at or before t.
double sampleTimeNear(const json& trajectory, double t) {
  double found = 0.0;
  for (const json& point : trajectory.at("data").at("points")) {
    const double at = point.at("time_from_start").at("secs").get<double>() +
                      1e-9 * point.at("time_from_start").at("nsecs").get<double>();
    if (at > t) break;
    found = at;
  }
  return found;
}

json measurement(double t, std::vector<double> q) {
  return {{"measurements", json::array({{{"t", t}, {"joint_values", q}}})}};
}

TEST(Executions, MeasurementsReplanTheRestAndAnExecutionSurvivesARestart) {
  DataDir dir;
  std::string execution;
  json estimate;
  json certified;  // remainder 2's certificate, before the restart
  json first_remainder;
  json offered;  // the remainder offered by the last update
  {
    ServerProcess server(dir.args());
    auto client = server.client();
    const std::string scene = createScene(client).at("id");
    const auto planned = postJson(client, "/v1/plans", planBody(scene, turnGoal(0.4)));
    ASSERT_TRUE(planned);
    ASSERT_EQ(planned->status, 200) << planned->body;
    const std::string plan = json::parse(planned->body).at("id");

    const auto started = client.Post(("/v1/plans/" + plan + "/executions").c_str());
    ASSERT_TRUE(started);
    ASSERT_EQ(started->status, 201) << started->body;
    const json start = json::parse(started->body);
    execution = start.at("execution");
    first_remainder = start.at("remainder");
    EXPECT_EQ(first_remainder.at("revision"), 1);
    const double duration = first_remainder.at("duration_s");
    ASSERT_GT(duration, 0.5);

    // robot1's first axis (stacked joint 3) lags the plan by 0.01 rad at a quarter of the way.
    const double t1 = sampleTimeNear(first_remainder.at("trajectory"), 0.25 * duration);
    std::vector<double> q1 = configurationAt(first_remainder.at("trajectory"), t1);
    q1[3] -= 0.01;
    const auto updated =
        postJson(client, "/v1/executions/" + execution + "/measurements", measurement(t1, q1));
    ASSERT_TRUE(updated);
    ASSERT_EQ(updated->status, 200) << updated->body;
    const json update = json::parse(updated->body);
    EXPECT_EQ(update.at("batch"), 1);
    EXPECT_EQ(update.at("replanned"), true) << update.dump();
    EXPECT_EQ(update.at("remainder").at("revision"), 2);
    offered = update.at("remainder");
    EXPECT_DOUBLE_EQ(update.at("remainder").at("start_s").get<double>(), t1);
    EXPECT_NEAR(update.at("deviation").at("max").get<double>(), 0.01, 1e-6);
    EXPECT_EQ(update.at("deviation").at("joint"), "robot1_joint_1");
    EXPECT_GT(update.at("clearance_m").at("obstacle").get<double>(), 0.0);
    EXPECT_GT(update.at("update_ms").get<double>(), 0.0);
    // The rest starts where the robot is: within 3 sigma (1.5 mrad) of the measurement.
    const std::vector<double> rest0 = configurationAt(update.at("remainder").at("trajectory"), 0.0);
    for (std::size_t j = 0; j < q1.size(); ++j) EXPECT_NEAR(rest0[j], q1[j], 1.5e-3) << j;

    // Refused, and nothing stored: a time at or before the last one, a measurement far off.
    expectError(
        postJson(client, "/v1/executions/" + execution + "/measurements", measurement(t1, q1)), 409,
        -109, "MEASUREMENT_OUT_OF_ORDER");
    std::vector<double> far = q1;
    far[0] += 0.6;  // bridge1 60 cm away from where the plan has it
    expectError(postJson(client, "/v1/executions/" + execution + "/measurements",
                         measurement(t1 + 0.1, far)),
                422, -110, "MEASUREMENT_FAR_FROM_PLAN");
    expectError(
        postJson(client, "/v1/executions/" + execution + "/measurements",
                 json{{"measurements",
                       json::array({{{"t", t1 + 0.1}, {"joint_values", q1}, {"sigma", -1.0}}})}}),
        400, -100, "INVALID_REQUEST");
    // The mesh certificate of remainder 2 follows in the background.
    json status = getJson(client, "/v1/executions/" + execution);
    for (int i = 0; i < 600 && status.at("certificate").at("revision") != 2; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      status = getJson(client, "/v1/executions/" + execution);
    }
    const json& certificate = status.at("certificate");
    certified = certificate;
    ASSERT_EQ(certificate.at("revision"), 2) << status.dump();
    EXPECT_TRUE(certificate.at("passed").get<bool>()) << certificate.dump();
    EXPECT_GT(certificate.at("obstacle_m").get<double>(), 0.0);
    EXPECT_EQ(status.at("batches"), 1);
    EXPECT_EQ(status.at("state"), "running");
    estimate = status.at("estimate");
  }  // the server stops

  ServerProcess restarted(dir.args());
  auto client = restarted.client();
  json status = getJson(client, "/v1/executions/" + execution);
  EXPECT_EQ(status.at("batches"), 1);
  EXPECT_EQ(status.at("remainder").at("revision"), 2);
  EXPECT_EQ(status.at("estimate"), estimate);  // replayed to the same numbers
  // Remainder 2's certificate is not stored: it is certified again, to the same answer.
  for (int i = 0; i < 600 && !status.at("certificate").is_object(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    status = getJson(client, "/v1/executions/" + execution);
  }
  ASSERT_TRUE(status.at("certificate").is_object()) << status.dump();
  EXPECT_EQ(status.at("certificate"), certified) << status.dump();
  const double t2 = status.at("t_last").get<double>() + 0.5;
  // Where the remainder offered before the restart has the robot then.
  std::vector<double> q2 =
      configurationAt(offered.at("trajectory"), t2 - offered.at("start_s").get<double>());
  const auto next =
      postJson(client, "/v1/executions/" + execution + "/measurements", measurement(t2, q2));
  ASSERT_TRUE(next);
  ASSERT_EQ(next->status, 200) << next->body;
  EXPECT_EQ(json::parse(next->body).at("batch"), 2);

  const auto ended = client.Delete(("/v1/executions/" + execution).c_str());
  ASSERT_TRUE(ended);
  EXPECT_EQ(ended->status, 200);
  EXPECT_EQ(json::parse(ended->body).at("state"), "ended");
  expectError(client.Delete(("/v1/executions/" + execution).c_str()), 409, -100, "INVALID_REQUEST");
  // The events of an ended execution: its end, and the stream closes.
  const auto events = client.Get(("/v1/executions/" + execution + "/events").c_str());
  ASSERT_TRUE(events);
  EXPECT_EQ(events->status, 200);
  EXPECT_EQ(events->body.rfind("event: ended\n", 0), 0u) << events->body;
  expectError(
      postJson(client, "/v1/executions/" + execution + "/measurements", measurement(t2 + 1.0, q2)),
      409, -100, "INVALID_REQUEST");
  expectHealthy(restarted);
}

TEST(Executions, RunningExecutionsAreBoundedAndEndingOneMakesRoom) {
  ServerProcess server({});
  auto client = server.client();
  const json planned = planTurn(client, createScene(client).at("id"), 0.2);
  const std::string path = "/v1/plans/" + planned.at("id").get<std::string>() + "/executions";
  std::string first;
  for (int i = 0; i < 32; ++i) {
    const auto started = client.Post(path.c_str());
    ASSERT_TRUE(started);
    ASSERT_EQ(started->status, 201) << started->body;
    if (i == 0) first = json::parse(started->body).at("execution");
  }
  expectError(client.Post(path.c_str()), 429, -106, "OVERLOADED");
  ASSERT_EQ(client.Delete(("/v1/executions/" + first).c_str())->status, 200);
  const auto again = client.Post(path.c_str());
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 201) << again->body;
  EXPECT_EQ(getJson(client, "/v1/executions/" + first).at("state"), "ended");  // still readable
  expectHealthy(server);
}

TEST(Executions, AnAssemblyManeuverIsExecutedInTheSceneItWasPlannedIn) {
  // A scripted lift, then a planned turn from where the lift ended: the turn's execution is
  // rebuilt from the stored assembly (its scene, the maneuvers before it replayed).
  ServerProcess server({});
  auto client = server.client();
  const json assembly = assemblyBody(json::array(
      {{{"name", "lift and turn"},
        {"maneuvers",
         json::array({{{"name", "lift"},
                       {"scripted",
                        {{"group", "robot1"}, {"joint", "robot1_joint_EA_Z"}, {"delta", -0.05}}}},
                      {{"name", "turn robot1"}, {"goal", turnGoal(0.3)}}})}}}));
  const auto accepted = postJson(client, "/v1/assemblies", assembly);
  ASSERT_TRUE(accepted);
  ASSERT_EQ(accepted->status, 202) << accepted->body;
  const json ids = json::parse(accepted->body);
  ASSERT_EQ(waitUntilFinished(client, ids.at("job")).at("state"), "succeeded");
  const json maneuvers = getJson(client, "/v1/assemblies/" + ids.at("assembly").get<std::string>())
                             .at("result")
                             .at("maneuvers");
  ASSERT_EQ(maneuvers.size(), 2u);
  const std::string lift = maneuvers.at(0).at("plan");
  const std::string turn = maneuvers.at(1).at("plan");

  // The turn's scene, replayed: the scene's objects, nothing carried; its clearance over time.
  const json scene = getJson(client, "/v1/plans/" + turn + "/scene");
  EXPECT_EQ(scene.at("objects").size(), smallScene().at("objects").size()) << scene.dump();
  EXPECT_TRUE(scene.at("carried").empty());
  const json clearance = getJson(client, "/v1/plans/" + turn + "/clearance?t=0");
  EXPECT_GT(clearance.at("clearance").at(0).at("obstacle").at("distance_m").get<double>(), 0.0);

  const auto refused = client.Post(("/v1/plans/" + lift + "/executions").c_str());
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 409) << refused->body;
  EXPECT_NE(refused->body.find("scripted move"), std::string::npos) << refused->body;

  const auto started = client.Post(("/v1/plans/" + turn + "/executions").c_str());
  ASSERT_TRUE(started);
  ASSERT_EQ(started->status, 201) << started->body;
  const json start = json::parse(started->body);
  const json& trajectory = start.at("remainder").at("trajectory");
  // The turn starts where the lift ended: robot1's z axis (stacked joint 2) 5 cm lower.
  EXPECT_NEAR(configurationAt(trajectory, 0.0)[2], startValues()[2] - 0.05, 1e-9);
  const double t =
      sampleTimeNear(trajectory, 0.5 * start.at("remainder").at("duration_s").get<double>());
  std::vector<double> q = configurationAt(trajectory, t);
  q[3] += 0.005;
  const auto updated = postJson(
      client, "/v1/executions/" + start.at("execution").get<std::string>() + "/measurements",
      measurement(t, q));
  ASSERT_TRUE(updated);
  ASSERT_EQ(updated->status, 200) << updated->body;
  const json update = json::parse(updated->body);
  EXPECT_TRUE(update.at("replanned").get<bool>()) << update.dump();
  EXPECT_EQ(update.at("remainder").at("revision"), 2);
  EXPECT_GT(update.at("clearance_m").at("obstacle").get<double>(), 0.0);
  expectHealthy(server);
}

CommandRun castCli(const std::string& args) {
  return runCommand(std::string(CAST_CLI) + " " + args);
}

TEST(Executions, CastExecuteStreamsTheSimulatedCellsMeasurementsToTheServer) {
  ServerProcess server({});
  auto client = server.client();
  const json plan = planTurn(client, createScene(client).at("id"), 0.4);
  const std::string url = "http://127.0.0.1:" + std::to_string(server.port());

  const CommandRun run = castCli("execute --url " + url + " --rate 20 --format json " +
                                 plan.at("id").get<std::string>());
  ASSERT_EQ(run.status, 0) << run.err;
  const json answer = json::parse(run.out);
  EXPECT_EQ(answer.at("rate_hz"), 20.0);
  ASSERT_EQ(answer.at("maneuvers").size(), 1u);
  const json& m = answer.at("maneuvers").at(0);
  EXPECT_NEAR(m.at("planned_s").get<double>(), plan.at("duration_s").get<double>(), 1e-6);
  // One report every 1/20 s until the motion ended, each folded in, flagged or dropped.
  const int reports = m.at("updates").get<int>() + m.at("measurements_flagged").get<int>() +
                      m.at("measurements_dropped").get<int>();
  EXPECT_LE(m.at("start_gap_max").get<double>(), 1.5e-3);  // 3 sigma
  EXPECT_GE(m.at("bumps").get<int>(), 0);
  EXPECT_NEAR(reports, std::floor(m.at("executed_s").get<double>() * 20.0 + 1e-9), 1.0);
  EXPECT_GE(m.at("executed_s").get<double>(), 0.9 * m.at("planned_s").get<double>());
  EXPECT_GT(m.at("updates").get<int>(), 10);
  EXPECT_GE(m.at("remainders_offered").get<int>(), 1);
  EXPECT_GT(m.at("executed_obstacle_m").get<double>(), 0.0);
  EXPECT_GT(m.at("update_median_ms").get<double>(), 0.0);
  EXPECT_GE(m.at("round_trip_median_ms").get<double>(), m.at("update_median_ms").get<double>());
  // The execution was ended, and its measurements are on the server.
  const json execution = getJson(client, "/v1/executions/" + m.at("execution").get<std::string>());
  EXPECT_EQ(execution.at("state"), "ended");
  EXPECT_EQ(execution.at("batches"), m.at("updates"));

  // Bad arguments are usage errors (2); a server that is not there is a failure (1) saying so.
  const CommandRun no_url = castCli("execute p_x");
  EXPECT_EQ(no_url.status, 2);
  EXPECT_NE(no_url.err.find("--url"), std::string::npos) << no_url.err;
  const CommandRun bad_rate = castCli("execute --url " + url + " --rate 0 p_x");
  EXPECT_EQ(bad_rate.status, 2);
  EXPECT_NE(bad_rate.err.find("--rate: expected a rate in Hz within 1-1000, got '0'"),
            std::string::npos)
      << bad_rate.err;
  const CommandRun bad_lag = castCli("execute --url " + url + " --following-error 0.5 p_x");
  EXPECT_EQ(bad_lag.status, 2);
  EXPECT_NE(bad_lag.err.find("--following-error: expected a number from 0.00 to 0.08, got '0.5'"),
            std::string::npos)
      << bad_lag.err;
  const CommandRun bad_drop = castCli("execute --url " + url + " --drop 1 p_x");
  EXPECT_EQ(bad_drop.status, 2);
  EXPECT_NE(bad_drop.err.find("--drop: expected a number from 0.00 to below 1.00, got '1'"),
            std::string::npos)
      << bad_drop.err;
  const CommandRun unknown = castCli("execute --url " + url + " p_nosuchplan");
  EXPECT_EQ(unknown.status, 1);
  EXPECT_NE(unknown.err.find("404"), std::string::npos) << unknown.err;
  const CommandRun away = castCli("execute --url http://127.0.0.1:1 p_x");
  EXPECT_EQ(away.status, 1);
  EXPECT_NE(away.err.find("cannot reach cast-server"), std::string::npos) << away.err;
  expectHealthy(server);
}

// The remainders of a cell that lags like a heavy gantry (2 cm behind its command at the
// example's speed) and is bumped once (robot1's Y carriage 3 cm off at one measurement), every
// joint sent at 4 Hz with the default sigma (5e-4), each offered remainder followed: every
// remainder starts within 3 sigma of the measurement it answers, with the velocity the robot
// had, and the last one at the plan's goal; after a restart the execution replays to the same
// estimate.
TEST(Executions, ALaggingBumpedCellIsFollowedFromWhereItIs) {
  DataDir dir;
  std::string execution;
  json estimate;
  {
    ServerProcess server(dir.args());
    auto client = server.client();
    std::ifstream in(std::string(CAST_SOURCE_DIR) + "/examples/post_and_lintel/plan.json");
    const json request = json::parse(in);
    const auto planned = postJson(client, "/v1/plans", request);
    ASSERT_TRUE(planned);
    ASSERT_EQ(planned->status, 200) << planned->body.substr(0, 400);
    const json plan = json::parse(planned->body);
    const auto started =
        client.Post(("/v1/plans/" + plan.at("id").get<std::string>() + "/executions").c_str());
    ASSERT_TRUE(started);
    ASSERT_EQ(started->status, 201) << started->body;
    json remainder = json::parse(started->body).at("remainder");
    execution = json::parse(started->body).at("execution");

    const auto model = cast::robot::loadBuiltinRobot("bar_lab");
    const std::vector<double> goal = plan.at("goal").at("joint_values").get<std::vector<double>>();
    auto point = [](const json& r, double t, bool velocity) {  // linear between points
      const json& points = r.at("trajectory").at("data").at("points");
      const double local = t - r.at("start_s").get<double>();
      auto time = [](const json& p) {
        return p.at("time_from_start").at("secs").get<double>() +
               1e-9 * p.at("time_from_start").at("nsecs").get<double>();
      };
      auto values = [&](const json& p) {
        const auto v = p.at(velocity ? "velocities" : "joint_values").get<std::vector<double>>();
        return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(v.data(), v.size()));
      };
      if (local <= time(points.front())) return values(points.front());
      for (std::size_t k = 1; k < points.size(); ++k) {
        if (local <= time(points[k])) {
          const double w = (local - time(points[k - 1])) / (time(points[k]) - time(points[k - 1]));
          return Eigen::VectorXd((1.0 - w) * values(points[k - 1]) + w * values(points[k]));
        }
      }
      return values(points.back());
    };
    cast::planning::CellOptions options = cast::planning::CellOptions::ideal();
    options.gantry_lag_s = 0.08;
    options.following_error_s = 0.08;  // about 2 cm at the example's gantry speeds
    options.noise_m = 1e-4;
    options.noise_rad = 5e-5;
    cast::planning::SimulatedCell cell(*model, point(remainder, 0.0, false), options);
    double largest_lag = 0.0;
    double largest_gap = 0.0;
    int updates = 0;
    const Eigen::VectorXd velocity_limits = [&] {
      Eigen::VectorXd v(model->dof());
      for (int j = 0; j < model->dof(); ++j) v[j] = model->actuatedJoint(j).limits.velocity;
      return v;
    }();
    for (int n = 1;; ++n) {
      const double t = 0.25 * n;
      const double end =
          remainder.at("start_s").get<double>() + remainder.at("duration_s").get<double>();
      if (t >= end) break;
      auto command = [&](double time) { return point(remainder, time, false); };
      if (n == 8) {  // robot1's Y carriage (bridge1_joint_EA_Y) bumped just before the reading
        cell.advance(t - 0.002, command);
        cell.push(1, 0.03);
      }
      const Eigen::VectorXd q = cell.advance(t, command);
      const double off = (q - point(remainder, t, false)).cwiseAbs().maxCoeff();
      if (n == 8) {
        EXPECT_GT(off, 0.028);
      } else {
        largest_lag = std::max(largest_lag, off);
      }
      const Eigen::VectorXd before = point(remainder, t, true);
      const auto answer = postJson(
          client, "/v1/executions/" + execution + "/measurements",
          measurement(t, std::vector<double>(q.data(), q.data() + q.size())));
      ASSERT_TRUE(answer);
      ASSERT_EQ(answer->status, 200) << answer->body.substr(0, 400);
      const json update = json::parse(answer->body);
      ++updates;
      ASSERT_TRUE(update.at("replanned").get<bool>()) << update.dump().substr(0, 400);
      remainder = update.at("remainder");
      EXPECT_DOUBLE_EQ(remainder.at("start_s").get<double>(), t);
      const Eigen::VectorXd first = point(remainder, t, false);
      const double gap = (first - q).cwiseAbs().maxCoeff();
      largest_gap = std::max(largest_gap, gap);
      EXPECT_LE(gap, 1.5e-3) << "at t = " << t;  // 3 sigma
      // Its first velocity is within the limits and continues the one being executed (the
      // robot's, which follows it): no joint changes by more than a tenth of its limit.
      const Eigen::VectorXd velocity = point(remainder, t, true);
      EXPECT_TRUE((velocity.cwiseAbs().array() <= velocity_limits.array() + 1e-9).all());
      EXPECT_LE(((velocity - before).cwiseAbs().array() / velocity_limits.array()).maxCoeff(), 0.1)
          << "at t = " << t;
    }
    EXPECT_GT(updates, 15);
    EXPECT_GT(largest_lag, 0.018);  // the cell lagged about 2 cm behind its command
    std::cout << "largest lag " << largest_lag << " m, largest start gap " << largest_gap
              << " (rad or m)\n";
    // The last remainder ends at the plan's goal.
    const Eigen::VectorXd last = point(remainder, 1e9, false);
    for (std::size_t j = 0; j < goal.size(); ++j) EXPECT_NEAR(last[j], goal[j], 1e-3) << j;
    estimate = getJson(client, "/v1/executions/" + execution).at("estimate");
  }
  ServerProcess restarted(dir.args());
  auto client = restarted.client();
  EXPECT_EQ(getJson(client, "/v1/executions/" + execution).at("estimate"), estimate);
  expectHealthy(restarted);
}

TEST(Executions, UnknownPlansAndExecutionsAreNotFound) {
  ServerProcess server({});
  auto client = server.client();
  expectError(client.Post("/v1/plans/p_none/executions"), 404, -104, "NOT_FOUND");
  expectError(client.Get("/v1/executions/e_none"), 404, -104, "NOT_FOUND");
  expectError(postJson(client, "/v1/executions/e_none/measurements", measurement(1.0, {})), 404,
              -104, "NOT_FOUND");
  expectError(client.Delete("/v1/executions/e_none"), 404, -104, "NOT_FOUND");
  expectHealthy(server);
}

}  // namespace
