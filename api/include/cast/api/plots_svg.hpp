#pragma once
// The plots of an assembly as SVG (the seed paper's figures), for a reader who would rather look
// than read: `cast assemble --plots DIR` and scripts/demo write them.
//  - joints.svg:     every joint's position over the build's timeline (the maneuvers one after
//                    the other), one panel per joint, with its position limits dashed;
//  - velocities.svg: the same for joint velocities and their limits;
//  - clearance.svg:  each planned maneuver's certified minimum mesh clearance (obstacle, self)
//                    over its time span, with the clearance target dashed;
//  - tool_paths.svg: the tool-centre paths of every tool, seen from above (x right, y up).
// Units: s, m, rad (positions of prismatic joints in m). Plain SVG 1.1, no scripts.

#include "cast/planning/time_parameterization.hpp"
#include "cast/robot/robot_model.hpp"

#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace cast::api {

/// One maneuver of the plots: its trajectory (never null) and, for a planned one, its
/// certificate's minimum mesh clearances.
struct PlotManeuver {
  std::string label;
  const planning::TimedTrajectory* trajectory = nullptr;
  bool planned = false;
  double obstacle_m = 0.0;
  double self_m = 0.0;
};

enum class JointQuantity { kPosition, kVelocity };

/// One <polyline> per joint with a point per sample of every maneuver, and two dashed limit
/// <line>s per joint. @throws std::invalid_argument for a trajectory of the wrong size.
std::string jointPlotSvg(const robot::RobotModel& model, std::span<const PlotManeuver> maneuvers,
                         JointQuantity quantity);

/// Two <line>s (obstacle, self) per planned maneuver and one dashed target <line>.
std::string clearancePlotSvg(std::span<const PlotManeuver> maneuvers, double target_m);

/// One <polyline> per tool with a point per sample of every maneuver.
std::string toolPathsSvg(const robot::RobotModel& model, std::span<const PlotManeuver> maneuvers);

/// Writes the four files into `dir` (created) and returns their paths.
/// @throws std::runtime_error naming the file that cannot be written.
std::vector<std::filesystem::path> writeAssemblyPlots(const robot::RobotModel& model,
                                                      std::span<const PlotManeuver> maneuvers,
                                                      double target_m,
                                                      const std::filesystem::path& dir);

}  // namespace cast::api
