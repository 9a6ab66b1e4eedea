#pragma once
// Scenes (API.md "Scenes"): each revision is stored (store.hpp) before it is acknowledged, and
// its workspace (robot spheres, distance field, mesh trees) is kept in memory for the plans that
// follow. A new revision is the previous workspace plus or minus objects: only the affected part
// of the field is rebuilt. Fields are also cached on disk, named by the SHA-256 of their options
// and objects, so a restart or a repeated scene loads instead of building.
//
// Thread-safety: every public member function may be called from any thread at once: the
// workspace cache, the field memo and cache files, the count of running builds and the writes of
// revisions each have their own mutex; the workspaces it hands out are shared read-only
// (planning::Workspace's const interface), a plan that picks objects up copies one first.

#include "cast/api/scene_json.hpp"
#include "cast/planning/workspace.hpp"
#include "cast/server/robot_catalog.hpp"
#include "reply.hpp"
#include "store.hpp"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <list>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

namespace cast::server {

class SceneService {
 public:
  /// Where fields are cached on disk and how much they may take.
  struct FieldLimits {
    /// Fields are cached under `dir` (created if missing; partial files of a crash are removed).
    std::filesystem::path dir;
    /// The least recently used cache files go beyond this many bytes; 0 keeps none on disk.
    std::uintmax_t max_cache_bytes = std::uintmax_t{2048} << 20;
    /// A scene's field may have at most this many nodes (4 bytes each).
    std::size_t max_nodes = std::size_t{32} << 20;
    /// Fields built at once (each uses every core); one more request that needs a new field
    /// gets 429 with Retry-After.
    int max_builds = 2;
  };
  /// `decoding`: how scene JSON is decoded (mesh files in a child process, with its limits); its
  /// isolation.termination gets this service's stop flag.
  SceneService(Store& store, RobotCatalog& catalog, FieldLimits limits, api::SceneLimits decoding);

  /// POST /v1/scenes -> 201 {"id", "robot", "revision": 1, "objects", "field": {"dims",
  /// "cell_m", "build_ms", "cached"}, "warnings"}. A scene without objects needs a field region.
  Reply create(const nlohmann::json& body);
  /// POST /v1/scenes/{id}/objects -> {"id", "revision", "objects", "field": {"update_ms"},
  /// "warnings"} (an object reaching beyond the field's region); 409 INVALID_OBJECT_NAME for an
  /// id already in the scene.
  Reply addObjects(const std::string& id, const nlohmann::json& body);
  /// DELETE /v1/scenes/{id}/objects/{object_id} -> as addObjects.
  Reply removeObject(const std::string& id, const std::string& object_id);
  /// GET /v1/scenes/{id}?revision=r (0 or absent: the latest).
  Reply get(const std::string& id, int revision);
  /// GET /v1/scenes -> {"scenes": [{"id", "robot", "revision"}]}.
  Reply list();
  /// The most nodes along each axis of a field slice (the field's own nodes, every n-th).
  static constexpr int kMaxSliceNodes = 256;
  /// GET /v1/scenes/{id}/field?z=&revision= -> {"id", "revision", "z", "min": [x, y], "cell_m",
  /// "dims": [nx, ny], "max_distance_m", "distances": [nx * ny, x fastest]}: the signed distance
  /// field (m) on the horizontal plane at height z (m, world frame), at the field's nodes in x and
  /// y (every n-th, so that neither axis exceeds kMaxSliceNodes), interpolated in z.
  /// @throws api::ApiError kInvalidRequest at "/query/z" for a missing value, a non-number or a
  ///   height outside the field's region; kNotFound as get().
  Reply fieldSlice(const std::string& id, int revision, const std::optional<std::string>& z);

  /// How every scene in a request is decoded (plans' inline scenes and assemblies too).
  const api::SceneLimits& decoding() const { return decoding_; }
  /// Kills running mesh imports and fails later ones (the server is stopping).
  void stop() { stopping_ = true; }

  struct Resolved {
    std::shared_ptr<const planning::Workspace> workspace;
    std::string robot;
    int revision = 0;
  };
  /// The workspace of revision `revision` (0: the latest) of scene `id`.
  /// @throws api::ApiError kNotFound (path `path`) for an unknown scene or revision.
  Resolved workspace(const std::string& id, int revision, const std::string& path = "/scene");

  /// What a request that needs a new field does while FieldLimits::max_builds are being built.
  enum class WhenBusy {
    kRefuse,  ///< RetryLater (429): requests that bring new content (scenes, inline scenes)
    kWait,    ///< wait for a build to end: jobs, and stored revisions rebuilt after a restart
  };

  /// A workspace of a scene that is not stored (inline scenes of plans, assemblies); its field
  /// still goes through the disk cache. @throws api::ApiError for an unknown robot or bad field,
  /// RetryLater when busy and `busy` is kRefuse.
  std::shared_ptr<planning::Workspace> build(api::Scene scene, WhenBusy busy);

 private:
  /// Revision `revision` (0: the latest) of scene `id` as stored.
  /// @throws api::ApiError kNotFound (at /query/revision for a missing revision).
  SceneRevision storedRevision(const std::string& id, int revision);
  struct Built {
    std::shared_ptr<planning::Workspace> workspace;
    bool cached = false;  // the field came from the cache (memory or disk)
  };
  Built buildWorkspace(const std::string& robot, std::vector<planning::WorkspaceObject> objects,
                       const geometry::FieldOptions& field, WhenBusy busy);
  /// The field of `key` from memory or the disk cache, or null (then it is built).
  std::shared_ptr<const geometry::DistanceField> cachedField(
      const std::string& key, std::vector<geometry::FieldObject> objects,
      const geometry::FieldOptions& options);
  /// Takes one of the max_builds slots for a field build (waits, or RetryLater when busy is
  /// kRefuse and none is free); releaseBuild gives it back with the build's start time.
  void acquireBuild(WhenBusy busy);
  void releaseBuild(std::chrono::steady_clock::time_point start);
  std::string fieldKey(const nlohmann::json& field_options,
                       const std::map<std::string, planning::WorkspaceObject>& objects) const;
  /// Writes the workspace's field to the disk cache (unless there) and keeps it in memory.
  void saveField(const planning::Workspace& workspace, const nlohmann::json& field_options);
  /// Removes the least recently used cache files beyond max_cache_bytes, `keep` last.
  void evictFields(const std::filesystem::path& keep);
  void memoize(const std::string& key, std::shared_ptr<const geometry::DistanceField> field);
  std::shared_ptr<const geometry::DistanceField> memoized(const std::string& key);
  void remember(const std::string& id, int revision,
                std::shared_ptr<const planning::Workspace> workspace);
  std::shared_ptr<const planning::Workspace> recall(const std::string& id, int revision);
  Reply writeRevision(const std::string& id, const SceneRevision& base,
                      std::shared_ptr<planning::Workspace> next, double update_ms,
                      std::vector<NewMesh> meshes, nlohmann::json warnings);

  Store& store_;
  RobotCatalog& catalog_;
  FieldLimits limits_;
  std::atomic<bool> stopping_{false};
  std::mutex builds_mutex_;
  std::condition_variable build_ended_;
  int builds_ = 0;             // fields being built now
  double mean_build_s_ = 1.0;  // of recent builds, for Retry-After
  api::SceneLimits decoding_;
  std::mutex write_mutex_;
  std::mutex eviction_mutex_;  // one scene change at a time
  std::mutex cache_mutex_;
  struct CacheEntry {
    std::string id;
    int revision;
    std::shared_ptr<const planning::Workspace> workspace;
  };
  std::list<CacheEntry> cache_;  // most recently used first
  // Recent fields by key, so that a scene of the same content reuses one without reading it.
  std::list<std::pair<std::string, std::shared_ptr<const geometry::DistanceField>>> fields_;
};

/// {"point", "xaxis", "yaxis"} and the inverse: the stored form of an object's frame (metres).
nlohmann::json storedFrame(const Eigen::Isometry3d& X);
Eigen::Isometry3d frameFromStored(const nlohmann::json& frame);

}  // namespace cast::server
