#include "scene_service.hpp"

#include "blobs.hpp"
#include "cast/api/frame_json.hpp"
#include "cast/api/json_parse.hpp"
#include "cast/common/content_hash.hpp"
#include "ids.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <set>
#include <sstream>

namespace cast::server {

namespace {

using api::ApiError;
using api::ErrorCode;
using json = nlohmann::json;

constexpr std::size_t kCachedWorkspaces = 8;

json vec3(const Eigen::Vector3d& v) {
  return json::array({v.x(), v.y(), v.z()});
}

// Grid bounds for answers: sums of cells carry float noise (2.5000000000000004); nanometres.
json rounded(const Eigen::Vector3d& v) {
  return vec3((v * 1e9).array().round() / 1e9);
}

Eigen::Vector3d vec3(const json& v) {
  return {v.at(0).get<double>(), v.at(1).get<double>(), v.at(2).get<double>()};
}

// The stored form of the field options: what the node values depend on besides the objects.
json fieldOptionsJson(const geometry::FieldOptions& options) {
  json out = {{"cell_m", options.cell_m},
              {"max_distance_m", options.max_distance_m},
              {"margin_m", options.margin_m}};
  if (options.region) {
    out["min"] = vec3(options.region->min());
    out["max"] = vec3(options.region->max());
  }
  return out;
}

geometry::FieldOptions fieldOptionsFromJson(const json& stored) {
  geometry::FieldOptions options;
  options.cell_m = stored.at("cell_m").get<double>();
  options.max_distance_m = stored.at("max_distance_m").get<double>();
  options.margin_m = stored.at("margin_m").get<double>();
  if (stored.contains("min")) {
    options.region = Eigen::AlignedBox3d(vec3(stored.at("min")), vec3(stored.at("max")));
  }
  return options;
}

json fieldSummary(const geometry::DistanceField& field) {
  const Eigen::AlignedBox3d box = field.gridBox();
  return {{"dims", json::array({field.dims().x(), field.dims().y(), field.dims().z()})},
          {"cell_m", field.cellSize()},
          {"min", rounded(box.min())},
          {"max", rounded(box.max())}};
}

json objectsJson(const std::vector<StoredObject>& objects) {
  json out = json::array();
  for (const StoredObject& o : objects) {
    out.push_back({{"id", o.id}, {"triangles", o.triangles}, {"frame", o.frame}});
  }
  return out;
}

// Objects reaching beyond the field's grid: outside it the field knows them only by their
// bounding boxes, and grid nodes near its border may not see them at all.
json outsideWarnings(const planning::Workspace& workspace, const std::vector<std::string>& ids) {
  json warnings = json::array();
  const Eigen::AlignedBox3d grid = workspace.field().gridBox();
  for (const std::string& id : ids) {
    Eigen::AlignedBox3d bounds;
    for (const Eigen::Vector3d& v : workspace.object(id).mesh_W.vertices) bounds.extend(v);
    if (!grid.contains(bounds)) {
      warnings.push_back("object '" + id +
                         "' reaches beyond the distance field's region: the planner sees it only "
                         "as its bounding box there (certification still checks its mesh); give "
                         "the scene a larger \"field\" region");
    }
  }
  return warnings;
}

double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

// Geometry failures of a scene as API errors.
template <typename F>
auto translatingGeometryErrors(F&& f) {
  try {
    return f();
  } catch (const geometry::MeshError& e) {
    throw ApiError(ErrorCode::kInvalidMesh, "/objects", e.what());
  } catch (const geometry::FieldError& e) {
    throw ApiError(ErrorCode::kInvalidRequest, "/field", e.what());
  }
}

}  // namespace

json storedFrame(const Eigen::Isometry3d& X) {
  return api::frameJson(X);
}

Eigen::Isometry3d frameFromStored(const json& frame) {
  const Eigen::Vector3d x = vec3(frame.at("xaxis")).normalized();
  const Eigen::Vector3d y = vec3(frame.at("yaxis")).normalized();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear().col(0) = x;
  X.linear().col(1) = y;
  X.linear().col(2) = x.cross(y);
  X.translation() = vec3(frame.at("point"));
  return X;
}

SceneService::SceneService(Store& store, RobotCatalog& catalog, FieldLimits limits,
                           api::SceneLimits decoding)
    : store_(store), catalog_(catalog), limits_(std::move(limits)), decoding_(std::move(decoding)) {
  decoding_.isolation.termination |= Termination::onCancel(stopping_);
  std::filesystem::create_directories(limits_.dir);
  // Temporaries of a save that a crash or a full disk interrupted: this server holds the data
  // directory's lock, so none is being written.
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(limits_.dir, ec)) {
    if (entry.path().filename().string().find(".field.tmp.") != std::string::npos) {
      std::filesystem::remove(entry.path(), ec);
    }
  }
  evictFields({});
}

void SceneService::evictFields(const std::filesystem::path& keep) {
  const std::lock_guard lock(eviction_mutex_);
  struct CacheFile {
    std::filesystem::path path;
    std::uintmax_t bytes;
    std::filesystem::file_time_type used;
  };
  std::vector<CacheFile> files;
  std::uintmax_t total = 0;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(limits_.dir, ec)) {
    if (entry.path().extension() != ".field") continue;
    const std::uintmax_t bytes = entry.file_size(ec);
    if (ec) continue;
    files.push_back({entry.path(), bytes, entry.last_write_time(ec)});
    total += bytes;
  }
  std::sort(files.begin(), files.end(), [&](const CacheFile& a, const CacheFile& b) {
    if ((a.path == keep) != (b.path == keep)) return b.path == keep;
    return a.used < b.used;
  });
  for (const CacheFile& file : files) {
    if (total <= limits_.max_cache_bytes) break;
    if (std::filesystem::remove(file.path, ec)) total -= file.bytes;
  }
}

std::string SceneService::fieldKey(
    const json& field_options,
    const std::map<std::string, planning::WorkspaceObject>& objects) const {
  std::string text = field_options.dump();
  for (const auto& [id, object] : objects) {  // sorted by id
    text += '\n' + id + '\0' + common::sha256Hex(encodeMesh(object.mesh_W));
  }
  return common::sha256Hex(text);
}

void SceneService::memoize(const std::string& key,
                           std::shared_ptr<const geometry::DistanceField> field) {
  const std::lock_guard lock(cache_mutex_);
  std::erase_if(fields_, [&](const auto& entry) { return entry.first == key; });
  fields_.emplace_front(key, std::move(field));
  while (fields_.size() > kCachedWorkspaces) fields_.pop_back();
}

std::shared_ptr<const geometry::DistanceField> SceneService::memoized(const std::string& key) {
  const std::lock_guard lock(cache_mutex_);
  for (const auto& [k, field] : fields_) {
    if (k == key) return field;
  }
  return nullptr;
}

void SceneService::saveField(const planning::Workspace& workspace, const json& field_options) {
  const std::string key = fieldKey(field_options, workspace.objects());
  memoize(key, workspace.sharedField());
  const std::filesystem::path file = limits_.dir / (key + ".field");
  if (limits_.max_cache_bytes == 0 || std::filesystem::exists(file)) return;
  try {
    workspace.field().save(file);
  } catch (const geometry::FieldError& e) {
    // The cache is an optimization: a full disk costs a rebuild later, not this request.
    std::cerr << "cast-server: " << e.what() << "\n";
  }
  evictFields(file);
}

std::shared_ptr<const geometry::DistanceField> SceneService::cachedField(
    const std::string& key, std::vector<geometry::FieldObject> objects,
    const geometry::FieldOptions& options) {
  // In memory (a recent scene of the same content), else on disk.
  std::shared_ptr<const geometry::DistanceField> loaded = memoized(key);
  const std::filesystem::path file = limits_.dir / (key + ".field");
  if (loaded == nullptr && std::filesystem::exists(file)) {
    try {
      loaded = std::make_shared<const geometry::DistanceField>(
          geometry::DistanceField::load(file, std::move(objects), options));
      std::error_code ec;  // used now: the last to be evicted
      std::filesystem::last_write_time(file, std::filesystem::file_time_type::clock::now(), ec);
    } catch (const geometry::FieldError& e) {
      std::cerr << "cast-server: rebuilding a cached field: " << e.what() << "\n";
    }
  }
  return loaded;
}

void SceneService::acquireBuild(WhenBusy busy) {
  std::unique_lock lock(builds_mutex_);
  if (busy == WhenBusy::kWait) {
    build_ended_.wait(lock, [&] { return builds_ < limits_.max_builds; });
  } else if (builds_ >= limits_.max_builds) {
    throw RetryLater(
        std::to_string(builds_) + " distance fields are being built (at most " +
            std::to_string(limits_.max_builds) + " at once); retry later",
        static_cast<int>(std::clamp(std::ceil(1.1 * mean_build_s_ + 0.5), 1.0, 600.0)));
  }
  ++builds_;
}

void SceneService::releaseBuild(std::chrono::steady_clock::time_point start) {
  const std::lock_guard lock(builds_mutex_);
  --builds_;
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  mean_build_s_ = 0.7 * mean_build_s_ + 0.3 * s;
  build_ended_.notify_one();
}

SceneService::Built SceneService::buildWorkspace(const std::string& robot,
                                                 std::vector<planning::WorkspaceObject> objects,
                                                 const geometry::FieldOptions& field,
                                                 WhenBusy busy) {
  const auto model = catalog_.model(robot);
  const auto spheres = catalog_.spheres(robot);
  const auto pairs = catalog_.selfPairs(robot);
  planning::WorkspaceOptions options;
  options.field = field;
  options.field.max_nodes = limits_.max_nodes;
  options.certifier = catalog_.certifier(robot);
  options.cables = catalog_.cableModels(robot);
  const json field_json = fieldOptionsJson(field);
  std::map<std::string, planning::WorkspaceObject> by_id;
  std::vector<geometry::FieldObject> field_objects;
  for (const planning::WorkspaceObject& o : objects) {
    by_id.emplace(o.id, o);
    field_objects.push_back({o.id, o.mesh_W});
  }
  const std::string key = fieldKey(field_json, by_id);
  std::shared_ptr<const geometry::DistanceField> loaded =
      cachedField(key, std::move(field_objects), options.field);
  Built built;
  built.cached = loaded != nullptr;
  if (built.cached) {
    built.workspace = std::make_shared<planning::Workspace>(model, *spheres, *pairs,
                                                            std::move(objects), options, loaded);
  } else {
    // A build takes every core and up to --max-field-mb: a bounded number at once.
    acquireBuild(busy);
    struct Release {
      SceneService& service;
      std::chrono::steady_clock::time_point start;
      ~Release() { service.releaseBuild(start); }
    } release{*this, std::chrono::steady_clock::now()};
    built.workspace = std::make_shared<planning::Workspace>(model, *spheres, *pairs,
                                                            std::move(objects), options, loaded);
  }
  if (built.cached) {
    memoize(key, std::move(loaded));
  } else {
    saveField(*built.workspace, field_json);
  }
  return built;
}

std::shared_ptr<planning::Workspace> SceneService::build(api::Scene scene, WhenBusy busy) {
  const std::string robot = scene.robotId();
  catalog_.model(robot);
  std::vector<planning::WorkspaceObject> objects;
  for (api::SceneObject& o : scene.objects) {
    objects.push_back({o.id, std::move(o.mesh_W), o.X_WO});
  }
  return translatingGeometryErrors(
      [&] { return buildWorkspace(robot, std::move(objects), scene.field, busy).workspace; });
}

void SceneService::remember(const std::string& id, int revision,
                            std::shared_ptr<const planning::Workspace> workspace) {
  const std::lock_guard lock(cache_mutex_);
  cache_.push_front({id, revision, std::move(workspace)});
  while (cache_.size() > kCachedWorkspaces) cache_.pop_back();
}

std::shared_ptr<const planning::Workspace> SceneService::recall(const std::string& id,
                                                                int revision) {
  const std::lock_guard lock(cache_mutex_);
  for (auto it = cache_.begin(); it != cache_.end(); ++it) {
    if (it->id == id && it->revision == revision) {
      cache_.splice(cache_.begin(), cache_, it);
      return cache_.front().workspace;
    }
  }
  return nullptr;
}

namespace {

// A new object of `revision`: its row (appended) and its mesh as stored (encoded, hashed).
NewMesh storedObject(const api::SceneObject& o, SceneRevision& revision) {
  NewMesh mesh;
  mesh.data = encodeMesh(o.mesh_W);
  mesh.hash = common::sha256Hex(mesh.data);
  mesh.triangles = o.mesh_W.triangleCount();
  revision.objects.push_back({o.id, mesh.hash, storedFrame(o.X_WO), mesh.triangles});
  return mesh;
}

// The region is fixed for the scene's life: stored resolved, so that every revision rebuilds
// (after a restart or an eviction) the grid that its first one had.
void fixRegion(api::Scene& scene) {
  if (scene.objects.empty() && !scene.field.region) {
    throw ApiError(ErrorCode::kInvalidRequest, "/field",
                   "a scene without objects needs a region for its distance field: "
                   "\"field\": {\"min\": [x, y, z], \"max\": [x, y, z]} covering where objects "
                   "will be added");
  }
  if (!scene.field.region) {
    Eigen::AlignedBox3d bounds;
    for (const api::SceneObject& o : scene.objects) bounds.extend(geometry::bounds(o.mesh_W));
    scene.field.region = translatingGeometryErrors(
        [&] { return geometry::DistanceField::automaticRegion(bounds, scene.field); });
  }
}

}  // namespace

Reply SceneService::create(const json& body) {
  if (!body.is_object()) throw ApiError(ErrorCode::kInvalidRequest, "", "expected a JSON object");
  api::Scene scene = api::sceneFromJson(body, "", decoding_);
  const std::string robot = scene.robotId();
  try {
    catalog_.model(robot);
  } catch (const ApiError& e) {
    throw ApiError(e.code(), "/robot", e.detail());
  }
  fixRegion(scene);
  SceneRevision revision;
  revision.scene = newId("s_");
  revision.robot = robot;
  revision.revision = 1;
  revision.field = fieldOptionsJson(scene.field);
  std::vector<NewMesh> meshes;
  std::vector<planning::WorkspaceObject> objects;
  std::vector<std::string> ids;
  json listed = json::array();
  for (api::SceneObject& o : scene.objects) {
    NewMesh mesh = storedObject(o, revision);
    listed.push_back({{"id", o.id}, {"triangles", mesh.triangles}});
    ids.push_back(o.id);
    meshes.push_back(std::move(mesh));
    objects.push_back({o.id, std::move(o.mesh_W), o.X_WO});
  }
  // The robot's geometry (fitted once per cell, or read from the cache) is timed apart from the
  // field.
  const double robot_load_ms = translatingGeometryErrors([&] { return catalog_.load(robot); });
  const auto start = std::chrono::steady_clock::now();
  Built built = translatingGeometryErrors(
      [&] { return buildWorkspace(robot, std::move(objects), scene.field, WhenBusy::kRefuse); });
  const double build_ms = msSince(start);
  {
    const std::lock_guard lock(write_mutex_);
    store_.putSceneRevision(revision, meshes);
  }
  json field = fieldSummary(built.workspace->field());
  field["build_ms"] = build_ms;
  field["cached"] = built.cached;
  json warnings = outsideWarnings(*built.workspace, ids);
  remember(revision.scene, 1, std::move(built.workspace));
  return {201,
          {{"id", revision.scene},
           {"robot", robot},
           {"revision", 1},
           {"objects", listed},
           {"field", field},
           {"robot_load_ms", robot_load_ms},
           {"warnings", std::move(warnings)}}};
}

SceneService::Resolved SceneService::workspace(const std::string& id, int revision,
                                               const std::string& path) {
  const std::optional<SceneRevision> stored = store_.sceneRevision(id, revision);
  if (!stored) {
    throw ApiError(ErrorCode::kNotFound, path,
                   revision == 0
                       ? "unknown scene '" + id + "'"
                       : "scene '" + id + "' has no revision " + std::to_string(revision));
  }
  if (auto cached = recall(id, stored->revision)) return {cached, stored->robot, stored->revision};
  std::vector<planning::WorkspaceObject> objects;
  for (const StoredObject& o : stored->objects) {
    objects.push_back({o.id, decodeMesh(store_.mesh(o.mesh)), frameFromStored(o.frame)});
  }
  Built built = buildWorkspace(stored->robot, std::move(objects),
                               fieldOptionsFromJson(stored->field), WhenBusy::kWait);
  remember(id, stored->revision, built.workspace);
  return {std::move(built.workspace), stored->robot, stored->revision};
}

Reply SceneService::writeRevision(const std::string& id, const SceneRevision& next_revision,
                                  std::shared_ptr<planning::Workspace> next, double update_ms,
                                  std::vector<NewMesh> meshes, json warnings) {
  try {
    store_.putSceneRevision(next_revision, meshes);
  } catch (const StoreConflict& e) {
    return {409, errorBody(ErrorCode::kInvalidRequest, e.what(), kSourceRequest)};
  }
  saveField(*next, next_revision.field);
  remember(id, next_revision.revision, std::move(next));
  return {200,
          {{"id", id},
           {"revision", next_revision.revision},
           {"objects", objectsJson(next_revision.objects)},
           {"field", {{"update_ms", update_ms}}},
           {"warnings", std::move(warnings)}}};
}

Reply SceneService::addObjects(const std::string& id, const json& body) {
  if (!body.is_object()) throw ApiError(ErrorCode::kInvalidRequest, "", "expected a JSON object");
  api::rejectUnknownFields(body, "", {"objects", "units"});
  json part = json::object();
  if (body.contains("objects")) part["objects"] = body.at("objects");
  if (body.contains("units")) part["units"] = body.at("units");
  api::Scene added = api::sceneFromJson(part, "", decoding_);
  const std::lock_guard lock(write_mutex_);
  const Resolved base = workspace(id, 0, "");
  SceneRevision next_revision = *store_.sceneRevision(id, base.revision);
  std::size_t triangles = 0;
  for (const StoredObject& o : next_revision.objects) triangles += o.triangles;
  for (std::size_t i = 0; i < added.objects.size(); ++i) {
    const std::string& object_id = added.objects[i].id;
    if (base.workspace->hasObject(object_id)) {
      return {409, errorBody(ErrorCode::kInvalidObjectName,
                             "object '" + object_id + "' is already in revision " +
                                 std::to_string(base.revision) + " of scene '" + id + "'",
                             kSourceRequest, "/objects/" + std::to_string(i) + "/id")};
    }
    triangles += added.objects[i].mesh_W.triangleCount();
  }
  if (triangles > api::SceneLimits{}.max_total_triangles) {
    throw ApiError(ErrorCode::kInvalidMesh, "/objects",
                   "the scene would exceed " +
                       std::to_string(api::SceneLimits{}.max_total_triangles) +
                       " triangles in total");
  }
  auto next = std::make_shared<planning::Workspace>(*base.workspace);
  std::vector<NewMesh> meshes;
  std::vector<std::string> ids;
  double update_ms = 0.0;
  for (api::SceneObject& o : added.objects) {
    NewMesh mesh = storedObject(o, next_revision);
    meshes.push_back(std::move(mesh));
    ids.push_back(o.id);
    update_ms += translatingGeometryErrors([&] {
      return next->addObject({o.id, std::move(o.mesh_W), o.X_WO});
    });
  }
  next_revision.revision = base.revision + 1;
  json warnings = outsideWarnings(*next, ids);
  return writeRevision(id, next_revision, std::move(next), update_ms, std::move(meshes),
                       std::move(warnings));
}

Reply SceneService::removeObject(const std::string& id, const std::string& object_id) {
  const std::lock_guard lock(write_mutex_);
  const Resolved base = workspace(id, 0, "");
  if (!base.workspace->hasObject(object_id)) {
    throw ApiError(ErrorCode::kNotFound, "",
                   "scene '" + id + "' revision " + std::to_string(base.revision) +
                       " has no object '" + object_id + "'");
  }
  SceneRevision next_revision = *store_.sceneRevision(id, base.revision);
  std::erase_if(next_revision.objects, [&](const StoredObject& o) { return o.id == object_id; });
  auto next = std::make_shared<planning::Workspace>(*base.workspace);
  const double update_ms = next->removeObject(object_id);
  next_revision.revision = base.revision + 1;
  return writeRevision(id, next_revision, std::move(next), update_ms, {}, json::array());
}

SceneRevision SceneService::storedRevision(const std::string& id, int revision) {
  std::optional<SceneRevision> stored = store_.sceneRevision(id, revision);
  if (!stored) {
    throw ApiError(ErrorCode::kNotFound, revision == 0 ? "" : "/query/revision",
                   revision == 0
                       ? "unknown scene '" + id + "'"
                       : "scene '" + id + "' has no revision " + std::to_string(revision));
  }
  return std::move(*stored);
}

Reply SceneService::get(const std::string& id, int revision) {
  const SceneRevision stored = storedRevision(id, revision);
  const Resolved resolved = workspace(id, stored.revision);
  return {200,
          {{"id", id},
           {"robot", stored.robot},
           {"revision", stored.revision},
           {"latest_revision", stored.latest},
           {"objects", objectsJson(stored.objects)},
           {"field", fieldSummary(resolved.workspace->field())}}};
}

Reply SceneService::list() {
  json scenes = json::array();
  for (const SceneListing& s : store_.scenes()) {
    scenes.push_back({{"id", s.id}, {"robot", s.robot}, {"revision", s.revision}});
  }
  return {200, {{"scenes", scenes}}};
}

Reply SceneService::fieldSlice(const std::string& id, int revision,
                               const std::optional<std::string>& z_text) {
  const SceneRevision stored = storedRevision(id, revision);
  const geometry::DistanceField& field = workspace(id, stored.revision).workspace->field();
  const Eigen::Vector3d min = field.origin();
  const Eigen::Vector3d max =
      min + field.cellSize() * (field.dims() - Eigen::Vector3i::Ones()).cast<double>();
  if (!z_text) {
    throw ApiError(ErrorCode::kInvalidRequest, "/query/z",
                   "required: the slice's height in m, e.g. z=0.5");
  }
  const double z = queryNumber(*z_text, "z");
  if (!(z >= min.z() && z <= max.z())) {
    std::ostringstream message;
    message << "expected a height within the field's region [" << min.z() << ", " << max.z()
            << "] m, got " << z;
    throw ApiError(ErrorCode::kInvalidRequest, "/query/z", message.str());
  }
  const int stride = std::max(
      1, (std::max(field.dims().x(), field.dims().y()) + kMaxSliceNodes - 1) / kMaxSliceNodes);
  const int nx = (field.dims().x() - 1) / stride + 1;
  const int ny = (field.dims().y() - 1) / stride + 1;
  const double step = stride * field.cellSize();
  json distances = json::array();
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      distances.push_back(field.distance({min.x() + i * step, min.y() + j * step, z}));
    }
  }
  return {200,
          {{"id", id},
           {"revision", stored.revision},
           {"z", z},
           {"min", {min.x(), min.y()}},
           {"cell_m", step},
           {"dims", {nx, ny}},
           {"max_distance_m", field.options().max_distance_m},
           {"distances", std::move(distances)}}};
}

}  // namespace cast::server
