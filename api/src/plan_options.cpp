#include "cast/api/plan_options.hpp"

#include "cast/api/api_error.hpp"
#include "cast/api/json_path.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

namespace cast::api {
namespace {

using json = nlohmann::json;
using Type = PlanOption::Type;
using planning::PlanOptions;

[[noreturn]] void invalid(const std::string& path, const std::string& message) {
  throw ApiError(ErrorCode::kInvalidRequest, path, message);
}

// Every option of a plan request. Each entry's setter and getter are the only places that know
// where the option lives in planning::PlanOptions.
std::vector<PlanOption> makeTable() {
  return {
      {"support_states", Type::kInteger, 3, 1000, false, "",
       "support states N of the optimized trajectory", nullptr,
       [](PlanOptions& o, double v) { o.gpmp.support_states = static_cast<int>(v); },
       [](const PlanOptions& o) { return static_cast<double>(o.gpmp.support_states); }},
      {"interpolation", Type::kInteger, 0, 100, false, "",
       "the most cost points interpolated between two support states", nullptr,
       [](PlanOptions& o, double v) { o.gpmp.interpolation = static_cast<int>(v); },
       [](const PlanOptions& o) { return static_cast<double>(o.gpmp.interpolation); }},
      {"clearance_m", Type::kNumber, 0.0, 1.0, false, "m",
       "the clearance target (missing it is a warning); the optimizer's obstacle margin is "
       "max(clearance_m, 0.01)",
       nullptr, [](PlanOptions& o, double v) { o.clearance_m = v; },
       [](const PlanOptions& o) { return o.clearance_m; }},
      {"sigma_obs", Type::kNumber, 1e-6, 1e3, false, "m",
       "the obstacle cost's sigma (smaller weighs more), halved on each further attempt", nullptr,
       [](PlanOptions& o, double v) { o.gpmp.sigmas.set("obstacle", v); },
       [](const PlanOptions& o) { return o.gpmp.sigmas["obstacle"]; }},
      {"sigma_self", Type::kNumber, 1e-6, 1e3, false, "m",
       "the self-collision cost's sigma, likewise", nullptr,
       [](PlanOptions& o, double v) { o.gpmp.sigmas.set("self", v); },
       [](const PlanOptions& o) { return o.gpmp.sigmas["self"]; }},
      // Below 0.01 a motion takes over 100 times as long as at the limits: its samples grow too.
      {"speed_scale", Type::kNumber, 0.01, 1.0, false, "",
       "the fraction of the joints' velocity and acceleration limits the motion may use", nullptr,
       [](PlanOptions& o, double v) { o.timing.speed_scale = v; },
       [](const PlanOptions& o) { return o.timing.speed_scale; }},
      {"rate_hz", Type::kNumber, 1.0, 1000.0, false, "Hz", "the trajectory's sample rate", nullptr,
       [](PlanOptions& o, double v) { o.timing.rate_hz = v; },
       [](const PlanOptions& o) { return o.timing.rate_hz; }},
      {"seed", Type::kInteger, 0, 2147483647, false, "",
       "seeds the RRT and the IK restarts: the same request gives the same plan", nullptr,
       [](PlanOptions& o, double v) {
         o.rrt.seed = static_cast<unsigned>(v);
         o.ik.random_seed = o.rrt.seed;
       },
       [](const PlanOptions& o) { return static_cast<double>(o.rrt.seed); }},
      {"time_limit_s", Type::kNumber, 0.0, 3600.0, true, "s",
       "the whole plan's time: every stage, certification included (and at most the server's "
       "`--max-plan-s`)",
       nullptr, [](PlanOptions& o, double v) { o.time_limit_s = v; },
       [](const PlanOptions& o) { return o.time_limit_s; }},
      {"duration_s", Type::kNumber, 0.1, 3600.0, false, "s",
       "the optimizer's trajectory time T (the timed trajectory's duration comes from the limits)",
       nullptr, [](PlanOptions& o, double v) { o.gpmp.duration_s = v; },
       [](const PlanOptions& o) { return o.gpmp.duration_s; }},
      // True by default: the term is on wherever the robot has cable models. An explicit true
      // also asks for them: a robot without is refused at /options/cable, not planned without.
      {"cable", Type::kBoolean, 0, 1, false, "",
       "keep the learned cable housings clear (the cable term): on when the robot has cable "
       "models; `true` for a robot without them is refused",
       nullptr,
       [](PlanOptions& o, double v) {
         o.gpmp.cable = v != 0.0;
         o.require_cable = v != 0.0;
       },
       [](const PlanOptions& o) { return o.gpmp.cable ? 1.0 : 0.0; }},
      {"cable_contact_fails", Type::kBoolean, 0, 1, false, "",
       "a cable contact found by the certificate (a hose's tube or a tool loop's envelope) fails "
       "the plan (the default); false reports it in `mesh_clearance_m` and as a warning",
       nullptr, [](PlanOptions& o, double v) { o.certify.cable_contact_fails = v != 0.0; },
       [](const PlanOptions& o) { return o.certify.cable_contact_fails ? 1.0 : 0.0; }},
  };
}

bool inBounds(const PlanOption& option, double x) {
  return (option.lower_open ? x > option.lower : x >= option.lower) && x <= option.upper;
}

// The value of `v` for `option`, checked against its type and bounds.
double decode(const PlanOption& option, const json& v, const std::string& path) {
  switch (option.type) {
    case Type::kBoolean: {
      if (!v.is_boolean()) invalid(path, "expected true or false");
      const double x = v.get<bool>() ? 1.0 : 0.0;
      if (x > option.upper) invalid(path, option.refusal);
      return x;
    }
    case Type::kInteger:
      if (!v.is_number_integer() || !inBounds(option, v.get<double>())) {
        invalid(path, "expected an integer in " + formatOptionBounds(option) + ", got " + v.dump());
      }
      return v.get<double>();
    case Type::kNumber: break;
  }
  if (!v.is_number() || !std::isfinite(v.get<double>())) invalid(path, "expected a finite number");
  const double x = v.get<double>();
  if (!inBounds(option, x)) {
    invalid(path, "expected a number in " + formatOptionBounds(option) + ", got " +
                      formatOptionValue(option, x));
  }
  return x;
}

std::string cell(const std::string& text) {
  return text.empty() ? std::string(" ") : " " + text + " ";
}

}  // namespace

std::span<const PlanOption> planOptions() {
  static const std::vector<PlanOption> table = makeTable();
  return table;
}

const PlanOption* findPlanOption(std::string_view name) {
  for (const PlanOption& option : planOptions()) {
    if (name == option.name) return &option;
  }
  return nullptr;
}

std::string formatOptionValue(const PlanOption& option, double value) {
  switch (option.type) {
    case Type::kBoolean: return value != 0.0 ? "true" : "false";
    case Type::kInteger: return std::to_string(static_cast<long long>(value));
    case Type::kNumber: break;
  }
  return json(value).dump();
}

std::string formatOptionBounds(const PlanOption& option) {
  if (option.type == Type::kBoolean) return option.upper > 0.0 ? "true, false" : "false";
  return std::string(option.lower_open ? "(" : "[") + formatOptionValue(option, option.lower) +
         ", " + formatOptionValue(option, option.upper) + "]";
}

planning::PlanOptions planOptionsFromJson(const json& value, const std::string& path) {
  planning::PlanOptions o;
  if (!value.is_object()) invalid(path, "expected an object of plan options");
  for (const auto& [key, v] : value.items()) {
    const std::string p = jsonPointerChild(path, key);
    const PlanOption* option = findPlanOption(key);
    if (option == nullptr) invalid(p, "unknown option '" + key + "'");
    option->set(o, decode(*option, v, p));
  }
  // Cost points grow with both: (support states) x (interpolated points + 1) at most 20000.
  if (o.gpmp.support_states * (o.gpmp.interpolation + 1) > kMaxCostPoints) {
    invalid(jsonPointerChild(path, "interpolation"),
            "support_states x (interpolation + 1) must be at most " +
                std::to_string(kMaxCostPoints) + ", got " + std::to_string(o.gpmp.support_states) +
                " x " + std::to_string(o.gpmp.interpolation + 1));
  }
  // The clearance target is the optimizer's obstacle margin.
  o.gpmp.epsilon_obstacle_m = std::max(o.clearance_m, 0.01);
  return o;
}

std::string planOptionsMarkdown() {
  const planning::PlanOptions defaults;
  std::ostringstream out;
  out << "| option | type | default | accepted | unit | meaning |\n"
      << "|---|---|---|---|---|---|\n";
  for (const PlanOption& option : planOptions()) {
    const char* type = option.type == Type::kInteger  ? "integer"
                       : option.type == Type::kNumber ? "number"
                                                      : "boolean";
    out << "| `" << option.name << "` | " << type << " | `"
        << formatOptionValue(option, option.get(defaults)) << "` | " << formatOptionBounds(option)
        << " |" << cell(option.unit) << "| " << option.doc << " |\n";
  }
  out << "\n`support_states` x (`interpolation` + 1) is at most " << kMaxCostPoints
      << " (400 at `/options/interpolation`).\n";
  return out.str();
}

}  // namespace cast::api
