#pragma once
// `cast robot show` and `cast fk`: the robot model and its forward kinematics as JSON on stdout.

#include <span>
#include <string>

namespace cast::cli {

/// cast robot show [--robot bar_lab|PATH.urdf]
int runRobotShow(std::span<const std::string> args);

/// cast fk [--robot ...] --joints v1,...,vN [--link NAME]...
int runForwardKinematics(std::span<const std::string> args);

}  // namespace cast::cli
