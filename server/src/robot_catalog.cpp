#include "cast/server/robot_catalog.hpp"

#include "cast/api/api_error.hpp"
#include "cast/cable/cable_model.hpp"
#include "cast/planning/certification.hpp"
#include "cast/planning/robot_geometry.hpp"
#include "cast/robot/builtin_robots.hpp"

#include <algorithm>
#include <chrono>

namespace cast::server {

RobotCatalog::RobotCatalog(std::filesystem::path cache_dir)
    : cache_dir_(std::move(cache_dir)), ids_(robot::builtinRobotIds()) {}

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

RobotCatalog::Entry& RobotCatalog::loaded(const std::string& id) {
  const auto robot_model = model(id);
  Entry& e = entry(id);
  const std::lock_guard fit_lock(e.fit_mutex);
  {
    const std::lock_guard lock(mutex_);
    if (e.spheres) return e;
  }
  planning::RobotGeometry geometry =
      planning::loadRobotGeometry(robot_model, robot::builtinRobotsDir() / id, {}, cache_dir_);
  auto spheres = std::make_shared<const robot::RobotSpheres>(std::move(geometry.spheres));
  auto pairs =
      std::make_shared<const std::vector<std::pair<int, int>>>(std::move(geometry.pairs));
  auto envelopes =
      std::make_shared<const std::vector<cable::CableEnvelope>>(std::move(geometry.envelopes));
  const std::lock_guard lock(mutex_);
  e.pairs = std::move(pairs);
  e.envelopes = std::move(envelopes);
  e.certifier = std::move(geometry.certifier);
  e.spheres = std::move(spheres);
  return e;
}

double RobotCatalog::load(const std::string& id) {
  {
    Entry& e = entry(id);
    const std::lock_guard lock(mutex_);
    if (e.spheres) return 0.0;
  }
  const auto start = std::chrono::steady_clock::now();
  loaded(id);
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

std::shared_ptr<const robot::RobotSpheres> RobotCatalog::spheres(const std::string& id) {
  Entry& e = loaded(id);
  const std::lock_guard lock(mutex_);
  return e.spheres;
}

std::shared_ptr<const std::vector<std::pair<int, int>>> RobotCatalog::selfPairs(
    const std::string& id) {
  Entry& e = loaded(id);
  const std::lock_guard lock(mutex_);
  return e.pairs;
}

std::shared_ptr<const std::vector<cable::CableEnvelope>> RobotCatalog::envelopes(
    const std::string& id) {
  Entry& e = loaded(id);
  const std::lock_guard lock(mutex_);
  return e.envelopes;
}

std::shared_ptr<const planning::MeshCertifier> RobotCatalog::certifier(const std::string& id) {
  Entry& e = loaded(id);
  const std::lock_guard lock(mutex_);
  return e.certifier;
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
