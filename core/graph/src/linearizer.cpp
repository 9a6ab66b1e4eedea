#include "linearizer.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <stdexcept>
#include <string>

namespace cast::graph::internal {
namespace {

// Boundaries (parts + 1, written into `ranges` without reallocating it) of `parts` contiguous
// ranges of items with about equal total cost.
void contiguousRanges(const std::vector<double>& costs, int parts, std::vector<int>& ranges) {
  const int n = static_cast<int>(costs.size());
  const double total = std::accumulate(costs.begin(), costs.end(), 0.0);
  ranges.assign(static_cast<std::size_t>(parts) + 1, n);
  ranges[0] = 0;
  double prefix = 0.0;
  int i = 0;
  for (int t = 1; t < parts; ++t) {
    const double target = total * t / parts;
    while (i < n && prefix + 0.5 * costs[i] < target) prefix += costs[i++];
    ranges[t] = i;
  }
}

}  // namespace

Linearizer::Linearizer(const FactorGraph& graph, const BlockSystem& system, int threads)
    : graph_(graph), system_(system), team_(threads) {
  block_terms_.resize(system.blocks().size());
  gradient_terms_.resize(static_cast<std::size_t>(graph.variableCount()));
  scratch_.resize(static_cast<std::size_t>(team_.size()));
  for (Scratch& s : scratch_) s.workspace = graph.makeWorkspace();
  const int factor_count = static_cast<int>(graph.factors().size());
  for (int f = 0; f < factor_count; ++f) planFactor(f);
  contiguousRanges(factor_seconds_, team_.size(), factor_ranges_);

  std::vector<double> block_costs(system.blocks().size());
  for (std::size_t b = 0; b < block_costs.size(); ++b) {
    const auto& block = system.blocks()[b];
    block_costs[b] = static_cast<double>(system.variableSize(block.row_key)) *
                     system.variableSize(block.col_key) *
                     static_cast<double>(std::max<std::size_t>(1, block_terms_[b].size()));
  }
  contiguousRanges(block_costs, team_.size(), block_ranges_);
  std::vector<double> key_costs(gradient_terms_.size());
  for (std::size_t k = 0; k < key_costs.size(); ++k) {
    key_costs[k] = static_cast<double>(system.variableSize(static_cast<int>(k))) *
                   static_cast<double>(std::max<std::size_t>(1, gradient_terms_[k].size()));
  }
  contiguousRanges(key_costs, team_.size(), key_ranges_);
}

void Linearizer::planFactor(int f) {
  const Factor& factor = *graph_.factors()[f];
  const auto& keys = factor.keys();
  for (const int a : keys) {
    for (const int b : keys) {
      if (a <= b && system_.blockIndex(a, b) < 0) {
        throw std::invalid_argument("factor " + std::to_string(f) + " couples variables " +
                                    std::to_string(a) + " and " + std::to_string(b) +
                                    ", which the graph's pattern does not");
      }
    }
  }
  plans_.emplace_back();
  FactorPlan& plan = plans_.back();
  plan.dim = factor.dim();

  // Columns of J_f in increasing key order, so that J_f^T J_f's upper triangle holds the
  // upper blocks (i < j) of the system.
  std::vector<int> order(keys.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return keys[a] < keys[b]; });
  plan.column_offsets.resize(keys.size());
  for (const int k : order) {
    plan.column_offsets[k] = plan.cols;
    plan.cols += graph_.variableSize(keys[k]);
  }
  plan.hessian.setZero(plan.cols, plan.cols);
  plan.gradient.setZero(plan.cols);

  std::vector<int> shape{plan.dim};
  for (const int key : keys) shape.push_back(graph_.variableSize(key));
  const auto [it, inserted] = shape_ids_.try_emplace(shape, static_cast<int>(shapes_.size()));
  plan.shape = it->second;
  if (inserted) shapes_.push_back(shape);
  for (Scratch& s : scratch_) {
    if (inserted) {
      s.jacobians.emplace_back();
      for (std::size_t k = 1; k < shape.size(); ++k) {
        s.jacobians.back().push_back(Eigen::MatrixXd::Zero(shape[0], shape[k]));
      }
    }
    if (s.J.rows() < plan.dim || s.J.cols() < plan.cols) {
      s.J.setZero(std::max<Eigen::Index>(s.J.rows(), plan.dim),
                  std::max<Eigen::Index>(s.J.cols(), plan.cols));
    }
    if (s.r.size() < plan.dim) {
      s.e.setZero(plan.dim);
      s.r.setZero(plan.dim);
      s.rows.resize(static_cast<std::size_t>(plan.dim));
      s.row_sums.setZero(plan.dim);
    }
  }
  // A first guess of its cost (evaluation, whitening and J^T J with all rows kept); measured
  // times replace it after its first linearization.
  factor_seconds_.push_back(1e-9 * plan.dim * plan.cols * (1.0 + 0.5 * plan.cols));
  factor_errors_.push_back(0.0);
  region_weights_.emplace_back();
  has_region_.push_back(0);

  for (std::size_t a = 0; a < keys.size(); ++a) {
    gradient_terms_[keys[a]].push_back({f, plan.column_offsets[a], 0});
    for (std::size_t b = 0; b < keys.size(); ++b) {
      if (keys[a] > keys[b]) continue;
      const int block = system_.blockIndex(keys[a], keys[b]);
      block_terms_[block].push_back({f, plan.column_offsets[a], plan.column_offsets[b]});
    }
  }
}

void Linearizer::addFactor(int f) {
  if (f != static_cast<int>(plans_.size()) || f >= static_cast<int>(graph_.factors().size())) {
    throw std::logic_error("Linearizer::addFactor: factors must be added in graph order");
  }
  planFactor(f);
  contiguousRanges(factor_seconds_, team_.size(), factor_ranges_);
}

double Linearizer::error(const Values& values) {
  const auto& factors = graph_.factors();
  team_.run([&](int t) {
    Scratch& s = scratch_[t];
    const EvalContext ctx{s.workspace.get()};
    for (int f = factor_ranges_[t]; f < factor_ranges_[t + 1]; ++f) {
      factor_errors_[f] = factors[f]->weightedError(values, ctx, s.e);
    }
  });
  double sum = 0.0;  // in factor order, as FactorGraph::error
  for (const double e : factor_errors_) sum += e;
  return sum;
}

void Linearizer::linearizeFactor(int f, const Values& values, Scratch& s) {
  const Factor& factor = *graph_.factors()[f];
  const auto& keys = factor.keys();
  FactorPlan& plan = plans_[f];
  std::vector<Eigen::MatrixXd>& H = s.jacobians[plan.shape];
  for (auto& block : H) block.setZero();

  auto e = s.e.head(plan.dim);
  factor.evaluate(values, e, &H, EvalContext{s.workspace.get()});
  for (std::size_t k = 0; k < keys.size(); ++k) {
    if (H[k].rows() != plan.dim || H[k].cols() != graph_.variableSize(keys[k])) {
      throw std::logic_error("factor " + std::to_string(f) + ": evaluate() resized its Jacobian " +
                             std::to_string(k));
    }
  }

  // Whiten straight into the factor's columns of J (keys in increasing order) and r.
  const int dim = plan.dim;
  const NoiseModel& noise = factor.noise();
  auto J_all = s.J.topLeftCorner(dim, plan.cols);
  auto r_all = s.r.head(dim);
  noise.whitenInto(e, r_all);
  for (std::size_t k = 0; k < keys.size(); ++k) {
    noise.whitenInto(H[k], J_all.middleCols(plan.column_offsets[k], H[k].cols()));
  }

  // Keep the rows that are not exactly zero in r and every column of J: those whose sum of
  // absolute values is not 0 (a sum of non-negative terms is 0 only when all are; NaN and inf
  // propagate, so the same sums tell whether the kept rows are finite). Vectorized over columns.
  auto row_sums = s.row_sums.head(dim);
  row_sums.noalias() = J_all.cwiseAbs().rowwise().sum();
  row_sums += r_all.cwiseAbs();
  int m = 0;
  for (int i = 0; i < dim; ++i) {
    if (row_sums[i] != 0.0) s.rows[m++] = i;
  }
  plan.finite = std::isfinite(row_sums.sum());
  if (m < dim) {  // compact in place: rows[i] >= i, so copying upwards never overwrites a source
    for (int c = 0; c < plan.cols; ++c) {
      double* column = J_all.col(c).data();
      for (int i = 0; i < m; ++i) column[i] = column[s.rows[i]];
    }
    for (int i = 0; i < m; ++i) r_all[i] = r_all[s.rows[i]];
  }
  auto J = s.J.topLeftCorner(m, plan.cols);
  auto r = s.r.head(m);
  plan.active_rows = m;

  plan.hessian.triangularView<Eigen::Upper>().setZero();
  if (m > 0) {
    plan.hessian.selfadjointView<Eigen::Upper>().rankUpdate(J.transpose());
    plan.gradient.noalias() = J.transpose() * r;
  } else {
    plan.gradient.setZero();
  }
}

Linearizer::Linearization Linearizer::linearize(const Values& values) {
  const bool balance = team_.size() > 1;
  team_.run([&](int t) {
    Scratch& s = scratch_[t];
    for (int f = factor_ranges_[t]; f < factor_ranges_[t + 1]; ++f) {
      const auto start = balance ? Clock::now() : Clock::time_point{};
      linearizeFactor(f, values, s);
      if (balance) {
        factor_seconds_[f] = std::chrono::duration<double>(Clock::now() - start).count();
      }
    }
  });
  // Next time, split by the measured costs (they differ by orders of magnitude: a GP prior vs.
  // an obstacle factor with forward kinematics). Which thread evaluates a factor never changes
  // its result, so results stay bit-identical.
  if (balance) contiguousRanges(factor_seconds_, team_.size(), factor_ranges_);
  Linearization result;
  for (const FactorPlan& plan : plans_) {
    result.finite = result.finite && plan.finite;
    result.active_rows += plan.active_rows;
  }
  return result;
}

void Linearizer::assembleBlock(Eigen::VectorXd& hessian, int b) const {
  auto target = system_.block(hessian, b);
  const auto& terms = block_terms_[b];
  if (terms.empty()) {
    target.setZero();
    return;
  }
  const auto rows = target.rows();
  const auto cols = target.cols();
  target = plans_[terms[0].factor].hessian.block(terms[0].row, terms[0].col, rows, cols);
  for (std::size_t i = 1; i < terms.size(); ++i) {
    target += plans_[terms[i].factor].hessian.block(terms[i].row, terms[i].col, rows, cols);
  }
}

void Linearizer::assembleGradient(Eigen::VectorXd& gradient, int k) const {
  auto target = gradient.segment(system_.variableOffset(k), system_.variableSize(k));
  const auto& terms = gradient_terms_[k];
  if (terms.empty()) {
    target.setZero();
    return;
  }
  target = plans_[terms[0].factor].gradient.segment(terms[0].row, target.size());
  for (std::size_t i = 1; i < terms.size(); ++i) {
    target += plans_[terms[i].factor].gradient.segment(terms[i].row, target.size());
  }
}

void Linearizer::assemble(Eigen::VectorXd& hessian, Eigen::VectorXd& gradient) {
  team_.run([&](int t) {
    for (int b = block_ranges_[t]; b < block_ranges_[t + 1]; ++b) assembleBlock(hessian, b);
    for (int k = key_ranges_[t]; k < key_ranges_[t + 1]; ++k) assembleGradient(gradient, k);
  });
}

int Linearizer::splitSubset(const std::vector<int>& factors) {
  subset_costs_.resize(factors.size());
  for (std::size_t i = 0; i < factors.size(); ++i) subset_costs_[i] = factor_seconds_[factors[i]];
  const int parts = std::max(1, std::min(team_.size(), static_cast<int>(factors.size())));
  contiguousRanges(subset_costs_, parts, subset_ranges_);
  return parts;
}

void Linearizer::evaluate(const Values& values, const std::vector<int>& factors,
                          bool zero_regions) {
  const int parts = splitSubset(factors);
  team_.run([&](int t) {
    if (t >= parts) return;
    Scratch& s = scratch_[t];
    const EvalContext ctx{s.workspace.get()};
    for (int i = subset_ranges_[t]; i < subset_ranges_[t + 1]; ++i) {
      const int f = factors[i];
      const Factor& factor = *graph_.factors()[f];
      factor_errors_[f] = factor.weightedError(values, ctx, s.e);
      if (!zero_regions || factor_errors_[f] != 0.0 || factor.linear()) continue;
      Eigen::Index size = 0;
      for (const int k : factor.keys()) size += values[k].size();
      region_weights_[f].resize(size);
      has_region_[f] = factor.zeroRegion(values, ctx, region_weights_[f]) ? 1 : 0;
    }
  });
}

Linearizer::Linearization Linearizer::linearize(const Values& values,
                                                const std::vector<int>& factors) {
  const int parts = splitSubset(factors);
  const bool balance = team_.size() > 1;
  team_.run([&](int t) {
    if (t >= parts) return;
    Scratch& s = scratch_[t];
    for (int i = subset_ranges_[t]; i < subset_ranges_[t + 1]; ++i) {
      const int f = factors[i];
      const auto start = balance ? Clock::now() : Clock::time_point{};
      linearizeFactor(f, values, s);
      if (balance) {
        factor_seconds_[f] = std::chrono::duration<double>(Clock::now() - start).count();
      }
    }
  });
  Linearization result;
  for (const int f : factors) {
    result.finite = result.finite && plans_[f].finite;
    result.active_rows += plans_[f].active_rows;
  }
  return result;
}

void Linearizer::assemble(Eigen::VectorXd& hessian, Eigen::VectorXd& gradient,
                          const std::vector<int>& blocks, const std::vector<int>& keys) {
  for (const int b : blocks) assembleBlock(hessian, b);
  for (const int k : keys) assembleGradient(gradient, k);
}

}  // namespace cast::graph::internal
