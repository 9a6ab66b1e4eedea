#pragma once
// Robots (API.md "Robots"): the built-in cells and the cells users upload as URDF + SRDF +
// meshes. An upload is decoded (meshes in the scenes' child-process importer, under the same
// budgets) and its model loaded on the HTTP thread, so that a broken file is a 400 before
// anything is stored; then the robot, its meshes (content-addressed, shared with the scenes')
// and its fit's job are stored in one transaction and the spheres are fitted on a worker (a
// job of kind "robot", with progress). A mesh value sent before is not imported again (the
// store's mesh_sources). An uploaded cell's meshes are written to `files_dir` as
// OBJ files named by the hash of the stored mesh, and its model is loaded from them like any
// cell's (RobotSource::options.mesh_files); after a restart they are written again from the
// store when missing, and a fit that did not end is queued again (it is deterministic, and
// cached by content, so a fitted cell refits nothing).
//
// Thread-safety: every public member function may be called from any thread at once (the
// store, the catalog and the plan service guard themselves; files are written atomically).

#include "cast/api/robot_upload.hpp"
#include "cast/server/robot_catalog.hpp"
#include "plan_service.hpp"
#include "reply.hpp"
#include "store.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace cast::server {

class RobotService {
 public:
  RobotService(Store& store, RobotCatalog& catalog, PlanService& plans,
               std::filesystem::path files_dir, api::RobotUploadLimits limits);

  /// At the start (after PlanService::failInterruptedJobs): records the built-in cells, adds
  /// every uploaded cell to the catalog and queues the fits that did not end.
  void restore();

  /// GET /v1/robots -> {"robots": [{"id", "dof", "groups", "state"}]}.
  Reply list();
  /// GET /v1/robots/{id}: the model (api::robotJson), "state" ("fitting" | "ready" |
  /// "failed"), "job" (an uploaded cell's latest fit), "fit" (the report once ready), "error"
  /// (once failed), "warnings", "spheres": {"count"} once ready.
  Reply get(const std::string& id);
  /// POST /v1/robots -> 202 {"robot": {"id", "dof", "groups", "state": "fitting",
  /// "warnings"}, "job"}; 400 for a broken file (the path names the document: /urdf, /srdf,
  /// /cast, /meshes), 409 for a taken id, 429 when the queue is full.
  Reply create(const nlohmann::json& body);
  /// POST /v1/meshes/known {"sha256": [digests]} -> {"known": [the digests of mesh values sent
  /// before]} (at most 1000 a request): what an upload may send as {"sha256": digest}.
  Reply knownMeshes(const nlohmann::json& body);
  /// DELETE /v1/robots/{id} -> 200 {"id", "deleted": true}; 404 unknown, 409 for a built-in
  /// cell or one a stored scene or plan uses.
  Reply remove(const std::string& id);

 private:
  /// The fit's report of a fitted robot: {"spheres": api::sphereReportJson, "pairs", "fit_ms",
  /// "from_cache"}.
  nlohmann::json fitReport(const std::string& id);
  /// What the fit job runs: the catalog's load with progress; MeshError and CableFileError as
  /// ApiErrors.
  nlohmann::json fit(const std::string& id, Job& job);
  /// The catalog's source of an uploaded cell from its stored `source` ({"urdf", "srdf", "cast",
  /// "meshes": {URI: hash}}): each mesh's OBJ file in files_dir, written from the store unless
  /// it is there.
  RobotSource uploadedSource(const nlohmann::json& source);
  std::filesystem::path meshFile(const std::string& hash) const;

  Store& store_;
  RobotCatalog& catalog_;
  PlanService& plans_;
  std::filesystem::path files_dir_;
  api::RobotUploadLimits limits_;
};

}  // namespace cast::server
