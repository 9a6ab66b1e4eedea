#include "cast/server/robot_catalog.hpp"

#include "cast/api/api_error.hpp"
#include "cast/cable/cable_model.hpp"
#include "cast/planning/certification.hpp"
#include "cast/robot/builtin_robots.hpp"
#include "cast/robot/self_collision_pairs.hpp"

#include <algorithm>

namespace cast::server {

RobotCatalog::RobotCatalog() : ids_(robot::builtinRobotIds()) {}

RobotCatalog::Entry& RobotCatalog::entry(const std::string& id) {
  if (std::find(ids_.begin(), ids_.end(), id) == ids_.end()) {
    throw api::ApiError(api::ErrorCode::kNotFound, "", "unknown robot '" + id + "'");
  }
  const std::lock_guard lock(mutex_);
  std::unique_ptr<Entry>& slot = entries_[id];
  if (!slot) slot = std::make_unique<Entry>();
  return *slot;
}

std::shared_ptr<const robot::RobotModel> RobotCatalog::model(const std::string& id) {
  Entry& e = entry(id);
  {
    const std::lock_guard lock(mutex_);
    if (e.model) return e.model;
  }
  // Loading is fast (milliseconds); a rare double load on a race is harmless.
  auto loaded = robot::loadBuiltinRobot(id);
  const std::lock_guard lock(mutex_);
  if (!e.model) e.model = std::move(loaded);
  return e.model;
}

std::shared_ptr<const robot::RobotSpheres> RobotCatalog::spheres(const std::string& id) {
  const auto robot_model = model(id);
  Entry& e = entry(id);
  const std::lock_guard fit_lock(e.fit_mutex);
  {
    const std::lock_guard lock(mutex_);
    if (e.spheres) return e.spheres;
  }
  auto fitted = std::make_shared<const robot::RobotSpheres>(robot::fitRobotSpheres(*robot_model));
  auto pairs = std::make_shared<const std::vector<std::pair<int, int>>>(
      robot::selfCollisionPairs(*robot_model, *fitted));
  const std::lock_guard lock(mutex_);
  e.pairs = std::move(pairs);
  e.spheres = fitted;
  return fitted;
}

std::shared_ptr<const std::vector<std::pair<int, int>>> RobotCatalog::selfPairs(
    const std::string& id) {
  spheres(id);
  Entry& e = entry(id);
  const std::lock_guard lock(mutex_);
  return e.pairs;
}

std::shared_ptr<const planning::MeshCertifier> RobotCatalog::certifier(const std::string& id) {
  const auto robot_model = model(id);
  Entry& e = entry(id);
  const std::lock_guard fit_lock(e.fit_mutex);
  {
    const std::lock_guard lock(mutex_);
    if (e.certifier) return e.certifier;
  }
  auto built = std::make_shared<const planning::MeshCertifier>(robot_model);
  const std::lock_guard lock(mutex_);
  e.certifier = built;
  return built;
}

std::shared_ptr<const cable::CableModels> RobotCatalog::cableModels(const std::string& id) {
  const auto robot_model = model(id);
  Entry& e = entry(id);
  const std::lock_guard fit_lock(e.fit_mutex);
  {
    const std::lock_guard lock(mutex_);
    if (e.cables_loaded) return e.cables;
  }
  auto loaded = cable::findCableModels(*robot_model, robot::builtinRobotsDir() / id);
  const std::lock_guard lock(mutex_);
  e.cables = loaded;
  e.cables_loaded = true;
  return loaded;
}

}  // namespace cast::server
