#pragma once
// The plots of an assembly as SVG (the seed paper's figures), for a reader who would rather look
// than read: `cast assemble --plots DIR` and scripts/demo write them.
//  - joints.svg:     every joint's position over the build's timeline (the maneuvers one after
//                    the other), one panel per joint, with its position limits dashed;
//  - velocities.svg: the same for joint velocities and their limits;
//  - clearance.svg:  each planned maneuver's exact mesh clearance (obstacle, self, arm) over its
//                    time, at a bounded number of times (maneuverClearances), with the clearance
//                    target dashed; the cable clearance is in the tables (Table II) and the
//                    viewer's plot, not drawn here;
//  - tool_paths.svg: the tool-centre paths of every tool, seen from above (x right, y up).
// Units: s, m, rad (positions of prismatic joints in m). Plain SVG 1.1, no scripts.

#include "cast/planning/pipeline.hpp"
#include "cast/planning/time_parameterization.hpp"
#include "cast/robot/robot_model.hpp"

#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace cast::api {

/// The exact mesh clearances (m) at time t (s, from the maneuver's start), in the certificate's
/// categories.
struct PlotClearance {
  double t = 0.0;
  double obstacle_m = 0.0;
  double self_m = 0.0;
  double arm_m = 0.0;
};

/// One maneuver of the plots: its trajectory (never null) and, for a planned one, its
/// certificate's minimum mesh clearances and its clearance over time (in time order; none drawn
/// when empty).
struct PlotManeuver {
  std::string label;
  const planning::TimedTrajectory* trajectory = nullptr;
  bool planned = false;
  double obstacle_m = 0.0;
  double self_m = 0.0;
  std::vector<PlotClearance> clearance;
};

/// The clearances of a maneuver's trajectory at `times` evenly spaced times from its start to
/// its end (planning::MeshCertifier::clearances in the scene it was planned in; interpolated as
/// trajectorySampleAt). Costs about `times` configurations' exact distances.
/// @throws std::invalid_argument for times < 2, a trajectory without samples or a scene without
///   a certifier.
std::vector<PlotClearance> maneuverClearances(const planning::MotionScene& scene,
                                              const planning::TimedTrajectory& trajectory,
                                              std::size_t times);

enum class JointQuantity { kPosition, kVelocity };

/// One <polyline> per joint with a point per sample of every maneuver, and two dashed limit
/// <line>s per joint. @throws std::invalid_argument for a trajectory of the wrong size.
std::string jointPlotSvg(const robot::RobotModel& model, std::span<const PlotManeuver> maneuvers,
                         JointQuantity quantity);

/// Three <polyline>s (obstacle, self, arm) with a point per clearance time per planned maneuver
/// with a clearance curve, and one dashed target <line>.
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
