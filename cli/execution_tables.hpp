#pragma once
// What `cast assemble --execute` (in this process) and `cast execute` (over HTTP) share: the
// simulated cell's options from the command line, and the tables of executed maneuvers they
// print (the tracking table per maneuver and the seed paper's Table III third column, update time
// per member), in Markdown.

#include "cast/planning/execution.hpp"

#include <optional>
#include <ostream>
#include <string>
#include <vector>

namespace cast::cli {

class Arguments;

/// The options the simulated cell takes on the command line (without dashes): seed,
/// following-error, bumps, bump, drop.
const std::vector<std::string>& cellOptionNames();

/// The simulated cell of --seed N, --following-error S (0-0.08, default 0.02 s: 2 cm at 1 m/s),
/// --bumps PER_S (default 0.1), --bump M (default 0.03), --drop FRACTION (0 to below 1,
/// default 0.02); the rest as CellOptions' defaults. @throws UsageError naming the option.
planning::CellOptions cellArguments(const Arguments& arguments);

struct ExecutedManeuver {
  std::size_t number = 0;  ///< 1-based, over the assembly's maneuvers
  std::string step, name;
  planning::ExecutionSummary summary;
  /// Over HTTP: the median time from sending a measurement to holding the answer.
  std::optional<double> round_trip_median_ms;
};

/// `rate_hz` is the measurement rate; `where` says where the planner ran ("in this process",
/// "cast-server at http://...").
void printExecutionTables(std::ostream& out, double rate_hz, const std::string& where,
                          const std::vector<ExecutedManeuver>& maneuvers);

}  // namespace cast::cli
