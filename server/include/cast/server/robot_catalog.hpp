#pragma once
// The robots the server knows (the built-in cells and the uploaded ones) and their sphere
// models. Models are loaded and spheres fitted once per robot, on first use, then shared
// read-only by every request. The sphere model, pairs, cable envelopes and certifier come from
// one planning::loadRobotGeometry.
//
// Thread-safety: every member function may be called from any thread at once; what it returns is
// immutable and shared (std::shared_ptr<const T>). A robot's fit runs once even when requests race
// for it (one fit mutex per robot; the catalog's map has its own).

#include "cast/cable/cable_envelope.hpp"
#include "cast/cable/cable_models.hpp"
#include "cast/robot/robot_model.hpp"
#include "cast/robot/robot_spheres.hpp"
#include "cast/robot/urdf_loader.hpp"

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace cast::planning {
class MeshCertifier;
}

namespace cast::server {

/// Where a robot's model comes from: a cell's files on disk (the built-in cells), or URDF text
/// with the mesh files it names given one by one (UrdfOptions::mesh_files: an uploaded cell).
/// Both are loaded the same way (robot::loadRobotModelFile / loadRobotModel).
struct RobotSource {
  std::filesystem::path urdf_file;  ///< when set, the URDF (and `urdf` is ignored)
  std::string urdf;
  robot::UrdfOptions options;
  std::filesystem::path dir;  ///< its cable files (envelopes, learned models); empty: none
};

class RobotCatalog {
 public:
  /// Knows the built-in cells (robot::builtinRobotIds(), each through builtinSource). Fitted
  /// geometry is cached in `cache_dir` (planning/robot_geometry.hpp; empty: no cache).
  explicit RobotCatalog(std::filesystem::path cache_dir = {});

  /// A built-in cell's source: its folder's <id>.urdf, and <id>.srdf when there is one.
  static RobotSource builtinSource(const std::string& id);

  /// Adds robot `id` (loaded on first use). @throws std::invalid_argument when it is known.
  void add(const std::string& id, RobotSource source);
  /// Forgets robot `id`; what requests already hold of it stays valid. No-op when unknown.
  void remove(const std::string& id);
  bool contains(const std::string& id) const;
  /// Where a robot this catalog does not know is looked for before it is called unknown (an
  /// upload another server stored in a shared store): its source, or nothing.
  void setLookup(std::function<std::optional<RobotSource>(const std::string& id)> lookup);
  /// Ids of the known robots, sorted.
  std::vector<std::string> ids() const;

  /// The model of robot `id` (loaded on first use). @throws api::ApiError kNotFound for an
  /// unknown id; robot::UrdfError when the cell's files are broken.
  std::shared_ptr<const robot::RobotModel> model(const std::string& id);
  /// What loading the model warned about (robot::loadRobotModel's warnings). @throws as model().
  std::vector<std::string> warnings(const std::string& id);

  /// The sphere model of robot `id` (its link spheres with its cable envelopes), fitted on first
  /// use (seconds for bar_lab; concurrent first callers wait for the one fit). @throws as
  /// model(), geometry::MeshError for broken meshes, cable::CableFileError for a missing or
  /// stale envelope file.
  std::shared_ptr<const robot::RobotSpheres> spheres(const std::string& id);

  /// The self-collision link pairs of robot `id`'s sphere model (with it). @throws as spheres().
  std::shared_ptr<const std::vector<std::pair<int, int>>> selfPairs(const std::string& id);

  /// The envelopes of robot `id`'s enveloped cables (RobotModel::cables() order). @throws as
  /// spheres().
  std::shared_ptr<const std::vector<cable::CableEnvelope>> envelopes(const std::string& id);

  /// The mesh certifier of robot `id` (its link meshes loaded and checked once, with the cable
  /// envelopes as sphere bodies, on first use). @throws as spheres().
  std::shared_ptr<const planning::MeshCertifier> certifier(const std::string& id);

  /// Loads robot `id`'s geometry (spheres, pairs, envelopes, certifier) if it is not loaded;
  /// returns the milliseconds spent (0 when it was), so that callers can report the fit apart
  /// from their own work. `progress` is told the links fitted (robot::SphereOptions::progress)
  /// when this call fits. @throws as spheres().
  double load(const std::string& id, std::function<void(int fitted, int links)> progress = {});

  /// How the loaded geometry of `id` was had: the fit's time and whether it came from the
  /// cache (planning::RobotGeometry). Nothing before load().
  struct FitFigures {
    double fit_ms = 0.0;
    bool from_cache = false;
  };
  std::optional<FitFigures> fitFigures(const std::string& id);

  /// The learned models of robot `id`'s curve cables (cable::findCableModels from its source's
  /// folder), read on first use and shared; null when the robot ships no cable model files (its
  /// plans then have no cable term, and a plan that asks for one with "cable": true is
  /// refused). @throws as model(), cable::CableFileError for a broken or partial set of files.
  std::shared_ptr<const cable::CableModels> cableModels(const std::string& id);

 private:
  struct Entry {
    RobotSource source;
    std::mutex fit_mutex;  // held while loading or fitting, so one fit per robot
    std::shared_ptr<const robot::RobotModel> model;
    std::vector<std::string> warnings;
    std::shared_ptr<const robot::RobotSpheres> spheres;
    std::shared_ptr<const std::vector<std::pair<int, int>>> pairs;
    std::shared_ptr<const std::vector<cable::CableEnvelope>> envelopes;
    std::shared_ptr<const planning::MeshCertifier> certifier;
    FitFigures figures;
    bool cables_loaded = false;  // null cables may mean "none"
    std::shared_ptr<const cable::CableModels> cables;
  };
  std::shared_ptr<Entry> entry(const std::string& id);
  // Fits the spheres and builds the certifier of `id` once (the fit mutex held).
  std::shared_ptr<Entry> loaded(const std::string& id,
                                const std::function<void(int, int)>& progress = {});

  std::filesystem::path cache_dir_;
  mutable std::mutex mutex_;  // guards entries_ and each entry's pointers
  std::map<std::string, std::shared_ptr<Entry>> entries_;
  std::function<std::optional<RobotSource>(const std::string&)> lookup_;
};

}  // namespace cast::server
