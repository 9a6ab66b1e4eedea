#include "shared_maneuvers.hpp"

#include "blobs.hpp"
#include "store_errors.hpp"

#include <chrono>
#include <iostream>
#include <optional>
#include <thread>

namespace cast::server {
namespace {

// How often an owner looks for a result planned elsewhere, and after a store error.
constexpr auto kAwaitPoll = std::chrono::milliseconds(20);
constexpr auto kAwaitRetry = std::chrono::milliseconds(250);
// Assemblies whose replayed walk a replica keeps (each holds a workspace and its field).
constexpr std::size_t kCachedAssemblies = 2;

class StoredShare final : public planning::ManeuverShare {
 public:
  StoredShare(Store& store, std::string replica, std::string assembly,
              const std::atomic<bool>* cancel)
      : store_(store),
        replica_(std::move(replica)),
        assembly_(std::move(assembly)),
        cancel_(cancel) {}

  void offer(std::size_t index, const Eigen::VectorXd& start,
             const std::optional<Eigen::VectorXd>& goal, bool open) override {
    store_.offerManeuver(assembly_, index, encodeVector(start), goal ? encodeVector(*goal) : "",
                         open ? "" : replica_);
  }

  bool take(std::size_t index) override { return store_.takeManeuver(assembly_, index, replica_); }

  std::optional<planning::PlanResult> await(std::size_t index) override {
    while (cancel_ == nullptr || !cancel_->load()) {
      try {
        const std::optional<OfferedManeuver> offered = store_.offeredManeuver(assembly_, index);
        if (!offered) return std::nullopt;  // gone: plan it here
        if (offered->state == OfferedManeuver::State::kDone) {
          return decodePlanResult(offered->result);
        }
        // Given back (failed elsewhere), its holder gone, or nobody's: planned here.
        if (offered->owner == replica_) return std::nullopt;
        if (offered->state == OfferedManeuver::State::kFailed || offered->lapsed) {
          if (store_.reclaimManeuver(assembly_, index, replica_)) {
            std::cerr << "cast-server: maneuver " << index << " of assembly " << assembly_
                      << (offered->lapsed ? ": its server stopped" : ": failed elsewhere")
                      << "; planned here\n";
            return std::nullopt;
          }
        } else if (offered->owner.empty() && store_.takeManeuver(assembly_, index, replica_)) {
          return std::nullopt;
        }
        std::this_thread::sleep_for(kAwaitPoll);
      } catch (const StoreUnavailable&) {
        std::this_thread::sleep_for(kAwaitRetry);  // the database restarts: wait for it
      }
    }
    return std::nullopt;  // cancelled: planning it here ends at once
  }

 private:
  Store& store_;
  const std::string replica_;
  const std::string assembly_;
  const std::atomic<bool>* cancel_;
};

}  // namespace

struct SharedManeuvers::Held {
  ClaimedManeuver claim;
  std::atomic<bool> lost{false};
};

struct SharedManeuvers::Cached {
  std::string id;
  Assembly assembly;
  std::unique_ptr<planning::ManeuverPlanner> planner;
};

SharedManeuvers::SharedManeuvers(Store& store, std::string replica, Load load)
    : store_(store), replica_(std::move(replica)), load_(std::move(load)) {}

SharedManeuvers::~SharedManeuvers() = default;

std::unique_ptr<planning::ManeuverShare> SharedManeuvers::share(const std::string& id,
                                                                const std::atomic<bool>* cancel) {
  return std::make_unique<StoredShare>(store_, replica_, id, cancel);
}

std::function<void()> SharedManeuvers::claim() {
  const std::optional<ClaimedManeuver> claimed = store_.claimManeuver(replica_);
  if (!claimed) return {};
  auto held = std::make_shared<Held>();
  held->claim = *claimed;
  {
    const std::lock_guard lock(mutex_);
    held_.push_back(held);
  }
  return [this, held] {
    plan(held->claim, held);
    const std::lock_guard lock(mutex_);
    std::erase(held_, held);
  };
}

void SharedManeuvers::plan(const ClaimedManeuver& claim, const std::shared_ptr<Held>& held) {
  const std::string what =
      "maneuver " + std::to_string(claim.index) + " of assembly " + claim.assembly;
  std::unique_ptr<Cached> cached;
  std::string result;
  try {
    cached = takeCached(claim);
    std::vector<Eigen::VectorXd> starts;
    for (const std::string& blob : store_.maneuverStarts(claim.assembly, claim.index + 1)) {
      starts.push_back(decodeVector(blob));
    }
    planning::PlanOptions options = cached->assembly.task->options;
    options.termination |= Termination::onCancel(held->lost);
    std::optional<Eigen::VectorXd> goal;
    if (!claim.goal.empty()) goal = decodeVector(claim.goal);
    const planning::PlanResult planned = cached->planner->plan(starts, claim.index, options, goal);
    if (held->lost.load()) return;  // claimed again elsewhere: its writes would be refused
    result = encodePlanResult(planned);
  } catch (const std::exception& e) {
    // Given back as failed: the owner plans it (and meets the same error, if it is one).
    std::cerr << "cast-server: " << what << ": " << e.what() << "\n";
    cached.reset();  // its walk may be part-way through a maneuver
  }
  try {
    store_.finishManeuver(claim, replica_, result);
    if (!result.empty()) ++planned_;
  } catch (const StoreFenced&) {
    // claimed again meanwhile (this server's lease lapsed): the other claim's result counts
  } catch (const std::exception& e) {
    std::cerr << "cast-server: storing " << what << ": " << e.what() << "\n";
  }
  if (cached) keep(std::move(cached));
}

std::unique_ptr<SharedManeuvers::Cached> SharedManeuvers::takeCached(const ClaimedManeuver& claim) {
  {
    const std::lock_guard lock(mutex_);
    for (auto it = cache_.begin(); it != cache_.end(); ++it) {
      if ((*it)->id == claim.assembly && (*it)->planner->next() <= claim.index) {
        std::unique_ptr<Cached> found = std::move(*it);
        cache_.erase(it);
        return found;
      }
    }
  }
  auto cached = std::make_unique<Cached>();
  cached->id = claim.assembly;
  cached->assembly = load_(claim.assembly);
  cached->planner = std::make_unique<planning::ManeuverPlanner>(cached->assembly.workspace,
                                                                cached->assembly.task);
  return cached;
}

void SharedManeuvers::keep(std::unique_ptr<Cached> cached) {
  const std::lock_guard lock(mutex_);
  std::erase_if(cache_, [&](const std::unique_ptr<Cached>& c) { return c->id == cached->id; });
  cache_.push_back(std::move(cached));
  if (cache_.size() > kCachedAssemblies) cache_.erase(cache_.begin());
}

void SharedManeuvers::renew() {
  std::vector<std::shared_ptr<Held>> held;
  {
    const std::lock_guard lock(mutex_);
    held = held_;
  }
  if (held.empty()) return;
  std::vector<ClaimedManeuver> claims;
  for (const auto& h : held) claims.push_back(h->claim);
  const std::vector<ClaimedManeuver> lost = store_.renewManeuvers(replica_, claims);
  for (const ClaimedManeuver& l : lost) {
    for (const auto& h : held) {
      if (h->claim.assembly == l.assembly && h->claim.index == l.index) h->lost = true;
    }
  }
}

}  // namespace cast::server
