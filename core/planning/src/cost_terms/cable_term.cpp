// The cable term: the learned cable curves (costs::CableCost, every branch of every curve cable
// of GpmpProblem::cables) kept epsilon_obstacle_m from the field and epsilon_self_m from the other
// arms' spheres, at every support state and interpolated point; off without cable models or with
// GpmpOptions::cable false. Its margin grows from a close start or goal as the obstacle term's
// (from the cable's own clearance there), the sphere margin never above it.
// The tool loops' envelopes are certified and reported but not optimized (CableCost reads the
// curves only; docs/cable.md, "The cable factor").
#include "cast/cable/cable_models.hpp"
#include "cast/costs/cable_cost.hpp"
#include "cast/planning/cost_terms.hpp"
#include "cast/planning/gpmp.hpp"

#include <algorithm>

namespace cast::planning {

std::unique_ptr<CostTermFactors> buildCableTerm(const CostTermSetup& setup) {
  const GpmpProblem& problem = setup.problem;
  const GpmpOptions& options = setup.options;
  if (!options.cable || !problem.cables ||
      std::none_of(problem.cables->curves.begin(), problem.cables->curves.end(),
                   [](const auto& model) { return model != nullptr; })) {
    return nullptr;
  }
  const std::shared_ptr<const cable::CableModels>& curves = problem.cables;
  const costs::CableCost full(problem.robot, problem.field, curves,
                              options.epsilon_obstacle_m, options.epsilon_self_m);
  if (full.dim() == 0) return nullptr;
  std::vector<double> margins = setup.margins(
      options.epsilon_obstacle_m, full.clearance(problem.start), full.clearance(problem.goal));
  return ConfigurationCostFactors::atMargins(std::move(margins), setup.sigma, [&](double margin) {
    return std::make_shared<costs::CableCost>(problem.robot, problem.field, curves, margin,
                                              std::min(options.epsilon_self_m, margin));
  });
}

}  // namespace cast::planning
