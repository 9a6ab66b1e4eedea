#pragma once
// The plan options of a request ("options" of POST /v1/plans, of an assembly and of `cast plan`),
// each declared once, as OMPL's ParamSet declares a planner's parameters: its JSON name, its type
// and bounds, its unit, what it means, and how it is written to and read from
// planning::PlanOptions. The decoder, its error messages and the options table of docs/API.md
// (between the "plan-options" marker comments; `cast options` prints it, tests/api checks it)
// all come from this one table.
//
// A new option is one entry of the table in plan_options.cpp; a PlanOptions member that moves
// changes only its entry's setter and getter.

#include "cast/planning/pipeline.hpp"

#include <nlohmann/json_fwd.hpp>

#include <functional>
#include <span>
#include <string>
#include <string_view>

namespace cast::api {

/// One plan option. Values travel as doubles: integers are exact up to 2^53 (every bound here is
/// below 2^31), a boolean is 0 or 1.
struct PlanOption {
  enum class Type { kInteger, kNumber, kBoolean };
  const char* name;  ///< the JSON key under "options"
  Type type;
  /// The accepted values: [lower, upper] ((lower, upper] when lower_open). A boolean has [0, 1],
  /// or [0, 0] when only false is accepted (then `refusal` says why).
  double lower;
  double upper;
  bool lower_open;
  const char* unit;  ///< SI unit ("m", "s", "Hz"), "" for none
  const char* doc;   ///< one line for the table in docs/API.md
  const char* refusal;
  /// Writes a decoded value (within the bounds) into the options.
  std::function<void(planning::PlanOptions&, double)> set;
  /// Reads the option back: the default is get(planning::PlanOptions{}).
  std::function<double(const planning::PlanOptions&)> get;
};

/// The optimizer's cost points, support_states x (interpolation + 1), are at most this (a check
/// across two options, made after every option is decoded).
inline constexpr int kMaxCostPoints = 20000;

/// The table, in the order of docs/API.md.
std::span<const PlanOption> planOptions();

/// The option named `name`, or null.
const PlanOption* findPlanOption(std::string_view name);

/// A value of `option` as the error messages and the doc table write it ("1e-06", "1000.0",
/// "41", "false").
std::string formatOptionValue(const PlanOption& option, double value);

/// The accepted values as the messages and the doc table write them ("[3, 1000]",
/// "(0.0, 3600.0]", "false").
std::string formatOptionBounds(const PlanOption& option);

/// Plan options at `path` over the defaults of planning::PlanOptions (speed scale 0.25, 50 Hz,
/// clearance 0.10 m, ...), then the cross check (kMaxCostPoints, at `path`/interpolation) and
/// the optimizer's obstacle margin epsilon_obstacle_m = max(clearance_m, 0.01).
/// @throws ApiError kInvalidRequest at `path`/<name>: an unknown option, a value of the wrong
/// type ("expected an integer in [3, 1000], got 2.5"), or outside its bounds ("expected a number
/// in [0.01, 1.0], got 1e-07").
planning::PlanOptions planOptionsFromJson(const nlohmann::json& value, const std::string& path);

/// The block between the "plan-options" markers of docs/API.md: a Markdown table (option, type,
/// default, accepted values, unit, meaning) and the cross check's line.
std::string planOptionsMarkdown();

}  // namespace cast::api
