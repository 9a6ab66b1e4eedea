#pragma once
// Executions of stored plans with streamed joint measurements (API.md "Executions"). Each live
// execution keeps the plan's estimator (planning::TrajectoryEstimator) and the remainder offered
// last; a measurement batch is mapped from execution time to GP time through that remainder's
// timing, the executed past is fixed, the batch is folded in incrementally, and the rest of the
// motion is re-planned and checked conservatively (planning::planRemainder). Only a checked
// remainder is offered; a failed check keeps the previous one and the answer says why.
//
// Durable: every accepted batch, and the remainder it led to, is one transaction. After a
// restart an execution is rebuilt on first use from its plan and replays its batches in order,
// reaching the same estimate (every step is deterministic and thread-count independent).

#include "plan_service.hpp"
#include "reply.hpp"
#include "store.hpp"

#include <nlohmann/json_fwd.hpp>

#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

namespace cast::server {

class ExecutionService {
 public:
  /// A measurement whose joints are further than this from the trajectory being executed (rad
  /// or m, any joint) is refused as far from the plan (422).
  static constexpr double kMaxDeviation = 0.25;

  ExecutionService(Store& store, PlanService& plans);
  ~ExecutionService();

  /// POST /v1/plans/{id}/executions: 201 with the execution and the plan's trajectory as the
  /// first remainder; 404 unknown plan, 409 a plan that cannot be executed.
  Reply start(const std::string& plan, const std::optional<std::string>& format);
  /// POST /v1/executions/{id}/measurements?format=: 200 with the update; 404, 409 (ended, or
  /// times not after the last measurement), 422 (far from the plan or in collision).
  Reply measure(const std::string& id, const nlohmann::json& body,
                const std::optional<std::string>& format);
  /// GET /v1/executions/{id}.
  Reply status(const std::string& id);
  /// DELETE /v1/executions/{id}: ends it (200); 409 when it had ended.
  Reply end(const std::string& id);

 private:
  struct Execution;
  std::shared_ptr<Execution> find(const std::string& id);

  Store& store_;
  PlanService& plans_;
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Execution>> live_;
};

}  // namespace cast::server
