#include "robot_service.hpp"

#include "blobs.hpp"
#include "cast/api/api_error.hpp"
#include "cast/api/json_parse.hpp"
#include "cast/api/robot_json.hpp"
#include "cast/cable/cable_dataset.hpp"
#include "cast/common/content_hash.hpp"
#include "cast/geometry/mesh_import.hpp"
#include "ids.hpp"

#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <stdexcept>

namespace cast::server {

using api::ApiError;
using api::ErrorCode;
using api::rejectUnknownFields;
using nlohmann::json;

namespace {

constexpr const char* kFitting = "fitting";
constexpr const char* kReady = "ready";
constexpr const char* kFailed = "failed";

// An OBJ file of `mesh` (17 significant digits: the stored doubles exactly), written to a
// temporary name and renamed, so that a reader sees all of it or nothing.
void writeObj(const geometry::TriangleMesh& mesh, const std::filesystem::path& file) {
  const std::filesystem::path partial = file.string() + ".partial";
  {
    std::ofstream out(partial, std::ios::binary | std::ios::trunc);
    char line[128];
    for (const Eigen::Vector3d& v : mesh.vertices) {
      std::snprintf(line, sizeof line, "v %.17g %.17g %.17g\n", v.x(), v.y(), v.z());
      out << line;
    }
    for (const auto& t : mesh.triangles) {
      out << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
    }
    out.flush();
    if (!out) throw std::runtime_error("cannot write " + partial.string());
  }
  std::filesystem::rename(partial, file);
}

// A loader error as the answer to an upload: the path names the document it is in.
ApiError uploadError(const robot::UrdfError& e) {
  const std::string what = e.what();
  const std::string path = e.kind() == robot::UrdfError::Kind::kMissingMesh ? "/meshes"
                           : what.starts_with("SRDF ")                      ? "/srdf"
                           : what.starts_with("cast block ")                ? "/cast"
                                                                            : "/urdf";
  return ApiError(ErrorCode::kInvalidRequest, path, what);
}

}  // namespace

RobotService::RobotService(Store& store, RobotCatalog& catalog, PlanService& plans,
                           std::filesystem::path files_dir, api::RobotUploadLimits limits)
    : store_(store),
      catalog_(catalog),
      plans_(plans),
      files_dir_(std::move(files_dir)),
      limits_(std::move(limits)) {
  std::filesystem::create_directories(files_dir_);
  // Another server's upload (a shared store) is served here too, and its fit claimed here.
  catalog_.setLookup([this](const std::string& id) -> std::optional<RobotSource> {
    const std::optional<StoredRobot> stored = store_.robot(id);
    if (!stored || stored->source.is_null()) return std::nullopt;
    return uploadedSource(stored->source);
  });
  plans_.setRobotFit([this](const std::string& id) -> RobotFit {
    catalog_.model(id);  // known here, from the store
    return [this, id](Job& job) { return fit(id, job); };
  });
}

std::filesystem::path RobotService::meshFile(const std::string& hash) const {
  return files_dir_ / (hash + ".obj");
}

RobotSource RobotService::uploadedSource(const json& source) {
  RobotSource out;
  out.urdf = source.at("urdf").get<std::string>();
  out.options.srdf = source.value("srdf", std::string());
  if (source.contains("cast") && !source.at("cast").is_null()) {
    out.options.cast_xml = api::castBlockXml(source.at("cast"), "/cast");
  }
  out.options.mesh_files.emplace();
  for (const auto& [uri, hash] : source.at("meshes").items()) {
    const std::filesystem::path file = meshFile(hash.get<std::string>());
    std::error_code ec;
    if (!std::filesystem::is_regular_file(file, ec)) {
      writeObj(decodeMesh(store_.mesh(hash.get<std::string>())), file);
    }
    (*out.options.mesh_files)[uri] = file;
  }
  return out;
}

void RobotService::restore() {
  for (const std::string& id : catalog_.ids()) store_.putRobot(id, catalog_.model(id)->dof());
  for (const StoredRobot& robot : store_.uploadedRobots()) {
    if (!catalog_.contains(robot.id)) catalog_.add(robot.id, uploadedSource(robot.source));
    if (!robot.fit.is_null() || !robot.fit_error.is_null()) continue;
    // A fit that has not ended is held by a server (or claimed once its lease expires).
    const std::optional<StoredJob> fitting = store_.job(robot.job);
    if (fitting && !isFinished(fitting->state)) continue;
    const Reply queued = plans_.submitRobotFit(
        robot, {}, {}, true, [this, id = robot.id](Job& job) { return fit(id, job); });
    if (queued.status != 202) {
      std::cerr << "cast-server: robot " << robot.id
                << " could not be queued for its fit at the start (queue full); it is fitted "
                   "when first used\n";
    }
  }
}

json RobotService::fitReport(const std::string& id) {
  const auto model = catalog_.model(id);
  const auto spheres = catalog_.spheres(id);
  const std::optional<RobotCatalog::FitFigures> figures = catalog_.fitFigures(id);
  return {{"spheres", api::sphereReportJson(*model, *spheres)},
          {"pairs", catalog_.selfPairs(id)->size()},
          {"fit_ms", figures ? figures->fit_ms : 0.0},
          {"from_cache", figures && figures->from_cache}};
}

json RobotService::fit(const std::string& id, Job& job) {
  job.setProgress("fitting spheres", 0.0);
  try {
    catalog_.load(id, [&job](int fitted, int links) {
      if (job.cancelRequested()) throw ApiError(ErrorCode::kPreempted, "", "the fit was cancelled");
      job.setProgress("fitting spheres", 0.9 * fitted / std::max(links, 1));
    });
  } catch (const geometry::MeshError& e) {
    throw ApiError(ErrorCode::kInvalidMesh, "/meshes", e.what());
  } catch (const cable::CableFileError& e) {
    throw ApiError(ErrorCode::kInvalidRequest, "/cast/cables", e.what());
  }
  job.setProgress("fitted", 1.0);
  return fitReport(id);
}

Reply RobotService::list() {
  json robots = json::array();
  for (const std::string& id : catalog_.ids()) {
    const json full = api::robotJson(*catalog_.model(id));
    const std::optional<StoredRobot> stored = store_.robot(id);
    const bool uploaded = stored && !stored->source.is_null();
    robots.push_back({{"id", id},
                      {"dof", full.at("dof")},
                      {"groups", full.at("groups")},
                      {"state", !uploaded                      ? kReady
                                : !stored->fit.is_null()       ? kReady
                                : !stored->fit_error.is_null() ? kFailed
                                                               : kFitting}});
  }
  return {200, {{"robots", std::move(robots)}}};
}

Reply RobotService::get(const std::string& id) {
  json body = api::robotJson(*catalog_.model(id));
  // The catalog's id, not the URDF's robot name: an uploaded cell is named by its upload.
  body["id"] = id;
  body["warnings"] = catalog_.warnings(id);
  const std::optional<StoredRobot> stored = store_.robot(id);
  if (!stored || stored->source.is_null()) {  // a built-in cell: fitted on first use
    body["state"] = kReady;
    body["fit"] = fitReport(id);
  } else {
    body["job"] = stored->job;
    body["state"] = !stored->fit.is_null()         ? kReady
                    : !stored->fit_error.is_null() ? kFailed
                                                   : kFitting;
    if (!stored->fit.is_null()) body["fit"] = stored->fit;
    if (!stored->fit_error.is_null()) body["error"] = stored->fit_error;
  }
  if (body["state"] == kReady)
    body["spheres"] = {{"count", catalog_.spheres(id)->spheres().size()}};
  return {200, std::move(body)};
}

Reply RobotService::create(const json& body) {
  // A mesh value imported before (the same bytes sent again, by any upload) is not imported
  // again: the store knows what it became, and its file is here.
  json hashes = json::object();
  std::size_t known_triangles = 0;
  std::map<std::string, std::string> source_keys;  // URI -> SHA-256 of its value as sent
  const api::KnownMesh known = [&](const std::string& uri, const json& value) {
    const std::string key = api::isMeshReference(value) ? value.at("sha256").get<std::string>()
                                                        : common::sha256Hex(value.dump());
    const auto stored = store_.meshOfSource(key);
    if (!stored || stored->second > limits_.per_mesh.max_triangles) {
      source_keys[uri] = key;
      return false;  // imported (and refused there when it is over today's limits)
    }
    const std::filesystem::path file = meshFile(stored->first);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(file, ec)) {
      writeObj(decodeMesh(store_.mesh(stored->first)), file);
    }
    hashes[uri] = stored->first;
    known_triangles += stored->second;
    return true;
  };
  api::RobotUpload upload = api::robotUploadFromJson(body, limits_, known);
  const std::string id = upload.id.value_or(newId("r_"));
  if (catalog_.contains(id)) {
    return {409, errorBody(ErrorCode::kInvalidRequest, "robot '" + id + "' exists", kSourceRequest,
                           "/id")};
  }
  // The meshes as stored, and the files the model is loaded from.
  std::vector<NewMesh> meshes;
  std::vector<std::pair<std::string, std::string>> sources;
  std::size_t triangles = known_triangles;
  for (const api::RobotUpload::Mesh& mesh : upload.meshes) {
    NewMesh stored{"", encodeMesh(mesh.mesh), mesh.mesh.triangleCount()};
    stored.hash = common::sha256Hex(stored.data);
    hashes[mesh.uri] = stored.hash;
    sources.emplace_back(source_keys.at(mesh.uri), stored.hash);
    triangles += stored.triangles;
    meshes.push_back(std::move(stored));
  }
  if (triangles > limits_.max_total_triangles) {
    throw ApiError(
        ErrorCode::kInvalidMesh, "/meshes",
        "the meshes exceed " + std::to_string(limits_.max_total_triangles) + " triangles in total");
  }
  RobotSource source;
  source.urdf = upload.urdf;
  source.options.srdf = upload.srdf;
  source.options.cast_xml = upload.cast_xml;
  source.options.mesh_files.emplace();
  for (const auto& [uri, hash] : hashes.items()) {
    (*source.options.mesh_files)[uri] = meshFile(hash.get<std::string>());
  }
  // The model is checked before anything is written (loading it reads no mesh file).
  std::vector<std::string> warnings;
  std::shared_ptr<const robot::RobotModel> model;
  try {
    model = robot::loadRobotModel(source.urdf, source.options, &warnings);
  } catch (const robot::UrdfError& e) {
    throw uploadError(e);
  }
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const std::filesystem::path file = meshFile(meshes[m].hash);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(file, ec)) writeObj(upload.meshes[m].mesh, file);
  }
  StoredRobot robot;
  robot.id = id;
  robot.dof = model->dof();
  robot.source = {{"urdf", upload.urdf},
                  {"srdf", upload.srdf},
                  {"cast", upload.cast},
                  {"meshes", std::move(hashes)}};
  try {
    catalog_.add(id, std::move(source));
  } catch (const std::invalid_argument&) {  // a concurrent upload took the id
    return {409, errorBody(ErrorCode::kInvalidRequest, "robot '" + id + "' exists", kSourceRequest,
                           "/id")};
  }
  Reply reply;
  try {
    reply = plans_.submitRobotFit(robot, meshes, sources, false,
                                  [this, id](Job& job) { return fit(id, job); });
  } catch (const StoreConflict&) {
    catalog_.remove(id);
    return {409, errorBody(ErrorCode::kInvalidRequest, "robot '" + id + "' exists", kSourceRequest,
                           "/id")};
  } catch (...) {
    catalog_.remove(id);
    throw;
  }
  if (reply.status != 202) {
    catalog_.remove(id);
    return reply;
  }
  const json full = api::robotJson(*model);
  reply.body["robot"] = {{"id", id},
                         {"dof", model->dof()},
                         {"groups", full.at("groups")},
                         {"state", kFitting},
                         {"warnings", warnings}};
  return reply;
}

Reply RobotService::knownMeshes(const json& body) {
  constexpr std::size_t kMax = 1000;
  if (!body.is_object() || !body.contains("sha256") || !body.at("sha256").is_array()) {
    throw ApiError(ErrorCode::kInvalidRequest, "/sha256", "expected a list of SHA-256 digests");
  }
  rejectUnknownFields(body, "", {"sha256"});
  const json& digests = body.at("sha256");
  if (digests.size() > kMax) {
    throw ApiError(ErrorCode::kInvalidRequest, "/sha256",
                   "at most " + std::to_string(kMax) + " digests a request");
  }
  json known = json::array();
  for (std::size_t i = 0; i < digests.size(); ++i) {
    if (!api::isMeshReference({{"sha256", digests[i]}})) {
      throw ApiError(ErrorCode::kInvalidRequest, "/sha256/" + std::to_string(i),
                     "expected 64 lowercase hex digits");
    }
    const std::string digest = digests[i].get<std::string>();
    if (store_.meshOfSource(digest)) known.push_back(digest);
  }
  return {200, {{"known", std::move(known)}}};
}

Reply RobotService::remove(const std::string& id) {
  catalog_.model(id);  // 404 for an unknown robot
  const std::optional<StoredRobot> stored = store_.robot(id);
  if (!stored || stored->source.is_null()) {
    return {409, errorBody(ErrorCode::kInvalidRequest,
                           "robot '" + id + "' is built in and cannot be deleted", kSourceRequest)};
  }
  try {
    store_.deleteRobot(id);
  } catch (const StoreConflict& e) {
    return {409, errorBody(ErrorCode::kInvalidRequest, e.what(), kSourceRequest)};
  }
  catalog_.remove(id);
  return {200, {{"id", id}, {"deleted", true}}};
}

}  // namespace cast::server
