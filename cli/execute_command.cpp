#include "execute_command.hpp"

#include "arguments.hpp"
#include "cast/planning/execution.hpp"
#include "execution_tables.hpp"

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <stdexcept>

namespace cast::cli {
namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

// The server's answer, or a runtime_error naming the request and the server's message.
class Server {
 public:
  Server(const std::string& url, const std::string& token) : client_(url), url_(url) {
    if (!client_.is_valid())
      throw UsageError("--url: expected http://HOST:PORT, got '" + url + "'");
    client_.set_read_timeout(std::chrono::seconds(600));
    if (!token.empty()) client_.set_bearer_token_auth(token);
  }
  const std::string& url() const { return url_; }

  // The status and body of a request (nothing read when the server cannot be reached).
  std::pair<int, json> request(const std::string& method, const std::string& path,
                               const json& body = nullptr) {
    httplib::Result res =
        method == "GET" ? client_.Get(path)
        : method == "DELETE"
            ? client_.Delete(path)
            : client_.Post(path, body.is_null() ? "" : body.dump(), "application/json");
    if (!res) {
      throw std::runtime_error(method + " " + path + ": cannot reach cast-server at " + url_ +
                               " (" + httplib::to_string(res.error()) + ")");
    }
    json parsed = json::parse(res->body, nullptr, false);
    return {res->status, parsed.is_discarded() ? json(res->body) : parsed};
  }
  json expect(const std::string& method, const std::string& path, int status,
              const json& body = nullptr) {
    auto [got, answer] = request(method, path, body);
    if (got != status) {
      throw std::runtime_error(method + " " + path + ": " + std::to_string(got) + " " +
                               answer.dump().substr(0, 400));
    }
    return answer;
  }

 private:
  httplib::Client client_;
  std::string url_;
};

// A compas_fab trajectory as (time, configuration) points.
struct Timeline {
  double start_s = 0.0;  // execution time of its first point
  std::vector<double> t;
  std::vector<Eigen::VectorXd> q, qd;
};

Timeline timelineOf(const json& remainder) {
  Timeline out;
  out.start_s = remainder.at("start_s").get<double>();
  for (const json& point : remainder.at("trajectory").at("data").at("points")) {
    const json& time = point.at("time_from_start");
    out.t.push_back(time.at("secs").get<double>() + 1e-9 * time.at("nsecs").get<double>());
    const auto values = point.at("joint_values").get<std::vector<double>>();
    out.q.push_back(
        Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size())));
    const auto velocities = point.at("velocities").get<std::vector<double>>();
    out.qd.push_back(Eigen::Map<const Eigen::VectorXd>(
        velocities.data(), static_cast<Eigen::Index>(velocities.size())));
  }
  if (out.t.empty()) throw std::runtime_error("the server offered a remainder without points");
  return out;
}

// An execution of cast-server as the simulated cell meets it. Between two points the remainder
// is linear, as MotionExecution::plannedAt has it in process.
class HttpLink final : public planning::ExecutionLink {
 public:
  HttpLink(Server& server, const json& started)
      : server_(server),
        path_("/v1/executions/" + started.at("execution").get<std::string>() + "/measurements"),
        offered_(timelineOf(started.at("remainder"))) {}

  Eigen::VectorXd plannedAt(double t) const override {
    const double local = t - offered_.start_s;
    if (local <= offered_.t.front()) return offered_.q.front();
    if (local >= offered_.t.back()) return offered_.q.back();
    return between(offered_.q, local);
  }
  Eigen::VectorXd velocityAt(double t) const override {
    const double local = t - offered_.start_s;
    if (local < offered_.t.front() || local > offered_.t.back()) {
      return Eigen::VectorXd::Zero(offered_.qd.front().size());
    }
    if (local == offered_.t.back()) return offered_.qd.back();
    return between(offered_.qd, local);
  }
  double endTime() const override { return offered_.start_s + offered_.t.back(); }

  planning::ExecutionUpdate apply(const planning::ExecutionMeasurement& m) override {
    const json body = {
        {"measurements",
         json::array({{{"t", m.t},
                       {"joint_values", std::vector<double>(m.q.data(), m.q.data() + m.q.size())},
                       {"sigma", m.sigma_q[0]}}})}};
    const auto sent = Clock::now();
    auto [status, answer] = server_.request("POST", path_, body);
    round_trips_.push_back(std::chrono::duration<double, std::milli>(Clock::now() - sent).count());
    if (status == 422 && answer.is_object() && answer.contains("error")) {
      throw planning::MeasurementRefused(planning::MeasurementRefused::Reason::kFarFromPlan, 0,
                                         answer.at("error").value("message", answer.dump()));
    }
    if (status != 200) {
      throw std::runtime_error("POST " + path_ + ": " + std::to_string(status) + " " +
                               answer.dump().substr(0, 400));
    }
    planning::ExecutionUpdate update;
    update.batch = answer.at("batch");
    update.t_now = answer.at("t_now");
    update.deviation = answer.at("deviation").at("max");
    update.update_ms = answer.at("update_ms");
    update.estimator_ms = answer.at("estimator_ms");
    update.replan_ms = answer.at("replan_ms");
    update.replanned = answer.at("replanned");
    if (!update.replanned) update.refused = answer.at("refused").get<std::string>();
    update.measured_obstacle_m = answer.at("measured_clearance_m").at("obstacle");
    if (update.replanned) offered_ = timelineOf(answer.at("remainder"));
    return update;
  }

  double roundTripMedianMs() {
    if (round_trips_.empty()) return 0.0;
    std::sort(round_trips_.begin(), round_trips_.end());
    return round_trips_[round_trips_.size() / 2];
  }

 private:
  // Linear between the two points around local time `local` (inside the timeline).
  Eigen::VectorXd between(const std::vector<Eigen::VectorXd>& values, double local) const {
    const auto next = std::upper_bound(offered_.t.begin(), offered_.t.end(), local);
    const auto b = static_cast<std::size_t>(next - offered_.t.begin());
    if (b == 0) return values.front();
    const double w = (local - offered_.t[b - 1]) / (offered_.t[b] - offered_.t[b - 1]);
    return (1.0 - w) * values[b - 1] + w * values[b];
  }

  Server& server_;
  std::string path_;
  Timeline offered_;
  std::vector<double> round_trips_;
};

struct Target {
  std::string plan;
  std::size_t number = 0;
  std::string step, name;
};

// The planned maneuvers of a finished assembly, or the plans named on the command line.
std::vector<Target> targets(Server& server, const Arguments& arguments) {
  std::vector<Target> out;
  if (const std::optional<std::string> assembly = arguments.value("assembly")) {
    if (!arguments.positionals().empty()) {
      throw UsageError("execute: give --assembly or plan ids, not both");
    }
    const json stored = server.expect("GET", "/v1/assemblies/" + *assembly, 200);
    if (stored.at("state") != "succeeded") {
      throw std::runtime_error("assembly '" + *assembly + "' is " +
                               stored.at("state").get<std::string>() + ", not succeeded");
    }
    const json& maneuvers = stored.at("result").at("maneuvers");
    for (std::size_t k = 0; k < maneuvers.size(); ++k) {
      const json& m = maneuvers[k];
      if (m.value("kind", "") != "planned" || !m.contains("plan")) continue;
      out.push_back({m.at("plan"), k + 1, m.at("step"), m.at("name")});
    }
  } else {
    for (const std::string& plan : arguments.positionals()) {
      out.push_back({plan, out.size() + 1, "plans", plan});
    }
  }
  if (out.empty()) throw UsageError("execute: expected --assembly ID or at least one plan id");
  return out;
}

json summaryJson(const ExecutedManeuver& m, const Target& target, const std::string& execution) {
  const planning::ExecutionSummary& e = m.summary;
  return {{"number", m.number},
          {"plan", target.plan},
          {"execution", execution},
          {"step", m.step},
          {"name", m.name},
          {"updates", e.updates},
          {"update_median_ms", e.update_median_ms},
          {"update_p99_ms", e.update_p99_ms},
          {"round_trip_median_ms", m.round_trip_median_ms.value_or(0.0)},
          {"deviation_mean", e.deviation_mean},
          {"deviation_max", e.deviation_max},
          {"start_gap_median", e.start_gap_median},
          {"start_gap_max", e.start_gap_max},
          {"velocity_jump_max", e.velocity_jump_max},
          {"remainders_offered", e.replanned},
          {"remainders_refused", e.refused},
          {"measurements_flagged", e.flagged},
          {"measurements_dropped", e.dropped},
          {"bumps", e.bumps},
          {"executed_obstacle_m", e.executed_obstacle_m},
          {"planned_s", e.planned_s},
          {"executed_s", e.executed_s}};
}

}  // namespace

int runExecute(std::span<const std::string> args) {
  std::vector<std::string> allowed = {"url", "token", "robot", "assembly", "rate", "format"};
  allowed.insert(allowed.end(), cellOptionNames().begin(), cellOptionNames().end());
  const Arguments arguments(args, allowed);
  const std::optional<std::string> url = arguments.value("url");
  if (!url) throw UsageError("execute: expected --url http://HOST:PORT of a cast-server");
  const double rate_hz = parseRate(arguments.value("rate").value_or("10"), "--rate");
  const std::string format = arguments.value("format").value_or("json");
  if (format != "json" && format != "table") {
    throw UsageError("--format: expected 'json' or 'table', got '" + format + "'");
  }
  const planning::CellOptions cell = cellArguments(arguments);
  const char* env_token = std::getenv("CAST_TOKEN");
  Server server(*url, arguments.value("token").value_or(env_token != nullptr ? env_token : ""));
  const std::vector<Target> plans = targets(server, arguments);
  const std::shared_ptr<const robot::RobotModel> model =
      loadRobotArgument(arguments.value("robot"));

  std::vector<ExecutedManeuver> executed;
  std::vector<std::string> executions;  // their ids
  for (std::size_t i = 0; i < plans.size(); ++i) {
    const Target& target = plans[i];
    const json started = server.expect("POST", "/v1/plans/" + target.plan + "/executions", 201);
    HttpLink link(server, started);
    std::cerr << "[" << i + 1 << "/" << plans.size() << "] " << target.step << ": " << target.name
              << " (" << target.plan << ", " << started.at("execution").get<std::string>() << ")\n";
    planning::CellOptions maneuver_cell = cell;
    maneuver_cell.seed += target.number;  // each maneuver its own bumps and noise
    planning::ExecutionSummary summary =
        planning::runSimulatedCell(link, *model, link.plannedAt(0.0), rate_hz, maneuver_cell);
    executions.push_back(started.at("execution"));
    server.expect("DELETE", "/v1/executions/" + executions.back(), 200);
    executed.push_back(
        {target.number, target.step, target.name, std::move(summary), link.roundTripMedianMs()});
  }
  if (format == "table") {
    printExecutionTables(std::cout, rate_hz, "cast-server at " + server.url(), executed);
  } else {
    json out = json::array();
    for (std::size_t i = 0; i < executed.size(); ++i) {
      out.push_back(summaryJson(executed[i], plans[i], executions[i]));
    }
    std::cout << json{{"rate_hz", rate_hz}, {"maneuvers", out}}.dump(2) << "\n";
  }
  return 0;
}

}  // namespace cast::cli
