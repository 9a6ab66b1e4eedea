#include "cast/robot/builtin_robots.hpp"

#include "cast/robot/urdf_loader.hpp"

#include <algorithm>
#include <cstdlib>
#include <stdexcept>

namespace cast::robot {

std::filesystem::path builtinRobotsDir() {
  if (const char* dir = std::getenv("CAST_ROBOTS_DIR"); dir != nullptr && *dir != '\0') {
    return dir;
  }
  return CAST_ROBOTS_DIR;
}

std::vector<std::string> builtinRobotIds() {
  std::vector<std::string> ids;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(builtinRobotsDir(), ec)) {
    const std::string id = entry.path().filename().string();
    if (entry.is_directory() && std::filesystem::is_regular_file(entry.path() / (id + ".urdf"))) {
      ids.push_back(id);
    }
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

std::shared_ptr<const RobotModel> loadBuiltinRobot(std::string_view id) {
  const std::vector<std::string> ids = builtinRobotIds();
  if (std::find(ids.begin(), ids.end(), id) == ids.end()) {
    std::string known;
    for (const std::string& name : ids) known += (known.empty() ? "" : ", ") + name;
    throw std::invalid_argument(
        "unknown robot '" + std::string(id) +
        "' (known: " + (known.empty() ? "none in " + builtinRobotsDir().string() : known) + ")");
  }
  const std::string name(id);
  return loadRobotModelFile(builtinRobotsDir() / name / (name + ".urdf"));
}

}  // namespace cast::robot
