#include "cast/server/robot_catalog.hpp"

#include "cast/api/api_error.hpp"
#include "cast/cable/cable_model.hpp"
#include "cast/planning/certification.hpp"
#include "cast/planning/robot_geometry.hpp"
#include "cast/robot/builtin_robots.hpp"

#include <chrono>
#include <stdexcept>

namespace cast::server {

RobotCatalog::RobotCatalog(std::filesystem::path cache_dir) : cache_dir_(std::move(cache_dir)) {
  for (const std::string& id : robot::builtinRobotIds()) add(id, builtinSource(id));
}

RobotSource RobotCatalog::builtinSource(const std::string& id) {
  const std::filesystem::path dir = robot::builtinRobotsDir() / id;
  RobotSource source;
  source.urdf_file = dir / (id + ".urdf");
  std::error_code ec;
  if (std::filesystem::is_regular_file(dir / (id + ".srdf"), ec)) {
    source.options.srdf_file = dir / (id + ".srdf");
  }
  source.dir = dir;
  return source;
}

void RobotCatalog::add(const std::string& id, RobotSource source) {
  auto e = std::make_shared<Entry>();
  e->source = std::move(source);
  const std::lock_guard lock(mutex_);
  if (!entries_.emplace(id, std::move(e)).second) {
    throw std::invalid_argument("robot '" + id + "' is known already");
  }
}

void RobotCatalog::remove(const std::string& id) {
  const std::lock_guard lock(mutex_);
  entries_.erase(id);
}

bool RobotCatalog::contains(const std::string& id) const {
  const std::lock_guard lock(mutex_);
  return entries_.count(id) != 0;
}

std::vector<std::string> RobotCatalog::ids() const {
  const std::lock_guard lock(mutex_);
  std::vector<std::string> out;
  for (const auto& [id, e] : entries_) out.push_back(id);
  return out;  // a std::map's keys are sorted
}

void RobotCatalog::setLookup(
    std::function<std::optional<RobotSource>(const std::string& id)> lookup) {
  const std::lock_guard lock(mutex_);
  lookup_ = std::move(lookup);
}

std::shared_ptr<RobotCatalog::Entry> RobotCatalog::entry(const std::string& id) {
  std::function<std::optional<RobotSource>(const std::string&)> lookup;
  {
    const std::lock_guard lock(mutex_);
    const auto it = entries_.find(id);
    if (it != entries_.end()) return it->second;
    lookup = lookup_;
  }
  // Looked up outside the lock (it reads the store); of two lookups at once the first stays.
  if (std::optional<RobotSource> source = lookup ? lookup(id) : std::nullopt) {
    auto e = std::make_shared<Entry>();
    e->source = std::move(*source);
    const std::lock_guard lock(mutex_);
    return entries_.emplace(id, std::move(e)).first->second;
  }
  throw api::ApiError(api::ErrorCode::kNotFound, "", "unknown robot '" + id + "'");
}

std::shared_ptr<const robot::RobotModel> RobotCatalog::model(const std::string& id) {
  const std::shared_ptr<Entry> e = entry(id);
  {
    const std::lock_guard lock(mutex_);
    if (e->model) return e->model;
  }
  // Loading is fast (milliseconds); a rare double load on a race is harmless.
  std::vector<std::string> warnings;
  const RobotSource& source = e->source;
  auto loaded = source.urdf_file.empty()
                    ? robot::loadRobotModel(source.urdf, source.options, &warnings)
                    : robot::loadRobotModelFile(source.urdf_file, source.options, &warnings);
  const std::lock_guard lock(mutex_);
  if (!e->model) {
    e->model = std::move(loaded);
    e->warnings = std::move(warnings);
  }
  return e->model;
}

std::vector<std::string> RobotCatalog::warnings(const std::string& id) {
  model(id);
  const std::shared_ptr<Entry> e = entry(id);
  const std::lock_guard lock(mutex_);
  return e->warnings;
}

std::shared_ptr<RobotCatalog::Entry> RobotCatalog::loaded(
    const std::string& id, const std::function<void(int, int)>& progress) {
  const auto robot_model = model(id);
  const std::shared_ptr<Entry> e = entry(id);
  const std::lock_guard fit_lock(e->fit_mutex);
  {
    const std::lock_guard lock(mutex_);
    if (e->spheres) return e;
  }
  robot::SphereOptions options;
  options.progress = progress;
  planning::RobotGeometry geometry =
      planning::loadRobotGeometry(robot_model, e->source.dir, options, cache_dir_);
  auto spheres = std::make_shared<const robot::RobotSpheres>(std::move(geometry.spheres));
  auto pairs = std::make_shared<const std::vector<std::pair<int, int>>>(std::move(geometry.pairs));
  auto envelopes =
      std::make_shared<const std::vector<cable::CableEnvelope>>(std::move(geometry.envelopes));
  const std::lock_guard lock(mutex_);
  e->pairs = std::move(pairs);
  e->envelopes = std::move(envelopes);
  e->certifier = std::move(geometry.certifier);
  e->figures = {geometry.fit_ms, geometry.from_cache};
  e->spheres = std::move(spheres);
  return e;
}

double RobotCatalog::load(const std::string& id, std::function<void(int, int)> progress) {
  {
    const std::shared_ptr<Entry> e = entry(id);
    const std::lock_guard lock(mutex_);
    if (e->spheres) return 0.0;
  }
  const auto start = std::chrono::steady_clock::now();
  loaded(id, progress);
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

std::optional<RobotCatalog::FitFigures> RobotCatalog::fitFigures(const std::string& id) {
  const std::shared_ptr<Entry> e = entry(id);
  const std::lock_guard lock(mutex_);
  if (!e->spheres) return std::nullopt;
  return e->figures;
}

std::shared_ptr<const robot::RobotSpheres> RobotCatalog::spheres(const std::string& id) {
  const std::shared_ptr<Entry> e = loaded(id);
  const std::lock_guard lock(mutex_);
  return e->spheres;
}

std::shared_ptr<const std::vector<std::pair<int, int>>> RobotCatalog::selfPairs(
    const std::string& id) {
  const std::shared_ptr<Entry> e = loaded(id);
  const std::lock_guard lock(mutex_);
  return e->pairs;
}

std::shared_ptr<const std::vector<cable::CableEnvelope>> RobotCatalog::envelopes(
    const std::string& id) {
  const std::shared_ptr<Entry> e = loaded(id);
  const std::lock_guard lock(mutex_);
  return e->envelopes;
}

std::shared_ptr<const planning::MeshCertifier> RobotCatalog::certifier(const std::string& id) {
  const std::shared_ptr<Entry> e = loaded(id);
  const std::lock_guard lock(mutex_);
  return e->certifier;
}

std::shared_ptr<const cable::CableModels> RobotCatalog::cableModels(const std::string& id) {
  const auto robot_model = model(id);
  const std::shared_ptr<Entry> e = entry(id);
  const std::lock_guard fit_lock(e->fit_mutex);
  {
    const std::lock_guard lock(mutex_);
    if (e->cables_loaded) return e->cables;
  }
  std::shared_ptr<const cable::CableModels> found;
  if (!e->source.dir.empty()) found = cable::findCableModels(*robot_model, e->source.dir);
  const std::lock_guard lock(mutex_);
  e->cables = found;
  e->cables_loaded = true;
  return found;
}

}  // namespace cast::server
