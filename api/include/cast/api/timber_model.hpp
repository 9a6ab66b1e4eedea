#pragma once
// compas_timber's TimberModel as members to build (compas_timber 1.x JSON in compas 2.x
// envelopes: `{"dtype": "compas_timber.model/TimberModel", "data": {"elements", "joints",
// "graph", ...}}`, in the model's units).
// - Each `compas_timber.elements/Beam` becomes a box: its frame sits at the start of the
//   centreline, x along the length, and the box (length x width x height) is centred on that
//   line, width along y, height along z (compas_timber's convention).
// - Each joint (`LButtJoint`, `TButtJoint`, ...) names its two beams in `element_guids`; its
//   location is the one of its candidate in `graph` (the edge whose `joints` is the joint).
// - The model's order is its graph's node order (the order compas_timber added the beams).
// timber_assembly.hpp builds such a model with a robot cell.
// Read directly: compas_timber needs a newer compas than CAST's clients have.

#include <Eigen/Geometry>
#include <nlohmann/json_fwd.hpp>

#include <optional>
#include <string>
#include <vector>

namespace cast::api {

struct TimberBeam {
  std::string id;    ///< the element's guid
  std::string name;  ///< its name ("verticals", "main", ...)
  /// The box's centre frame in the model frame (m): x along the length, y the width, z the
  /// height.
  Eigen::Isometry3d X_MB = Eigen::Isometry3d::Identity();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  ///< length, width, height (m)
};

struct TimberJoint {
  std::string id;                           ///< the joint's guid
  std::string kind;                         ///< "LButtJoint", "TButtJoint", ...
  std::size_t first = 0, second = 0;        ///< its beams (indices into TimberModel::beams)
  std::optional<Eigen::Vector3d> location;  ///< model frame (m), when the graph has it
};

struct TimberModel {
  std::vector<TimberBeam> beams;  ///< in the model's order
  std::vector<TimberJoint> joints;
  std::string elements_path = "/data/elements";  ///< JSON pointer of the beams in the request
};

/// `value` (at JSON pointer `at` of the request) is a TimberModel (the envelope or its data);
/// `metres_per_unit` scales it (0.001 for compas_timber's millimetres).
/// @throws ApiError kInvalidRequest at the JSON pointer of the field: a missing or mistyped
///   field, a beam whose sizes are not positive or whose frame is degenerate, a joint naming a
///   beam the model does not have or the same beam twice.
TimberModel timberModelFromJson(const nlohmann::json& value, double metres_per_unit,
                                const std::string& at = "");



}  // namespace cast::api
