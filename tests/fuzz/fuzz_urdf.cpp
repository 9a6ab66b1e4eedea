// libFuzzer target: URDF text through loadRobotModel (urdfdom's parser, then our validation of
// the <cast> block, groups, tools, limits and meshes resolved under the bar_lab folder). A typed
// UrdfError is the expected answer; anything else is a finding.

#include "cast/robot/urdf_loader.hpp"

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  cast::robot::UrdfOptions options;
  options.base_dir = CAST_ROBOTS_DIR "/bar_lab";
  try {
    cast::robot::loadRobotModel(std::string(reinterpret_cast<const char*>(data), size), options);
  } catch (const cast::robot::UrdfError&) {
  }
  return 0;
}
