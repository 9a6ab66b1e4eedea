#pragma once
// The optimizer's cost terms as one list (ARCHITECTURE.md, "cost terms as a list"). A term is one
// entry {name, default sigma and its attempt schedule, builder}: its builder turns the problem into
// the term's factors at each support state and at each GP-interpolated point of an interval, and
// the factors carry their zero regions (graph::Factor::zeroRegion). buildGpmpGraph, the
// pipeline's attempt schedule, the cost report, the execution estimator and the plan answer all
// read the list; adding a term is one file with its builder, its test and one line in
// costTerms() (docs/optimizer.md, "Adding a cost term").
//
// The graph's other factors are its structure, not terms: the start and goal priors ("ends"),
// the GP prior ("prior") and, during execution, measurements ("measurements") and the plan prior
// ("plan"). They appear in the report under those names.

#include "cast/costs/collision_model.hpp"
#include "cast/costs/configuration_cost.hpp"
#include "cast/gp/gp_prior.hpp"
#include "cast/graph/factor.hpp"

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace cast::planning {

struct GpmpProblem;
struct GpmpOptions;

/// The error 0.5 |W e|^2 of a graph's factors, summed by the name of their term (a cost term's
/// name, or "prior", "ends", "measurements", "plan").
class CostReport {
 public:
  void add(std::string_view term, double error);
  /// 0 for a name with no factors.
  double operator[](std::string_view term) const;
  double total() const;
  /// Every name with factors, alphabetically.
  const std::map<std::string, double, std::less<>>& byTerm() const { return by_term_; }

 private:
  std::map<std::string, double, std::less<>> by_term_;
};

using FactorList = std::vector<std::shared_ptr<const graph::Factor>>;

/// A term's factors at its places in the chain, built once per graph (CostTerm::build). The graph
/// builder asks for them in time order: at support state i, then at each interpolated point of
/// interval (i, i+1).
class CostTermFactors {
 public:
  virtual ~CostTermFactors() = default;
  /// Appends the term's factors at support state i.
  virtual void atState(int i, FactorList& out) const = 0;
  /// Appends the term's factors at `at`, an interpolated point of interval (i, i + 1); none by
  /// default (terms checked at support states only).
  virtual void atInterpolated(int i, const gp::GpInterpolation& at, FactorList& out) const {
    (void)i;
    (void)at;
    (void)out;
  }
  /// The clearance margin the term keeps at each support state (m), for terms that have one;
  /// empty otherwise.
  virtual std::vector<double> margins() const { return {}; }
};

/// The one adapter of a configuration cost (ARCHITECTURE.md, "a cost is written once"): `costs` is
/// one cost for every support state or one per support state; at support state i a
/// UnaryCostFactor of costs[i], at an interpolated point of interval (i, i+1) an
/// InterpolatedCostFactor of costs[i] (atMargins: of the state with the smaller margin), all with
/// one isotropic noise of `sigma`. A cost of residual size 0 adds no factors.
class ConfigurationCostFactors final : public CostTermFactors {
 public:
  using Costs = std::vector<std::shared_ptr<const costs::ConfigurationCost>>;
  using MakeCost = std::function<std::shared_ptr<const costs::ConfigurationCost>(double margin)>;
  /// `interpolated`: also at the interpolated points. @throws std::invalid_argument for no costs,
  ///   costs of different residual sizes, or a non-positive sigma.
  ConfigurationCostFactors(Costs costs, double sigma, bool interpolated);
  /// A hinge cost per support state at its margin (one cost per distinct margin, made by `make`),
  /// at the support states and the interpolated points; the interpolated points of an interval
  /// keep the smaller margin of its two states.
  static std::unique_ptr<ConfigurationCostFactors> atMargins(std::vector<double> margins,
                                                             double sigma, const MakeCost& make);

  void atState(int i, FactorList& out) const override;
  void atInterpolated(int i, const gp::GpInterpolation& at, FactorList& out) const override;
  std::vector<double> margins() const override { return margins_; }

 private:
  const std::shared_ptr<const costs::ConfigurationCost>& costAt(int i) const;

  Costs costs_;
  std::shared_ptr<const graph::NoiseModel> noise_;
  bool interpolated_;
  std::vector<double> margins_;  // atMargins: per support state
};

/// What a term's builder sees.
struct CostTermSetup {
  const GpmpProblem& problem;
  const GpmpOptions& options;
  /// The initial support states (before their projection into the limits).
  const graph::Values& initial;
  /// Per support state: the robot's motion from the start along `initial` (the largest link
  /// motion bound of each interval, summed; m).
  const std::vector<double>& motion_from_start;
  /// This term's sigma for this optimization (GpmpOptions::sigmas).
  double sigma = 0.0;

  /// A hinge margin per support state: `epsilon`, except near a start or goal whose clearance is
  /// below it, where it grows from that clearance by GpmpOptions::margin_growth times the motion
  /// from that end (a clearance grows no faster than the robot moves, and a detour that buys it
  /// lengthens the path); quantized down to 5 mm (one cost per distinct margin).
  std::vector<double> margins(double epsilon, double start_clearance, double goal_clearance) const;
};

struct CostTerm {
  /// Its field in cost reports and plan answers; stored plans keep its sigma as "sigma_<name>".
  std::string_view name;
  double sigma = 0.0;          ///< default
  double attempt_scale = 1.0;  ///< each later attempt multiplies the sigma by this
  std::string_view doc;        ///< one line: what it penalizes
  /// The term's factors for one graph; null when the problem gives it none. Factors that need
  /// scratch use the graph's costs::CostWorkspace (EvalContext::workspace).
  std::function<std::unique_ptr<CostTermFactors>(const CostTermSetup&)> build;
};

/// The optimizer's cost terms, in the order their factors enter the graph at each place.
const std::vector<CostTerm>& costTerms();

/// Each term's sigma: the list's default unless set.
class TermSigmas {
 public:
  TermSigmas();
  /// @throws std::invalid_argument for a name not on the list.
  double operator[](std::string_view term) const;
  /// @throws std::invalid_argument for a name not on the list or a sigma that is not positive and
  ///   finite (the message names the term and the value).
  void set(std::string_view term, double sigma);
  /// The next attempt's sigmas: each times its term's attempt_scale.
  TermSigmas strengthened() const;
  /// In costTerms() order.
  const std::vector<double>& values() const { return values_; }

 private:
  std::vector<double> values_;
};

}  // namespace cast::planning
