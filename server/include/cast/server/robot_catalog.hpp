#pragma once
// The robots the server knows (the built-in cells) and their sphere models. Models are loaded
// and spheres fitted once per robot, on first use, then shared read-only by every request. The
// sphere model, pairs, cable envelopes and certifier come from one planning::loadRobotGeometry.
//
// Thread-safety: every member function may be called from any thread at once; what it returns is
// immutable and shared (std::shared_ptr<const T>). A robot's fit runs once even when requests race
// for it (one fit mutex per robot; the catalog's map has its own).

#include "cast/cable/cable_envelope.hpp"
#include "cast/cable/cable_models.hpp"
#include "cast/robot/robot_model.hpp"
#include "cast/robot/robot_spheres.hpp"

#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace cast::planning {
class MeshCertifier;
}

namespace cast::server {

class RobotCatalog {
 public:
  /// Fitted geometry is cached in `cache_dir` (planning/robot_geometry.hpp; empty: no cache).
  explicit RobotCatalog(std::filesystem::path cache_dir = {});

  /// Ids of the known robots, sorted.
  const std::vector<std::string>& ids() const { return ids_; }

  /// The model of robot `id` (loaded on first use). @throws api::ApiError kNotFound for an
  /// unknown id; robot::UrdfError when the cell's files are broken.
  std::shared_ptr<const robot::RobotModel> model(const std::string& id);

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
  /// from their own work. @throws as spheres().
  double load(const std::string& id);

  /// The learned models of robot `id`'s curve cables (cable::findCableModels from its folder,
  /// robot::builtinRobotsDir() / id), read on first use and shared; null when the robot ships
  /// no cable model files (its plans then have no cable term, and a plan that asks for one with
  /// "cable": true is refused). @throws as model(), cable::CableFileError for a broken or
  /// partial set of files.
  std::shared_ptr<const cable::CableModels> cableModels(const std::string& id);

 private:
  struct Entry {
    std::mutex fit_mutex;  // held while fitting, so one fit per robot
    std::shared_ptr<const robot::RobotModel> model;
    std::shared_ptr<const robot::RobotSpheres> spheres;
    std::shared_ptr<const std::vector<std::pair<int, int>>> pairs;
    std::shared_ptr<const std::vector<cable::CableEnvelope>> envelopes;
    std::shared_ptr<const planning::MeshCertifier> certifier;
    bool cables_loaded = false;  // null cables may mean "none"
    std::shared_ptr<const cable::CableModels> cables;
  };
  Entry& entry(const std::string& id);
  // Fits the spheres and builds the certifier of `id` once (the fit mutex held).
  Entry& loaded(const std::string& id);

  std::filesystem::path cache_dir_;
  std::vector<std::string> ids_;
  std::mutex mutex_;  // guards entries_ and each entry's pointers
  std::map<std::string, std::unique_ptr<Entry>> entries_;
};

}  // namespace cast::server
