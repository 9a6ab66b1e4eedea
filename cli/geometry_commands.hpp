#pragma once
// `cast spheres` and `cast field`: the robot's sphere model and a scene's distance field.

#include <span>
#include <string>

namespace cast::cli {

/// cast spheres [--robot bar_lab|PATH.urdf] [--joints v1,...,vN]
int runSpheres(std::span<const std::string> args);

/// cast field SCENE.json [--cell 0.02] --query x,y,z [--query ...]
int runField(std::span<const std::string> args);

}  // namespace cast::cli
