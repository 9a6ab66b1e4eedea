#include "execution_tables.hpp"

#include "arguments.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

namespace cast::cli {
namespace {

std::string fixed(double value, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, value);
  return buffer;
}

// A finite number within [low, high] (high_open: below high). @throws UsageError.
double number(const Arguments& arguments, const std::string& option, double fallback, double low,
              double high, bool high_open = false) {
  const std::optional<std::string> text = arguments.value(option);
  if (!text) return fallback;
  char* end = nullptr;
  const double value = std::strtod(text->c_str(), &end);
  const bool inside =
      std::isfinite(value) && value >= low && (high_open ? value < high : value <= high);
  if (end == text->c_str() || *end != '\0' || !inside) {
    throw UsageError("--" + option + ": expected a number from " + fixed(low, 2) + " to " +
                     (high_open ? "below " : "") + fixed(high, 2) + ", got '" + *text + "'");
  }
  return value;
}

}  // namespace

const std::vector<std::string>& cellOptionNames() {
  static const std::vector<std::string> names = {"seed", "following-error", "bumps", "bump",
                                                 "drop"};
  return names;
}

planning::CellOptions cellArguments(const Arguments& arguments) {
  planning::CellOptions cell;
  if (const std::optional<std::string> seed = arguments.value("seed")) {
    char* end = nullptr;
    cell.seed = std::strtoull(seed->c_str(), &end, 10);
    if (end == seed->c_str() || *end != '\0' || seed->front() == '-') {
      throw UsageError("--seed: expected a non-negative integer, got '" + *seed + "'");
    }
  }
  cell.following_error_s =
      number(arguments, "following-error", cell.following_error_s, 0.0, cell.gantry_lag_s);
  cell.bumps_per_s = number(arguments, "bumps", cell.bumps_per_s, 0.0, 100.0);
  cell.bump_m = number(arguments, "bump", cell.bump_m, 0.0, 0.2);
  cell.drop_fraction = number(arguments, "drop", cell.drop_fraction, 0.0, 1.0, true);
  return cell;
}

void printExecutionTables(std::ostream& out, double rate_hz, const std::string& where,
                          const std::vector<ExecutedManeuver>& maneuvers) {
  bool round_trips = false;
  for (const ExecutedManeuver& m : maneuvers) round_trips |= m.round_trip_median_ms.has_value();
  out << "\n## Execution on the simulated cell (planner " << where << "; every joint measured at "
      << fixed(rate_hz, 0)
      << " Hz; the cell's servos, bumps, drops, sway and noise: docs/execution.md)\n\n"
         "Deviation: the measured joints against the remainder being executed (mean and largest "
         "over the updates); start gap: each offered remainder's first configuration against the "
         "measurement it answers (median and largest), mm or mrad; velocity jump: the largest "
         "change of a joint's commanded velocity when a remainder replaces the one being "
         "executed, mm/s or mrad/s.\n\n"
         "| # | step | maneuver | updates | update median (ms) | update p99 (ms) | "
      << (round_trips ? "round trip median (ms) | " : "")
      << "deviation mean | max | start gap median | max | velocity jump | remainders offered | "
         "refused | "
         "measurements flagged | dropped | bumps | executed obstacle (m) | planned (s) | "
         "executed (s) |\n|";
  for (int column = 0; column < (round_trips ? 20 : 19); ++column) out << "---|";
  out << "\n";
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
    out << fixed(1000.0 * e.deviation_mean, 2) << " | " << fixed(1000.0 * e.deviation_max, 2)
        << " | " << fixed(1000.0 * e.start_gap_median, 2) << " | "
        << fixed(1000.0 * e.start_gap_max, 2) << " | " << fixed(1000.0 * e.velocity_jump_max, 1)
        << " | " << e.replanned << " | " << e.refused << " | " << e.flagged << " | " << e.dropped
        << " | " << e.bumps << " | " << fixed(e.executed_obstacle_m, 3) << " | "
        << fixed(e.planned_s, 1) << " | " << fixed(e.executed_s, 1) << " |\n";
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
