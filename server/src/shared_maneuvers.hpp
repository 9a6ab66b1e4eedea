#pragma once
// An assembly's maneuvers planned by every replica on a shared store (docs/deploy.md, API.md
// "Jobs across servers"). The server that runs an assembly (its owner) offers each maneuver of
// the chain in the store as the chain is walked (table assembly_maneuvers: its start) and plans
// those nobody took; a replica with a free worker claims an offered maneuver, rebuilds the
// assembly's scene and task from the stored request, replays the picks and places up to it from
// the stored starts (planning::ManeuverPlanner, kept between claims of one assembly), plans it
// and stores the whole PlanResult (encodePlanResult) under its claim's fence; the owner waits
// for those results and assembles the answer as from its own. The result is bit for bit the one
// the owner would have planned. A claim is leased like a job: a replica that stops loses it and
// the owner plans that maneuver itself.
//
// Thread-safety: every member function may be called from any thread at once.

#include "cast/planning/assembly.hpp"
#include "store.hpp"

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace cast::server {

class SharedManeuvers {
 public:
  /// What the maneuvers of a stored assembly are planned from.
  struct Assembly {
    std::shared_ptr<const robot::RobotModel> model;      ///< keeps the workspace's robot alive
    std::shared_ptr<planning::Workspace> workspace;      ///< the task's initial workspace
    std::shared_ptr<const planning::AssemblyTask> task;  ///< its options capped as the owner's
  };
  /// Rebuilds assembly `id` from the store. @throws anything: the claim is given back as failed.
  using Load = std::function<Assembly(const std::string& id)>;

  SharedManeuvers(Store& store, std::string replica, Load load);
  ~SharedManeuvers();

  /// The owner's side, for planning::runAssembly: a share of assembly `id` that waits no more
  /// once `cancel` is set.
  std::unique_ptr<planning::ManeuverShare> share(const std::string& id,
                                                 const std::atomic<bool>* cancel);
  /// A replica's side: claims an offered maneuver nobody holds; the returned task plans it and
  /// stores its result (to run on a worker; it does not throw). Empty when none is offered.
  std::function<void()> claim();
  /// Extends the leases of the maneuvers this server plans; one lost (claimed again) is stopped.
  void renew();
  /// Maneuvers planned here for other servers since the start.
  long long planned() const { return planned_.load(); }

 private:
  struct Held;
  struct Cached;
  void plan(const ClaimedManeuver& claim, const std::shared_ptr<Held>& held);
  std::unique_ptr<Cached> takeCached(const ClaimedManeuver& claim);
  void keep(std::unique_ptr<Cached> cached);

  Store& store_;
  const std::string replica_;
  Load load_;
  std::mutex mutex_;
  std::vector<std::shared_ptr<Held>> held_;
  std::vector<std::unique_ptr<Cached>> cache_;  // the most recently used last
  std::atomic<long long> planned_{0};
};

}  // namespace cast::server
