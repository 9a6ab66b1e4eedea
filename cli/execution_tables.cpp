#include "execution_tables.hpp"

#include <cstdio>
#include <map>

namespace cast::cli {
namespace {

std::string fixed(double value, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, value);
  return buffer;
}

}  // namespace

void printExecutionTables(std::ostream& out, double rate_hz, const std::string& where,
                          const std::vector<ExecutedManeuver>& maneuvers) {
  bool round_trips = false;
  for (const ExecutedManeuver& m : maneuvers) round_trips |= m.round_trip_median_ms.has_value();
  out << "\n## Execution on the simulated cell (planner " << where << "; every joint measured at "
      << fixed(rate_hz, 0)
      << " Hz; gantry lag, sway and encoder noise: docs/execution.md)\n\n"
         "| # | step | maneuver | updates | update median (ms) | update p99 (ms) | "
      << (round_trips ? "round trip median (ms) | " : "")
      << "deviation before (mm or mrad) | after | remainders offered | refused | "
         "measurements flagged | executed obstacle (m) | planned (s) | executed (s) |\n"
      << (round_trips ? "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
                      : "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::vector<std::string> members;  // steps in order
  std::map<std::string, std::vector<double>> medians;
  for (const ExecutedManeuver& m : maneuvers) {
    const planning::ExecutionSummary& e = m.summary;
    if (medians.count(m.step) == 0) members.push_back(m.step);
    medians[m.step].push_back(e.update_median_ms);
    out << "| " << m.number << " | " << m.step << " | " << m.name << " | " << e.updates << " | "
        << fixed(e.update_median_ms, 1) << " | " << fixed(e.update_p99_ms, 1) << " | ";
    if (round_trips)
      out << (m.round_trip_median_ms ? fixed(*m.round_trip_median_ms, 1) : "-") << " | ";
    out << fixed(1000.0 * e.deviation_before, 2) << " | " << fixed(1000.0 * e.deviation_after, 2)
        << " | " << e.replanned << " | " << e.refused << " | " << e.flagged << " | "
        << fixed(e.executed_obstacle_m, 3) << " | " << fixed(e.planned_s, 1) << " | "
        << fixed(e.executed_s, 1) << " |\n";
  }
  for (const ExecutedManeuver& m : maneuvers) {
    if (m.summary.refused > 0) {
      out << "\nManeuver " << m.number
          << ", the first refused remainder: " << m.summary.first_refusal << ".";
    }
    if (m.summary.flagged > 0) {
      out << "\nManeuver " << m.number
          << ", the first flagged measurement: " << m.summary.first_flag << ".";
    }
  }
  out << "\n\n## Update time per member (ms; the seed paper's Table III, third column)\n\n"
         "| member | planned maneuvers executed | mean of their median update times |\n"
         "|---|---|---|\n";
  for (const std::string& member : members) {
    double sum = 0.0;
    for (const double v : medians[member]) sum += v;
    out << "| " << member << " | " << medians[member].size() << " | "
        << fixed(sum / static_cast<double>(medians[member].size()), 1) << " |\n";
  }
}

}  // namespace cast::cli
