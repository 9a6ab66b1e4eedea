#pragma once
// The encodings of a timed trajectory that GET /v1/plans/{id}/trajectory serves (API.md "Plans";
// docs/API.md "Trajectory formats"), free of HTTP so that the CLI writes the same bytes:
//  - compas_fab:  compas_fab's JointTrajectory in the compas 2.x envelope {"dtype", "data"};
//  - compas_fab_0.28: the same body in the compas 1.x envelope {"dtype", "value"}, which only
//    compas_fab 0.28 and older read ("compas_fab1" is its old name, still accepted);
//  - rrc:         per robot, the MoveToJoints instructions of compas_rrc (degrees, millimetres,
//                 mm/s, zones) and the sync points where the robots wait for each other;
//  - csv:         one row per sample, t and the stacked joint values.
// A served trajectory is first resampled at the client's rate (resampleTrajectory), then encoded.
// Units in: SI (s, m, rad) as planned; units out: SI except in rrc (see rrcTrajectoryJson).

#include "cast/api/streamed_json.hpp"
#include "cast/planning/time_parameterization.hpp"
#include "cast/robot/robot_model.hpp"

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace cast::api {

enum class TrajectoryFormat { kCompasFab, kCompasFab028, kRrc, kCsv };

/// The format spelled "compas_fab", "compas_fab_0.28" (or its old name "compas_fab1"), "rrc" or
/// "csv" (exactly, lower case).
/// @throws ApiError kInvalidRequest at `path` (the server's is "/query/format"): "expected one of
///   compas_fab, compas_fab_0.28, rrc, csv, got 'xml'" (the echo is cut after 64 characters).
TrajectoryFormat trajectoryFormatFromString(std::string_view text, const std::string& path);

/// The rates resampleTrajectory accepts, Hz.
inline constexpr double kMinTrajectoryRateHz = 1.0;
inline constexpr double kMaxTrajectoryRateHz = 1000.0;
/// The most samples a resampled trajectory may have (a long plan at a high rate is refused).
inline constexpr std::size_t kMaxTrajectorySamples = 200'000;

/// The same motion sampled at `rate_hz`: t = t_0 + n / rate_hz while t < t_end - 1e-9 (the grid
/// timeParameterize uses), then the last input sample itself, so the first sample is the start,
/// the last is the goal at the duration, and the last interval may be shorter than 1 / rate_hz.
/// Between two input samples a and b, q and qd follow the cubic Hermite spline through
/// (a.q, a.qd) and (b.q, b.qd) (planning::hermite), qdd is linear between a.qdd and b.qdd. The
/// spline goes exactly through every input sample, so resampling at the input's own rate
/// reproduces the input bit for bit; a cubic piece of the input is reproduced exactly at any
/// rate. duration_s is the last sample's t; velocity_usage and acceleration_usage are copied.
/// @throws ApiError kInvalidRequest at "/query/rate_hz" when rate_hz is not finite or outside
///   [1, 1000] ("expected a rate in [1, 1000] Hz, got 0.5"), or would give more than
///   kMaxTrajectorySamples samples ("at most 333 Hz for this 600 s trajectory (200000 samples),
///   got 1000").
/// @throws std::invalid_argument for no samples, samples of differing sizes or times that do
///   not strictly increase.
planning::TimedTrajectory resampleTrajectory(const planning::TimedTrajectory& trajectory,
                                             double rate_hz);

/// The part of a trajectory from from_s to to_s (execution time, as its samples' t; to_s beyond
/// the end means the end): the samples inside, with samples interpolated as resampleTrajectory
/// does at from_s and to_s where they fall between two. For paging a long trajectory (each page
/// within kMaxTrajectorySamples at the client's rate). duration_s and the usages are kept.
/// @throws ApiError kInvalidRequest at "/query/from_s" (not finite, or outside [t_0, t_end)) or
///   "/query/to_s" (not after from_s); std::invalid_argument as resampleTrajectory.
planning::TimedTrajectory trajectoryWindow(const planning::TimedTrajectory& trajectory,
                                           double from_s, double to_s);

/// The most times one poses request may ask for.
inline constexpr std::size_t kMaxPoseTimes = 1000;

/// The times of a query "t=1.5,3" (execution time, as the samples' t), in the order given.
/// @throws ApiError kInvalidRequest at "/query/t" for no times, more than `max_times`, a value
///   that is no finite number or a time outside [t_0, t_end] ("expected times in [0, 4.2] s, got
///   5"); std::invalid_argument for a trajectory without samples.
std::vector<double> trajectoryTimes(const planning::TimedTrajectory& trajectory,
                                    const std::string& times_text, std::size_t max_times);

/// The trajectory's sample at t in [t_0, t_end], interpolated as resampleTrajectory does (the
/// samples themselves at their times). @throws std::invalid_argument without samples.
planning::TimedSample trajectorySampleAt(const planning::TimedTrajectory& trajectory, double t);

/// Poses of the robot along a trajectory, for drawing it (Grasshopper, the viewer):
/// {"poses": [{"t", "joint_values": [dof], "links": {name: {"matrix", "frame"}}, "tools": {name:
/// {"matrix", "frame"}}}]} in the world frame (m), one entry per time in `times` (execution time,
/// as the samples' t), interpolated as resampleTrajectory does; `links` (link indices) selects
/// the links, all of them when empty. `times_text` is the query "t=1.5,3" as given.
/// @throws ApiError kInvalidRequest at "/query/t" for no times, more than kMaxPoseTimes, a value
///   that is no finite number or a time outside [t_0, t_end] ("expected times in [0, 4.2] s, got
///   5"), std::invalid_argument as resampleTrajectory.
nlohmann::json trajectoryPosesJson(const robot::RobotModel& model,
                                   const planning::TimedTrajectory& trajectory,
                                   const std::string& times_text, std::span<const int> links);

/// [v_0, v_1, ...]: joint values, velocities or accelerations as a JSON array.
nlohmann::json jointVectorJson(const Eigen::VectorXd& v);

/// compas_fab's JointTrajectory (compas 2.x envelope) of a timed trajectory:
/// {"dtype": "compas_fab.robots/JointTrajectory", "data": {"points": [{"joint_values",
/// "joint_types", "joint_names", "velocities", "accelerations", "effort": [], "time_from_start":
/// {"secs", "nsecs"}}], "joint_names", "start_configuration": {"joint_values", "joint_types",
/// "joint_names"}, "fraction": 1.0, "planning_time": planning_time_s, "attributes": {}}}.
/// Joints in the stacked order; types are compas_robots' constants (REVOLUTE 0, PRISMATIC 2).
nlohmann::json compasFabTrajectoryJson(const robot::RobotModel& model,
                                       const planning::TimedTrajectory& trajectory,
                                       double planning_time_s);
/// The same, its points made as the text is written (large answers: the trajectory is kept by
/// the value; the model only needs to live through the call).
StreamedJson compasFabTrajectoryStream(const robot::RobotModel& model,
                                       std::shared_ptr<const planning::TimedTrajectory> trajectory,
                                       double planning_time_s);

/// The same JointTrajectory in the compas 1.x envelope, which compas_fab 0.28 and older read
/// (compas_fab 1.x reads the 2.x envelope of compasFabTrajectoryJson):
/// {"dtype": "compas_fab.robots/JointTrajectory", "value": {...the fields of the 2.x "data"...,
/// "attached_collision_meshes": []}}.
nlohmann::json compasFab028TrajectoryJson(const robot::RobotModel& model,
                                          const planning::TimedTrajectory& trajectory,
                                          double planning_time_s);
StreamedJson compasFab028TrajectoryStream(
    const robot::RobotModel& model, std::shared_ptr<const planning::TimedTrajectory> trajectory,
    double planning_time_s);

struct RrcOptions {
  /// The fly-by zone of every instruction but a robot's last (which is "FINE"): one of RAPID's
  /// predefined zonedata names as compas_rrc spells them, "Z0", "Z1", "Z5", "Z10", "Z15", "Z20",
  /// "Z30", "Z40", "Z50", "Z60", "Z80", "Z100", "Z150", "Z200", or "FINE" (stop at every point).
  std::string zone = "Z5";
};

/// The trajectory as compas_rrc MoveToJoints instructions, one list per group (model.groups(),
/// keyed by group name, namespace "rob1", "rob2", ... in group order):
/// {"robots": {"robot1": {"namespace": "rob1", "instructions": [{"instruction": "MoveToJoints",
///  "joints": [j1..j6 in degrees], "ext_axes": [EA_X, EA_Y, EA_Z in mm], "speed": mm/s,
///  "zone": "Z5" | "FINE"}, ...]}, "robot2": {...}}, "sync": [{"name": "end", "instructions":
///  {"robot1": i1, "robot2": i2}}]}.
/// - Each group must be 3 prismatic gantry axes named *_EA_X, *_EA_Y, *_EA_Z and 6 revolute
///   joints named *_1 .. *_6 (any order in the group: they are found by name and type), and
///   have a tool (RobotModel::findToolOfGroup).
/// - A group that moves gets one instruction per sample after the first (the first is the
///   start, where the robot already is): instruction i goes to sample i + 1. Its zone is
///   `options.zone`, the last one's "FINE". A group none of whose joints leaves its start value
///   by more than 1e-6 (rad or m) gets a single "FINE" instruction at its final position, so
///   every robot has a last instruction to synchronise on.
/// - speed of the instruction to sample k: the larger of the tool centre point's and the
///   gantry's (the robot base's: the Euclidean norm of the three axes' rates) mean linear speed
///   from sample k - 1 to k, |p_k - p_{k-1}| / (t_k - t_{k-1}), with p_WT from forward kinematics
///   of the stacked configuration (the TCP includes the gantry's motion). Rounded up to 0.1 mm/s
///   (so it never holds the robot below the timed speed) and at least 1 mm/s; a still group's
///   single instruction has 1 mm/s. Reorientation about a still TCP is limited by the
///   controller's orientation speed, not by this value.
/// - Rounding: joints to 1e-4 degrees, ext_axes to 0.01 mm (to nearest, no "-0").
/// - sync: instruction indices (0-based into each robot's "instructions") at which all robots
///   wait for each other: no robot starts the instruction after its named one before every
///   robot has finished its named one. The only point is "end", every robot's last instruction:
///   the trajectory is complete when both robots stand at the goal. The lists are written for
///   the trajectory's own timing (instruction i of every moving robot ends at sample i + 1's t),
///   so clients start all robots together.
/// @throws ApiError kInvalidRequest at "/query/format" when a group does not have the shape
///   above or has no tool (the format does not fit the robot).
/// @throws std::invalid_argument for an unknown zone, no samples, samples that are not of size
///   dof or times that do not strictly increase.
nlohmann::json rrcTrajectoryJson(const robot::RobotModel& model,
                                 const planning::TimedTrajectory& trajectory,
                                 const RrcOptions& options = {});
/// The same, each robot's instructions made as the text is written (the value keeps the model
/// and the trajectory). @throws as rrcTrajectoryJson.
StreamedJson rrcTrajectoryStream(std::shared_ptr<const robot::RobotModel> model,
                                 std::shared_ptr<const planning::TimedTrajectory> trajectory,
                                 const RrcOptions& options = {});

/// CSV: the header "t,<stacked joint names>" then one row per sample, t in s and the joint values
/// (m, rad), each number in the shortest form that reads back to the same double
/// (std::to_chars), "\n" after every line, no spaces. Names with ',', '"' or a line break are
/// quoted as RFC 4180 says.
/// @throws std::invalid_argument for no samples, samples that are not of size dof or times that
///   do not strictly increase.
std::string csvTrajectory(const robot::RobotModel& model,
                          const planning::TimedTrajectory& trajectory);
/// The same text to `sink` in pieces of about `piece_bytes` (false: the sink refused one).
bool writeCsvTrajectory(const robot::RobotModel& model, const planning::TimedTrajectory& trajectory,
                        const StreamedJson::Sink& sink, std::size_t piece_bytes);

}  // namespace cast::api
