#pragma once
// The tables of executed maneuvers that `cast assemble --execute` (in this process) and
// `cast execute` (over HTTP) print: the tracking table per maneuver and the seed paper's Table III
// third column (update time per member), in Markdown.

#include "cast/planning/execution.hpp"

#include <optional>
#include <ostream>
#include <string>
#include <vector>

namespace cast::cli {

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
