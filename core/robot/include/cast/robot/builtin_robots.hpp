#pragma once
// The robot cells that ship with CAST (meshes/robots/<id>/<id>.urdf), found through the
// CAST_ROBOTS_DIR environment variable or, by default, the source tree the binary was built from.

#include "cast/robot/robot_model.hpp"

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace cast::robot {

/// The default cell: the seed paper's 18-DoF dual-gantry system (ROBOT.md).
inline constexpr std::string_view kDefaultRobot = "bar_lab";

/// Folder holding one sub-folder per built-in robot.
std::filesystem::path builtinRobotsDir();

/// Ids of the built-in robots, sorted.
std::vector<std::string> builtinRobotIds();

/// Loads built-in robot `id`. @throws std::invalid_argument for an unknown id (the message
/// lists the known ones), UrdfError when its files are broken.
std::shared_ptr<const RobotModel> loadBuiltinRobot(std::string_view id);

}  // namespace cast::robot
