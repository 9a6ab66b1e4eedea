#include "cast/planning/cost_terms.hpp"

#include "cast/costs/cost_factors.hpp"
#include "cast/planning/gpmp.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>

namespace cast::planning {

// The builders of the terms on the list, each in its own file under src/cost_terms/ (which the
// library's CMake globs).
std::unique_ptr<CostTermFactors> buildObstacleTerm(const CostTermSetup& setup);
std::unique_ptr<CostTermFactors> buildSelfCollisionTerm(const CostTermSetup& setup);
std::unique_ptr<CostTermFactors> buildJointLimitTerm(const CostTermSetup& setup);
std::unique_ptr<CostTermFactors> buildVelocityLimitTerm(const CostTermSetup& setup);
std::unique_ptr<CostTermFactors> buildCableTerm(const CostTermSetup& setup);

const std::vector<CostTerm>& costTerms() {
  // The order is the graph's at every place (support state, interpolated point): keep it, or the
  // sums in the normal equations change by round-off.
  static const std::vector<CostTerm> terms = {
      {"obstacle", 0.02, 0.5,
       "obstacle hinges of the sphere model against the distance field (support states and "
       "interpolated points)",
       buildObstacleTerm},
      {"self", 0.02, 0.5,
       "self-collision hinges of the allowed sphere pairs (support states and interpolated points)",
       buildSelfCollisionTerm},
      {"limits", 1e-3, 1.0, "joint position limit hinges at support states", buildJointLimitTerm},
      {"velocity", 1e-2, 1.0, "joint velocity limit hinges at support states",
       buildVelocityLimitTerm},
      {"cable", 0.02, 0.5,
       "hinges of the learned cable curves' points against the distance field and the other "
       "arm's spheres (support states and interpolated points)",
       buildCableTerm},
  };
  return terms;
}

namespace {

std::size_t termIndex(std::string_view name) {
  const auto& terms = costTerms();
  for (std::size_t k = 0; k < terms.size(); ++k) {
    if (terms[k].name == name) return k;
  }
  throw std::invalid_argument("unknown cost term '" + std::string(name) + "'");
}

}  // namespace

void CostReport::add(std::string_view term, double error) {
  auto it = by_term_.find(term);
  if (it == by_term_.end()) it = by_term_.emplace(std::string(term), 0.0).first;
  it->second += error;
}

double CostReport::operator[](std::string_view term) const {
  const auto it = by_term_.find(term);
  return it == by_term_.end() ? 0.0 : it->second;
}

double CostReport::total() const {
  double sum = 0.0;
  for (const auto& [name, error] : by_term_) sum += error;
  return sum;
}

TermSigmas::TermSigmas() {
  for (const CostTerm& term : costTerms()) values_.push_back(term.sigma);
}

double TermSigmas::operator[](std::string_view term) const {
  return values_[termIndex(term)];
}

void TermSigmas::set(std::string_view term, double sigma) {
  const std::size_t k = termIndex(term);
  if (!(sigma > 0.0) || !std::isfinite(sigma)) {
    throw std::invalid_argument("the sigma of cost term '" + std::string(term) +
                                "' must be positive and finite, got " + std::to_string(sigma));
  }
  values_[k] = sigma;
}

TermSigmas TermSigmas::strengthened() const {
  TermSigmas next = *this;
  const auto& terms = costTerms();
  for (std::size_t k = 0; k < terms.size(); ++k) next.values_[k] *= terms[k].attempt_scale;
  return next;
}

std::vector<double> CostTermSetup::margins(double epsilon, double start_clearance,
                                           double goal_clearance) const {
  std::vector<double> out;
  out.reserve(motion_from_start.size());
  const double total = motion_from_start.empty() ? 0.0 : motion_from_start.back();
  for (double moved : motion_from_start) {
    const double e = std::min({epsilon, start_clearance + options.margin_growth * moved,
                               goal_clearance + options.margin_growth * (total - moved)});
    out.push_back(std::min(epsilon, 0.005 * std::floor(std::max(e, 0.0) / 0.005)));
  }
  return out;
}

ConfigurationCostFactors::ConfigurationCostFactors(Costs costs, double sigma, bool interpolated)
    : costs_(std::move(costs)), interpolated_(interpolated) {
  if (costs_.empty()) throw std::invalid_argument("ConfigurationCostFactors: no costs");
  const int dim = costs_.front()->dim();
  for (const auto& cost : costs_) {
    if (cost->dim() != dim) {
      throw std::invalid_argument("ConfigurationCostFactors: costs of different residual sizes");
    }
  }
  if (dim > 0) noise_ = graph::NoiseModel::isotropic(dim, sigma);
}

std::unique_ptr<ConfigurationCostFactors> ConfigurationCostFactors::atMargins(
    std::vector<double> margins, double sigma, const MakeCost& make) {
  std::map<double, std::shared_ptr<const costs::ConfigurationCost>> by_margin;
  Costs at;
  for (double margin : margins) {
    auto& cost = by_margin[margin];
    if (!cost) cost = make(margin);
    at.push_back(cost);
  }
  auto factors = std::make_unique<ConfigurationCostFactors>(std::move(at), sigma, true);
  factors->margins_ = std::move(margins);
  return factors;
}

const std::shared_ptr<const costs::ConfigurationCost>& ConfigurationCostFactors::costAt(
    int i) const {
  return costs_.size() == 1 ? costs_.front() : costs_.at(static_cast<std::size_t>(i));
}

void ConfigurationCostFactors::atState(int i, FactorList& out) const {
  if (!noise_) return;
  out.push_back(std::make_shared<costs::UnaryCostFactor>(costAt(i), i, noise_));
}

void ConfigurationCostFactors::atInterpolated(int i, const gp::GpInterpolation& at,
                                              FactorList& out) const {
  if (!noise_ || !interpolated_) return;
  int k = i;
  if (!margins_.empty()) {
    const auto a = static_cast<std::size_t>(i);
    k = margins_[a] <= margins_[a + 1] ? i : i + 1;  // the smaller margin of the two
  }
  out.push_back(std::make_shared<costs::InterpolatedCostFactor>(costAt(k), i, i + 1, at, noise_));
}

}  // namespace cast::planning
