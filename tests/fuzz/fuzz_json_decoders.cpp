// libFuzzer target: request JSON through one of our decoders (CAST_FUZZ_DECODER, set per target by
// CMake): the COMPAS mesh decoder, scenes, plan requests and assemblies. Bytes are parsed with the
// server's depth-limited parser first. A typed ApiError is the expected answer to bad input;
// anything else (a crash, a sanitizer report, another exception) is a finding.

#include "cast/api/api_error.hpp"
#include "cast/api/assembly_json.hpp"
#include "cast/api/compas_mesh.hpp"
#include "cast/api/json_parse.hpp"
#include "cast/api/plan_json.hpp"
#include "cast/api/scene_json.hpp"
#include "cast/robot/urdf_loader.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace {

using namespace cast;

const robot::RobotModel& barLab() {
  static const std::shared_ptr<const robot::RobotModel> model =
      robot::loadRobotModelFile(CAST_ROBOTS_DIR "/bar_lab/bar_lab.urdf");
  return *model;
}

// Small caps: the fuzzer explores shapes, not sizes.
api::SceneLimits smallLimits() {
  api::SceneLimits limits;
  limits.per_mesh.max_triangles = 10'000;
  limits.max_objects = 16;
  limits.max_total_triangles = 20'000;
  return limits;
}

std::vector<std::string> idsOf(const api::Scene& scene) {
  std::vector<std::string> ids;
  for (const api::SceneObject& object : scene.objects) ids.push_back(object.id);
  return ids;
}

void decode(const nlohmann::json& value) {
  const std::string decoder = CAST_FUZZ_DECODER;
  if (decoder == "compas_mesh") {
    geometry::ImportOptions options;
    options.max_bytes = 1u << 20;
    options.limits.max_triangles = 10'000;
    api::meshFromJson(value, "", "fuzz", options);
  } else if (decoder == "scene") {
    api::sceneFromJson(value, "", smallLimits());
  } else if (decoder == "plan") {
    if (!value.is_object()) return;  // the server refuses non-objects before decoding
    const api::SceneReference scene = api::sceneReferenceFromJson(value, smallLimits());
    std::vector<std::string> ids = {"crate", "beam"};  // a stored scene's, say
    if (scene.inline_scene) ids = idsOf(*scene.inline_scene);
    api::planRequestFromJson(value, barLab(), ids);
  } else if (decoder == "assembly") {
    const api::Scene scene = api::assemblySceneFromJson(value, smallLimits());
    api::assemblyTaskFromJson(value, barLab(), idsOf(scene));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    decode(api::parseJson(std::string_view(reinterpret_cast<const char*>(data), size)));
  } catch (const api::ApiError&) {
  }
  return 0;
}
