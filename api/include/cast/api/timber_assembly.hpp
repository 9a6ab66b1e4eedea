#pragma once
// A compas_timber TimberModel as a whole build for a two-robot cell (docs/timber.md): the
// assembly file of API.md's "Assembly sequences" that `cast assemble` and POST /v1/assemblies
// run. One robot (the holder) picks each beam from a rack, places it and holds it while the
// other (the nailer) drives one nail per joint; then it lets go.
// - Beams are the model's boxes, cut back where they butt into another beam (the first beam of
//   a butt joint ends at the face of the second; an L joint's second reaches the first's far
//   face), so that joined beams touch and never overlap.
// - The model stands on a table (a block under its floor, inset from its edges so that the nail
//   gun clears it at the outer faces); the rack, a block beside the table, holds every beam
//   lying along world x, the face the gripper takes up, in the order they go in.
// - The order is the model's where it is buildable, else the first beam in the model's order
//   that is: a beam goes in when it stands on the table or is joined to a beam that is in, and
//   the way down to its place (lowered `lift_m` from above) is free of the beams that are in.
// - The gripper takes a beam across a side no wider than its opening, from above or from a side
//   whose normal is a world axis, and lets it go by sliding back along that axis; the nail goes
//   through the continuous beam into the butting beam's end, or (where that side cannot be
//   reached) into the butting beam's side by its end, along a world axis: the approach is one
//   gantry axis of the nailer. The tools' collision meshes are checked against every beam and
//   block at each of these poses before anything is planned.
// Everything that cannot be built is a typed error naming the beam (its name and guid) and why.

#include "cast/api/timber_model.hpp"
#include "cast/robot/robot_model.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

namespace cast::api {

/// Where the model goes in the cell and how it is built. Defaults: bar_lab (docs/timber.md).
struct TimberCell {
  std::string holder = "robot1";  ///< the group that picks, places and holds
  std::string nailer = "robot2";  ///< the group that nails
  /// The model frame's pose in the world: a yaw about world z, then `origin` (world, m) for
  /// the model's origin. Without `origin`: the model's footprint centred at `centre_xy`, its
  /// lowest point on the table.
  std::optional<Eigen::Vector3d> origin;
  double yaw_rad = 0.0;
  Eigen::Vector2d centre_xy{6.0, 3.65};
  double table_top_m = 0.6;  ///< the table's top (the model's lowest point without `origin`)
  /// The table's edges inside the model's footprint (at most a quarter of its width a side).
  double table_inset_m = 0.3;
  /// The rack: beams side by side along world y, centred on x = rack_xy.x, the first one's near
  /// side at y = rack_xy.y, their bottoms at `rack_top_m`.
  Eigen::Vector2d rack_xy{2.0, 0.5};
  double rack_top_m = 0.9;
  double rack_gap_m = 0.11;     ///< between two beams on the rack
  double jaw_opening_m = 0.12;  ///< the widest side the gripper takes
  double lift_m = 0.15;         ///< pre-grasp above the pick, pre-place above the place
  double nail_back_m = 0.10;    ///< the nail gun's stand-off before a nail (along the nail)
  double staging_m = 0.10;      ///< the planned goal above the stand-off, lowered by a script
  double field_cell_m = 0.03;
  double clearance_m = 0.10;
  double speed_scale = 0.25;
  /// Each maneuver's plan time limit: the frame's long transits through a crowded cell take
  /// certification of many exact distances.
  double time_limit_s = 120.0;
  int seed = 1;
  /// Stacked start configuration; empty: the holder over the first beam on the rack and the
  /// nailer past the model's far end (+x), both arms tools-down.
  Eigen::VectorXd start;
};

/// The TimberCell of a request's "cell" object (all fields optional): {"holder", "nailer",
/// "origin": [x, y, z], "yaw_deg", "centre_xy", "table_top_m", "table_inset_m", "rack_xy",
/// "rack_top_m", "rack_gap_m", "jaw_opening_m", "lift_m", "nail_back_m", "staging_m",
/// "field_cell_m", "clearance_m", "speed_scale", "seed", "start": [stacked joint values]}. @throws
/// ApiError kInvalidRequest at the field's pointer below `path`.
TimberCell timberCellFromJson(const nlohmann::json& value, const std::string& path);

/// A beam as it is built: its scene object and its box where it goes (world, m).
struct TimberPlacement {
  std::string guid, object;
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();  ///< centre frame, x along the beam
  Eigen::Vector3d size = Eigen::Vector3d::Zero();          ///< once cut at its butt joints
};

struct TimberAssembly {
  nlohmann::json assembly;                  ///< the assembly file
  std::vector<TimberPlacement> placements;  ///< in the order the beams go in
  std::vector<std::string> order;           ///< the beams' guids in the order they go in
  std::size_t nails = 0;                    ///< one a joint whose beams touch
  std::vector<std::string> warnings;        ///< joints left without a nail, and why
};

/// The assembly file (robot `robot_id`, metres) that builds `model` in `robot`'s cell.
/// @throws ApiError kInvalidRequest at model.elements_path/<guid> for a beam that cannot be built
///   (naming it and the reason: its section is wider than the gripper takes on every side it
///   can be held by, it cannot go in (rests on nothing that is in, or its way down is blocked),
///   no nail of one of its joints can be reached, the gripper cannot hold it clear of the
///   beams that are in), kInvalidGroupName at `cell_path`/holder or /nailer for a group that is
///   not the robot's or lacks a tool or gantry axes.
TimberAssembly timberAssembly(const TimberModel& model, const robot::RobotModel& robot,
                              const std::string& robot_id, const TimberCell& cell,
                              const std::string& cell_path = "/cell");

}  // namespace cast::api
