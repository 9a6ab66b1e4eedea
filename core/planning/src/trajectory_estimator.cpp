#include "cast/planning/trajectory_estimator.hpp"

#include "cast/gp/gp_prior.hpp"
#include "cast/gp/measurement_factor.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

namespace cast::planning {
namespace {

graph::IncrementalSolver makeSolver(const GpmpGraph& built, std::vector<Eigen::VectorXd> states,
                                    graph::IncrementalOptions options) {
  built.graph.checkValues(states);
  options.threads = built.threads;  // as the optimizer's (GpmpOptions::threads)
  return graph::IncrementalSolver(built.graph, std::move(states), options);
}

// The graph with `plan`'s prior on every interior state at `states` (the plan's).
GpmpGraph withPlanPrior(GpmpGraph built, const std::vector<Eigen::VectorXd>& states,
                        const PlanPrior& plan) {
  const bool valid = std::isfinite(plan.sigma_q) && std::isfinite(plan.sigma_qd) &&
                     plan.sigma_q >= 0.0 && plan.sigma_qd >= 0.0 &&
                     (plan.sigma_q > 0.0) == (plan.sigma_qd > 0.0);
  if (!valid) {
    throw std::invalid_argument(
        "PlanPrior: sigma_q and sigma_qd must both be positive (or both "
        "0, no prior), got " +
        std::to_string(plan.sigma_q) + " and " + std::to_string(plan.sigma_qd));
  }
  if (plan.sigma_q == 0.0) return built;
  built.graph.checkValues(states);
  const Eigen::Index dof = states.front().size() / 2;
  Eigen::VectorXd sigmas(2 * dof);
  sigmas << Eigen::VectorXd::Constant(dof, plan.sigma_q),
      Eigen::VectorXd::Constant(dof, plan.sigma_qd);
  const auto noise = graph::NoiseModel::diagonal(sigmas);
  for (int i = 1; i + 1 < static_cast<int>(states.size()); ++i) {
    built.graph.add(
        std::make_shared<gp::StatePriorFactor>(i, states[static_cast<std::size_t>(i)], noise));
    built.term_of.push_back("plan");
  }
  return built;
}

}  // namespace

TrajectoryEstimator::TrajectoryEstimator(const GpmpProblem& problem, const GpmpOptions& options,
                                         std::vector<Eigen::VectorXd> states,
                                         const graph::IncrementalOptions& incremental,
                                         const PlanPrior& plan)
    : built_(withPlanPrior(buildGpmpGraph(problem, options), states, plan)),
      dof_(problem.robot->robot().dof()),
      held_(problem.fixed_joints),
      solver_(makeSolver(built_, std::move(states), incremental)) {}

graph::IncrementalReport TrajectoryEstimator::add(const std::vector<JointMeasurement>& measurements,
                                                  const Termination& termination) {
  const int n = static_cast<int>(states().size());
  std::vector<std::shared_ptr<const graph::Factor>> factors;
  for (std::size_t m = 0; m < measurements.size(); ++m) {
    const JointMeasurement& z = measurements[m];
    const std::string where = "measurement " + std::to_string(m) + ": ";
    auto bad = [&](const std::string& what) { throw std::invalid_argument(where + what); };
    if (!std::isfinite(z.time_s) || z.time_s < 0.0 || z.time_s > duration()) {
      bad("time_s must be within the plan's [0, " + std::to_string(duration()) + "] s");
    }
    std::vector<int> joints = z.joints;
    if (joints.empty()) {
      joints.resize(static_cast<std::size_t>(dof_));
      std::iota(joints.begin(), joints.end(), 0);
    }
    const auto count = static_cast<Eigen::Index>(joints.size());
    if (z.q.size() != count) bad("q needs one value per measured joint");
    if (z.sigma_q.size() != count) bad("sigma_q needs one value per measured joint");
    const bool velocities = z.qd.size() > 0;
    if (velocities && (z.qd.size() != count || z.sigma_qd.size() != count)) {
      bad("qd and sigma_qd need one value per measured joint");
    }
    if (!velocities && z.sigma_qd.size() > 0) bad("sigma_qd without qd");
    Eigen::VectorXd values(velocities ? 2 * count : count);
    Eigen::VectorXd sigmas(values.size());
    values.head(count) = z.q;
    sigmas.head(count) = z.sigma_q;
    if (velocities) {
      values.tail(count) = z.qd;
      sigmas.tail(count) = z.sigma_qd;
    }
    for (Eigen::Index k = 0; k < sigmas.size(); ++k) {
      if (!(sigmas[k] > 0.0) || !std::isfinite(sigmas[k])) {
        const bool velocity = k >= count;
        bad(std::string(velocity ? "sigma_qd[" : "sigma_q[") +
            std::to_string(velocity ? k - count : k) + "] must be positive and finite, got " +
            std::to_string(sigmas[k]));
      }
    }
    const auto noise = graph::NoiseModel::diagonal(sigmas);
    // The interval it falls in; at (or within 1 ns of) a support state, that state.
    const double position = z.time_s / dt();
    const int nearest = static_cast<int>(std::lround(position));
    try {
      if (std::abs(position - nearest) * dt() < 1e-9) {
        factors.push_back(std::make_shared<gp::JointMeasurementFactor>(
            std::min(nearest, n - 1), dof_, joints, values, velocities, noise));
      } else {
        const int i = std::min(static_cast<int>(std::floor(position)), n - 2);
        const auto at = gp::GpInterpolation::at(z.time_s - i * dt(), dt());
        factors.push_back(std::make_shared<gp::InterpolatedJointMeasurementFactor>(
            i, at, dof_, joints, values, velocities, noise));
      }
    } catch (const std::invalid_argument& e) {
      bad(e.what());
    }
  }
  return solver_.update(factors, termination);
}

void TrajectoryEstimator::fixBefore(double time_s) {
  const int n = static_cast<int>(states().size());
  if (!(time_s > 0.0)) return;
  // States at times < t: i dt < t.
  const int last = std::min(n, static_cast<int>(std::ceil(time_s / dt() - 1e-12)));
  solver_.fix(0, last);
}

Eigen::VectorXd TrajectoryEstimator::stateAt(double s) const {
  const auto& x = states();
  const int last = static_cast<int>(x.size()) - 1;
  const int i = std::clamp(static_cast<int>(std::floor(s / dt())), 0, last - 1);
  const double tau = std::clamp(s - i * dt(), 0.0, dt());
  return gp::GpInterpolation::at(tau, dt()).state(x[static_cast<std::size_t>(i)],
                                                   x[static_cast<std::size_t>(i) + 1]);
}

CostReport TrajectoryEstimator::terms() const {
  return built_.terms(solver_.graph(), solver_.estimate());
}

}  // namespace cast::planning
