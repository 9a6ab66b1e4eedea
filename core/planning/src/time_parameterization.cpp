#include "cast/planning/time_parameterization.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace cast::planning {

void hermite(const Eigen::VectorXd& x_i, const Eigen::VectorXd& x_j, double dt, double tau,
             Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd) {
  const auto d = x_i.size() / 2;
  const double s = tau / dt;
  const double s2 = s * s;
  const double s3 = s2 * s;
  const auto p0 = x_i.head(d), v0 = x_i.tail(d), p1 = x_j.head(d), v1 = x_j.tail(d);
  if (q != nullptr) {
    *q = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * dt * v0 + (-2 * s3 + 3 * s2) * p1 +
         (s3 - s2) * dt * v1;
  }
  if (qd != nullptr) {
    *qd = ((6 * s2 - 6 * s) * p0 + (-6 * s2 + 6 * s) * p1) / dt + (3 * s2 - 4 * s + 1) * v0 +
          (3 * s2 - 2 * s) * v1;
  }
  if (qdd != nullptr) {
    *qdd = ((12 * s - 6) * p0 + (-12 * s + 6) * p1) / (dt * dt) +
           ((6 * s - 4) * v0 + (6 * s - 2) * v1) / dt;
  }
}

std::vector<Eigen::VectorXd> velocitiesFromPositions(std::vector<Eigen::VectorXd> states,
                                                     double dt) {
  if (!(dt > 0.0))
    throw std::invalid_argument("velocitiesFromPositions: dt must be positive, got " +
                                std::to_string(dt));
  for (const Eigen::VectorXd& x : states) {
    if (x.size() % 2 != 0 || x.size() != states.front().size()) {
      throw std::invalid_argument("velocitiesFromPositions: states must be [q; qdot] of one size");
    }
  }
  for (std::size_t k = 1; k + 1 < states.size(); ++k) {
    const auto dof = states[k].size() / 2;
    states[k].tail(dof) = (states[k + 1].head(dof) - states[k - 1].head(dof)) / (2.0 * dt);
  }
  return states;
}

namespace {

// Whether joint i's cubic on [0, dt] leaves [lower, upper] (its extremes: the ends and the roots
// of the quadratic velocity).
bool leavesLimits(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double dt, int i,
                  double lower, double upper) {
  const int dof = static_cast<int>(a.size() / 2);
  // q(s) = h00 q0 + h10 dt v0 + h01 q1 + h11 dt v1, s in [0, 1]; q'(s) is quadratic in s.
  const double q0 = a[i], v0 = a[dof + i] * dt, q1 = b[i], v1 = b[dof + i] * dt;
  const double c2 = 6 * q0 + 3 * v0 - 6 * q1 + 3 * v1;  // q'(s) = c2 s^2 + c1 s + c0
  const double c1 = -6 * q0 - 4 * v0 + 6 * q1 - 2 * v1;
  const double c0 = v0;
  auto q = [&](double s) {
    const double s2 = s * s, s3 = s2 * s;
    return (2 * s3 - 3 * s2 + 1) * q0 + (s3 - 2 * s2 + s) * v0 + (-2 * s3 + 3 * s2) * q1 +
           (s3 - s2) * v1;
  };
  std::vector<double> roots;
  if (std::abs(c2) > 1e-15) {
    const double disc = c1 * c1 - 4 * c2 * c0;
    if (disc >= 0) {
      roots.push_back((-c1 + std::sqrt(disc)) / (2 * c2));
      roots.push_back((-c1 - std::sqrt(disc)) / (2 * c2));
    }
  } else if (std::abs(c1) > 1e-15) {
    roots.push_back(-c0 / c1);
  }
  for (double s : roots) {
    if (s > 0.0 && s < 1.0 && (q(s) < lower || q(s) > upper)) return true;
  }
  return false;
}

}  // namespace

std::vector<Eigen::VectorXd> keepWithinLimits(const robot::RobotModel& model,
                                              std::vector<Eigen::VectorXd> states, double dt) {
  const int dof = model.dof();
  for (int pass = 0; pass < 4 * static_cast<int>(states.size()); ++pass) {
    bool changed = false;
    for (std::size_t k = 0; k + 1 < states.size(); ++k) {
      for (int i = 0; i < dof; ++i) {
        const robot::JointLimits& limits = model.actuatedJoint(i).limits;
        Eigen::VectorXd& a = states[k];
        Eigen::VectorXd& b = states[k + 1];
        if (!leavesLimits(a, b, dt, i, limits.lower, limits.upper)) continue;
        // Monotone (Fritsch-Carlson): velocities along the secant and at most 3x its slope keep
        // the cubic between its end values, which are within the limits.
        const double slope = (b[i] - a[i]) / dt;
        for (double* v : {&a[dof + i], &b[dof + i]}) {
          *v = (slope == 0.0 || *v * slope <= 0.0)
                   ? 0.0
                   : std::copysign(std::min(std::abs(*v), 3 * std::abs(slope)), slope);
        }
        changed = true;
      }
    }
    if (!changed) break;
  }
  return states;
}

namespace {

// Grid points per support interval, on average: the limits are kept at the grid points.
constexpr std::size_t kGridPerInterval = 8;
// Grid points of a path at least.
constexpr std::size_t kMinGrid = 64;
// The fraction of the limits kept at the grid points: room for what happens between them.
constexpr double kGridMargin = 0.99;
// The largest path speed (GP seconds per second), where no joint limits it (the path rests).
constexpr double kMaxPathSpeed = 1e4;
// A joint moving below this fraction of its velocity limit is at rest (restingSpeeds).
constexpr double kRestingVelocity = 1e-6;

// One linear constraint a x + b u <= c on an interval's (x, u): x = sdot^2 at its start, u = sddot
// over it.
struct Halfplane {
  double a, b, c;
};

// A bound on u as a function of x: u <= alpha + beta x (an upper bound) or u >= it (a lower).
struct Line {
  double alpha, beta;
  double at(double x) const { return alpha + beta * x; }
};

// The lines that attain min_k alpha_k + beta_k x somewhere, left to right (decreasing slope),
// into `hull` (a convex hull of the lines' duals); `lines` is reordered.
void lowerEnvelope(std::vector<Line>& lines, std::vector<Line>& hull) {
  std::sort(lines.begin(), lines.end(), [](const Line& p, const Line& q) {
    return p.beta > q.beta || (p.beta == q.beta && p.alpha < q.alpha);
  });
  hull.clear();
  // Where line q starts to undercut line p (p.beta > q.beta).
  auto crossing = [](const Line& p, const Line& q) {
    return (q.alpha - p.alpha) / (p.beta - q.beta);
  };
  for (const Line& line : lines) {
    if (!hull.empty() && hull.back().beta == line.beta) continue;  // a higher parallel line
    while (hull.size() >= 2 &&
           crossing(hull[hull.size() - 2], line) <= crossing(hull[hull.size() - 2], hull.back())) {
      hull.pop_back();
    }
    hull.push_back(line);
  }
}

// The interval [lo, hi] of x >= 0 for which some u satisfies every constraint; empty when
// lo > hi, by about how much a pairwise (Fourier-Motzkin) elimination of u would say, so that a
// set that round-off left empty can be told from one that is. The upper bounds on u form a
// concave envelope U(x), the lower ones a convex L(x), and the feasible x are where the concave
// g = U - L >= 0 within the bounds on x alone: found from g at the envelopes' breakpoints,
// O(m log m + h^2) for m constraints and envelopes of h lines (a few), instead of the m^2 / 4
// pairs.
class FeasibleX {
 public:
  std::pair<double, double> operator()(const std::vector<Halfplane>& constraints) {
    double lo = 0.0, hi = std::numeric_limits<double>::infinity();
    if (!splitBounds(constraints, lo, hi)) return {1.0, 0.0};
    if (upper_.empty() || lower_.empty() || lo > hi) return {lo, hi};
    lowerEnvelope(upper_, u_hull_);
    lowerEnvelope(lower_, l_hull_);
    evaluateBreakpoints(lo, hi);
    // Right of the last point (hi infinite): g's slope there.
    const double tail = std::isfinite(hi) ? 0.0 : u_hull_.back().beta + l_hull_.back().beta;
    const std::size_t last = points_.size() - 1;
    const auto best = static_cast<std::size_t>(std::max_element(values_.begin(), values_.end()) -
                                               values_.begin());
    const bool open_right = !std::isfinite(hi);
    if (values_[best] < 0.0 && !(best == last && open_right && tail > 0.0)) {
      return emptyGap(best, tail, open_right);
    }
    return feasibleRange(hi, tail, open_right);
  }

 private:
  // The constraints sorted into upper bounds on u (upper_), lower ones (lower_, negated) and
  // bounds on x alone ([lo, hi]); false when one holds for no x (0 <= c < 0).
  bool splitBounds(const std::vector<Halfplane>& constraints, double& lo, double& hi) {
    upper_.clear();
    lower_.clear();
    for (const Halfplane& h : constraints) {
      if (h.b > 0.0) {
        upper_.push_back({h.c / h.b, -h.a / h.b});
      } else if (h.b < 0.0) {
        lower_.push_back({-h.c / h.b, h.a / h.b});  // negated: L = -min(-lines)
      } else if (h.a > 0.0) {
        hi = std::min(hi, h.c / h.a);
      } else if (h.a < 0.0) {
        lo = std::max(lo, h.c / h.a);
      } else if (h.c < 0.0) {
        return false;
      }
    }
    return true;
  }

  // The points where g may bend, within [lo, hi], and g there.
  void evaluateBreakpoints(double lo, double hi) {
    points_.assign({lo});
    for (const std::vector<Line>* hull : {&u_hull_, &l_hull_}) {
      for (std::size_t i = 0; i + 1 < hull->size(); ++i) {
        const Line& p = (*hull)[i];
        const Line& q = (*hull)[i + 1];
        const double x = (q.alpha - p.alpha) / (p.beta - q.beta);
        if (x > lo && x < hi) points_.push_back(x);
      }
    }
    if (std::isfinite(hi)) points_.push_back(hi);
    std::sort(points_.begin(), points_.end());
    points_.erase(std::unique(points_.begin(), points_.end()), points_.end());
    values_.resize(points_.size());
    for (std::size_t i = 0; i < points_.size(); ++i) values_[i] = g(points_[i]);
  }

  // Empty (g < 0 at its maximum, point `best`): the gap between the roots of g's two sides around
  // its maximum, at most what the pairwise elimination reports (-g / slope on each side; infinite
  // for a flat side). At a bound on x alone that side ends at the bound; should both, the set is
  // a single point where g < 0, empty by an unknown amount.
  std::pair<double, double> emptyGap(std::size_t best, double tail, bool open_right) const {
    const std::size_t last = points_.size() - 1;
    const double deficit = -values_[best];
    const double infinity = std::numeric_limits<double>::infinity();
    const double left = best > 0 ? slope(best - 1) : 0.0;
    const double right = best < last ? slope(best) : tail;
    const bool left_bound = best == 0;
    const bool right_bound = best == last && !open_right;
    if (left_bound && right_bound) return {points_[best], -infinity};
    const double from = left_bound   ? points_[best]
                        : left > 0.0 ? points_[best] + deficit / left
                                     : infinity;
    const double to = right_bound   ? points_[best]
                      : right < 0.0 ? points_[best] - deficit / -right
                                    : -infinity;
    return {from, to};
  }

  // Not empty: from the first root of g (or lo) to the last (or hi, or open to the right).
  std::pair<double, double> feasibleRange(double hi, double tail, bool open_right) const {
    const std::size_t last = points_.size() - 1;
    double from = points_.front();
    if (values_.front() < 0.0) {
      std::size_t i = 1;
      while (i <= last && values_[i] < 0.0) ++i;
      from = i <= last ? root(i - 1) : points_[last] - values_[last] / tail;
    }
    double to = std::numeric_limits<double>::infinity();
    if (open_right && (tail > 0.0 || (tail == 0.0 && values_[last] >= 0.0))) {
      // g grows (or stays >= 0) without end: the set is open to the right.
    } else if (values_[last] >= 0.0) {
      to = open_right ? points_[last] + values_[last] / -tail : hi;
    } else {
      std::size_t i = last;
      while (values_[i] < 0.0) --i;  // stops at the maximum, which is >= 0 here
      to = root(i);
    }
    return {from, to};
  }

  // U - L (L's lines are stored negated), 0 within round-off of it: where an upper and a lower
  // bound are one line (an equality, e.g. x at the end of an interval held at 0), g is 0 along it
  // and its sign is noise.
  double g(double x) const {
    double u = std::numeric_limits<double>::infinity(), l = u;
    for (const Line& line : u_hull_) u = std::min(u, line.at(x));
    for (const Line& line : l_hull_) l = std::min(l, line.at(x));
    const double value = u + l;
    return std::abs(value) <= 1e-12 * (std::abs(u) + std::abs(l)) ? 0.0 : value;
  }
  // g's slope between points i and i + 1, and where it is zero there.
  double slope(std::size_t i) const {
    return (values_[i + 1] - values_[i]) / (points_[i + 1] - points_[i]);
  }
  double root(std::size_t i) const {
    const double span = values_[i] - values_[i + 1];
    return span != 0.0 ? points_[i] + (points_[i + 1] - points_[i]) * values_[i] / span
                       : points_[i];
  }

  std::vector<Line> upper_, lower_, u_hull_, l_hull_;
  std::vector<double> points_, values_;
};

// The largest u that satisfies every constraint at x (the smallest upper bound), or the largest
// lower bound when rounding leaves them crossed.
double largestU(const std::vector<Halfplane>& constraints, double x) {
  double upper = std::numeric_limits<double>::infinity();
  double lower = -std::numeric_limits<double>::infinity();
  for (const Halfplane& h : constraints) {
    if (h.b > 0.0) upper = std::min(upper, (h.c - h.a * x) / h.b);
    if (h.b < 0.0) lower = std::max(lower, (h.c - h.a * x) / h.b);
  }
  return std::max(upper, lower);
}

// The grid of timeParameterize: path parameters from 0 to the end, spaced evenly in time at full
// speed within each support interval, every support state one of them.
std::vector<double> pathGrid(const std::vector<Eigen::VectorXd>& states, double dt,
                             const Eigen::VectorXd& v_max) {
  constexpr int kTable = 64;  // samples of each interval's length
  const std::size_t intervals = states.size() - 1;
  std::vector<std::vector<double>> length(intervals, std::vector<double>(kTable + 1, 0.0));
  double total = 0.0;
  Eigen::VectorXd d1;
  for (std::size_t k = 0; k < intervals; ++k) {
    double previous = 0.0;
    for (int i = 0; i <= kTable; ++i) {
      hermite(states[k], states[k + 1], dt, dt * i / kTable, nullptr, &d1, nullptr);
      const double speed = d1.cwiseQuotient(v_max).norm();
      if (i > 0) length[k][i] = length[k][i - 1] + 0.5 * (previous + speed) * dt / kTable;
      previous = speed;
    }
    total += length[k].back();
  }
  std::vector<double> s{0.0};
  const double budget = static_cast<double>(std::max(intervals * kGridPerInterval, kMinGrid));
  for (std::size_t k = 0; k < intervals; ++k) {
    const std::vector<double>& table = length[k];
    const double share = total > 0.0 ? table.back() / total : 1.0 / static_cast<double>(intervals);
    const int points = std::max(2, static_cast<int>(std::lround(budget * share)));
    int i = 0;
    for (int p = 1; p < points; ++p) {
      const double target = table.back() * p / points;
      while (i + 1 < kTable && table[i + 1] < target) ++i;
      const double span = table[i + 1] - table[i];
      const double f = span > 0.0 ? (target - table[i]) / span : 0.0;
      s.push_back(dt * (static_cast<double>(k) + (i + f) / kTable));
    }
    s.push_back(dt * static_cast<double>(k + 1));
  }
  return s;
}

void checkTimingInput(const robot::RobotModel& model, const std::vector<Eigen::VectorXd>& input,
                      double dt, const TimingOptions& options) {
  const int dof = model.dof();
  if (input.size() < 2) throw std::invalid_argument("timing: need at least 2 support states");
  for (const Eigen::VectorXd& x : input) {
    if (x.size() != 2 * dof || !x.allFinite()) {
      throw std::invalid_argument("timing: every state needs 2 x dof finite values");
    }
  }
  if (!(dt > 0.0) || !(options.speed_scale > 0.0) || options.speed_scale > 1.0 ||
      !(options.rate_hz > 0.0) || !(options.start_path_speed >= 0.0) ||
      !std::isfinite(options.start_path_speed)) {
    throw std::invalid_argument(
        "timing: need dt > 0, 0 < speed_scale <= 1, rate_hz > 0 and a finite start_path_speed "
        ">= 0");
  }
}

// The path's derivatives on the grid: at each point q' = dq/ds (continuous) and, at both ends
// and the middle of each grid interval, q'' = d2q/ds2 from that interval's own cubic (q'' jumps
// at the support states).
struct GridDerivatives {
  std::vector<Eigen::VectorXd> d1, d2_from, d2_to, d1_mid, d2_mid;
};

GridDerivatives gridDerivatives(const std::vector<Eigen::VectorXd>& states, double dt,
                                const std::vector<double>& s) {
  const std::size_t intervals = states.size() - 1;
  const std::size_t n = s.size();
  GridDerivatives d{std::vector<Eigen::VectorXd>(n), std::vector<Eigen::VectorXd>(n - 1),
                    std::vector<Eigen::VectorXd>(n - 1), std::vector<Eigen::VectorXd>(n - 1),
                    std::vector<Eigen::VectorXd>(n - 1)};
  Eigen::VectorXd unused;
  for (std::size_t g = 0; g + 1 < n; ++g) {
    // The grid interval's cubic: the support interval holding its middle.
    const double middle = 0.5 * (s[g] + s[g + 1]);
    const std::size_t k = std::min(static_cast<std::size_t>(middle / dt), intervals - 1);
    const double from = dt * static_cast<double>(k);
    const double tau = std::clamp(s[g] - from, 0.0, dt);
    const double tau_to = std::clamp(s[g + 1] - from, 0.0, dt);
    hermite(states[k], states[k + 1], dt, tau, nullptr, &d.d1[g], &d.d2_from[g]);
    hermite(states[k], states[k + 1], dt, tau_to, nullptr, &unused, &d.d2_to[g]);
    hermite(states[k], states[k + 1], dt, 0.5 * (tau + tau_to), nullptr, &d.d1_mid[g],
            &d.d2_mid[g]);
    if (g + 2 == n) d.d1[g + 1] = unused;
  }
  return d;
}

// The reachability problem (TOPP-RA) on the grid over the path parameter s (GP time): the grid
// (pathGrid), the path's derivatives there, and the limits it keeps, a little inside the joint
// limits for what happens between grid points.
class GridLimits {
 public:
  GridLimits(const std::vector<Eigen::VectorXd>& states, double dt, const Eigen::VectorXd& v_max,
             const Eigen::VectorXd& a_max)
      : s(pathGrid(states, dt, v_max)),
        d(gridDerivatives(states, dt, s)),
        v_grid_(kGridMargin * v_max),
        a_grid_(kGridMargin * a_max),
        cap_(s.size()) {
    for (std::size_t g = 0; g < s.size(); ++g) cap_[g] = velocityCap(g);
  }

  // The constraints of interval g in (x_g, u): accelerations q' u + q'' x within the limits and
  // velocities |q'| sqrt(x) within theirs at both of its ends and its middle (x = x_g + 2 d u at
  // distance d along it), and x_{g+1} in [lo, hi].
  const std::vector<Halfplane>& constraints(std::size_t g, double lo, double hi) {
    const double delta = s[g + 1] - s[g];
    constraints_.clear();
    for (Eigen::Index j = 0; j < v_grid_.size(); ++j) {
      for (const double sign : {1.0, -1.0}) {
        constraints_.push_back({sign * d.d2_from[g][j], sign * d.d1[g][j], a_grid_[j]});
        constraints_.push_back({sign * d.d2_to[g][j],
                                sign * (d.d1[g + 1][j] + 2 * delta * d.d2_to[g][j]), a_grid_[j]});
        constraints_.push_back(
            {sign * d.d2_mid[g][j], sign * (d.d1_mid[g][j] + delta * d.d2_mid[g][j]), a_grid_[j]});
      }
      if (d.d1_mid[g][j] != 0.0) {
        constraints_.push_back({1.0, delta, std::pow(v_grid_[j] / d.d1_mid[g][j], 2)});
      }
    }
    constraints_.push_back({1.0, 0.0, cap_[g]});
    constraints_.push_back({1.0, 2 * delta, std::min(cap_[g + 1], hi)});
    constraints_.push_back({-1.0, -2 * delta, -lo});
    return constraints_;
  }

  // The path speeds at an end that leave the robot at rest there: only zero, unless the path
  // itself rests there (q' = 0, as the planner's paths do): then any speed whose acceleration
  // q'' sdot^2 keeps the limits. Forcing sdot = 0 where q' = 0 would start and stop twice as
  // slowly as the robot can. An estimate's end (an execution's remainder) rests only nearly
  // (q' ~ 1e-8): at rest means every joint below kRestingVelocity of its limit at that speed.
  // Taken as moving, its end would have to be reached at sdot = 0 past a curved last stretch
  // that the forward pass may enter at sdot = 0 too: an interval crawled at zero speed (a
  // 2.9e7 s remainder, found executing the post-and-lintel build).
  double restingSpeeds(const Eigen::VectorXd& q1, const Eigen::VectorXd& q2) const {
    double most = kMaxPathSpeed * kMaxPathSpeed;
    for (Eigen::Index j = 0; j < v_grid_.size(); ++j) {
      if (q2[j] != 0.0) most = std::min(most, a_grid_[j] / std::abs(q2[j]));
    }
    const double sdot = std::sqrt(most);
    for (Eigen::Index j = 0; j < v_grid_.size(); ++j) {
      if (std::abs(q1[j]) * sdot > kRestingVelocity * v_grid_[j]) return 0.0;
    }
    return most;
  }

  const std::vector<double> s;  // the grid
  const GridDerivatives d;

 private:
  // x = sdot^2 at grid point g is at most this (joint velocities |q'| sdot <= v).
  double velocityCap(std::size_t g) const {
    double cap = kMaxPathSpeed * kMaxPathSpeed;
    for (Eigen::Index j = 0; j < v_grid_.size(); ++j) {
      if (d.d1[g][j] != 0.0) cap = std::min(cap, std::pow(v_grid_[j] / d.d1[g][j], 2));
    }
    return cap;
  }

  const Eigen::VectorXd v_grid_, a_grid_;
  std::vector<double> cap_;
  std::vector<Halfplane> constraints_;
};

// Backward pass: the controllable sets [lo_g, hi_g] of x = sdot^2, from which the goal is
// reached at rest.
struct Controllable {
  std::vector<double> lo, hi;
};

Controllable backwardPass(GridLimits& limits) {
  const std::size_t n = limits.s.size();
  FeasibleX feasibleX;
  Controllable sets{std::vector<double>(n, 0.0), std::vector<double>(n, 0.0)};
  std::vector<double>& lo = sets.lo;
  std::vector<double>& hi = sets.hi;
  hi.back() = limits.restingSpeeds(limits.d.d1.back(), limits.d.d2_to.back());
  for (std::size_t g = n - 1; g-- > 0;) {
    const auto [l, h] = feasibleX(limits.constraints(g, lo[g + 1], hi[g + 1]));
    if (!(l <= h + 1e-9 * (1.0 + std::abs(h)))) {
      throw TimingFailed("timing: no feasible path speed (the limits cannot hold)");
    }
    lo[g] = std::max(0.0, std::min(l, h));
    hi[g] = std::max(lo[g], h);
  }
  return sets;
}

// Forward pass: from the start speed (rest, or start_path_speed), the largest acceleration
// u = sddot that stays controllable, and x = sdot^2 at each grid point.
struct PathSpeeds {
  std::vector<double> x, u;
};

PathSpeeds forwardPass(GridLimits& limits, const Controllable& sets, double start_path_speed) {
  const std::vector<double>& s = limits.s;
  const std::size_t n = s.size();
  PathSpeeds speeds{std::vector<double>(n, 0.0), std::vector<double>(n - 1, 0.0)};
  std::vector<double>& x = speeds.x;
  std::vector<double>& u = speeds.u;
  const double start_x = start_path_speed > 0.0
                             ? start_path_speed * start_path_speed
                             : limits.restingSpeeds(limits.d.d1.front(), limits.d.d2_from.front());
  x.front() = std::clamp(start_x, sets.lo.front(), sets.hi.front());
  for (std::size_t g = 0; g + 1 < n; ++g) {
    const std::vector<Halfplane>& constraints =
        limits.constraints(g, sets.lo[g + 1], sets.hi[g + 1]);
    const double delta = s[g + 1] - s[g];
    u[g] = largestU(constraints, x[g]);
    x[g + 1] = std::clamp(x[g] + 2 * delta * u[g], sets.lo[g + 1], sets.hi[g + 1]);
    u[g] = (x[g + 1] - x[g]) / (2 * delta);  // what the clamp kept
  }
  return speeds;
}

// Times at the grid points: constant sddot over each interval.
std::vector<double> gridTimes(const std::vector<double>& s, const std::vector<double>& x) {
  std::vector<double> t(s.size(), 0.0);
  for (std::size_t g = 0; g + 1 < s.size(); ++g) {
    const double speed_sum = std::sqrt(x[g]) + std::sqrt(x[g + 1]);
    if (!(speed_sum > 0.0)) {
      std::ostringstream text;
      text << "timing: the path speed vanishes between s = " << s[g] << " and " << s[g + 1];
      throw TimingFailed(text.str());
    }
    t[g + 1] = t[g] + 2 * (s[g + 1] - s[g]) / speed_sum;
  }
  return t;
}

// The timed path sampled at rate_hz, its time stretched uniformly by a factor c (velocities scale
// by 1/c, accelerations by 1/c^2).
class Sampler {
 public:
  Sampler(const std::vector<Eigen::VectorXd>& states, double dt, const std::vector<double>& s,
          const PathSpeeds& speeds, const std::vector<double>& t, const Eigen::VectorXd& v_max,
          const Eigen::VectorXd& a_max, const TimingOptions& options)
      : states_(states),
        dt_(dt),
        s_(s),
        x_(speeds.x),
        u_(speeds.u),
        t_(t),
        v_max_(v_max),
        a_max_(a_max),
        options_(options) {}

  // @throws TooManySamples when the stretched duration needs more than options.max_samples.
  TimedTrajectory sampled(double c) {
    TimedTrajectory out;
    out.duration_s = c * t_.back();
    const double needed = std::ceil(out.duration_s * options_.rate_hz) + 1.0;
    if (!(needed <= static_cast<double>(options_.max_samples))) {
      std::ostringstream text;
      text << "the " << out.duration_s << " s trajectory needs " << needed << " samples at "
           << options_.rate_hz << " Hz, more than " << options_.max_samples
           << ": lower rate_hz or raise speed_scale";
      throw TooManySamples(text.str());
    }
    const double step = 1.0 / options_.rate_hz;
    for (long i = 0;; ++i) {
      const double time = static_cast<double>(i) * step;
      if (time >= out.duration_s - 1e-9) break;
      out.samples.push_back(sampleAt(time / c, c));
    }
    TimedSample last = sampleAt(t_.back(), c);
    last.t = out.duration_s;
    last.q = states_.back().head(v_max_.size());  // exactly the goal, at rest
    last.qd.setZero();
    out.samples.push_back(std::move(last));
    for (const TimedSample& sample : out.samples) {
      out.velocity_usage =
          std::max(out.velocity_usage, sample.qd.cwiseAbs().cwiseQuotient(v_max_).maxCoeff());
      out.acceleration_usage =
          std::max(out.acceleration_usage, sample.qdd.cwiseAbs().cwiseQuotient(a_max_).maxCoeff());
    }
    return out;
  }

 private:
  // The sample at unstretched time `path_time` (non-decreasing between calls, or back to 0).
  TimedSample sampleAt(double path_time, double c) {
    const std::size_t n = s_.size();
    const std::size_t intervals = states_.size() - 1;
    if (path_time < t_[g_]) g_ = 0;
    while (g_ + 2 < n && t_[g_ + 1] <= path_time) ++g_;
    const double local = std::clamp(path_time - t_[g_], 0.0, t_[g_ + 1] - t_[g_]);
    const double sdot0 = std::sqrt(x_[g_]);
    const double path = std::min(s_[g_] + sdot0 * local + 0.5 * u_[g_] * local * local, s_.back());
    const double sdot = std::max(0.0, sdot0 + u_[g_] * local);
    const std::size_t k = std::min(static_cast<std::size_t>(path / dt_), intervals - 1);
    const double tau = std::clamp(path - dt_ * static_cast<double>(k), 0.0, dt_);
    TimedSample sample;
    sample.t = c * path_time;
    sample.s = path;
    Eigen::VectorXd q1, q2;
    hermite(states_[k], states_[k + 1], dt_, tau, &sample.q, &q1, &q2);
    sample.qd = q1 * (sdot / c);
    sample.qdd = (q1 * u_[g_] + q2 * (sdot * sdot)) / (c * c);
    return sample;
  }

  const std::vector<Eigen::VectorXd>& states_;
  const double dt_;
  const std::vector<double>& s_;
  const std::vector<double>& x_;
  const std::vector<double>& u_;
  const std::vector<double>& t_;
  const Eigen::VectorXd& v_max_;
  const Eigen::VectorXd& a_max_;
  const TimingOptions& options_;
  std::size_t g_ = 0;  // the grid interval of the last sample
};

// Samples at rate_hz. Between grid points the limits can be exceeded a little: time is then
// stretched uniformly by the smallest factor c that keeps every sample within them. Samples at
// the stretched times fall elsewhere on the path, where the limits may bind a little harder:
// each round stretches 1e-4 more than the samples ask, so a few settle it (by the exact excess
// alone, 8 rounds still left 1e-5 over in about 0.1 % of an execution's re-timed remainders).
TimedTrajectory sampleWithinLimits(Sampler& sampler) {
  double c = 1.0;
  TimedTrajectory out = sampler.sampled(c);
  for (int round = 0; round < 8; ++round) {
    const double excess = std::max(out.velocity_usage, std::sqrt(out.acceleration_usage));
    if (excess <= 1.0) break;
    c *= excess * (1.0 + 1e-4);
    out = sampler.sampled(c);
  }
  return out;
}

}  // namespace

TimedTrajectory timeParameterize(const robot::RobotModel& model,
                                 const std::vector<Eigen::VectorXd>& input, double dt,
                                 const TimingOptions& options) {
  checkTimingInput(model, input, dt, options);
  const int dof = model.dof();
  const std::vector<Eigen::VectorXd> states = keepWithinLimits(model, input, dt);
  Eigen::VectorXd v_max(dof), a_max(dof);
  for (int i = 0; i < dof; ++i) {
    v_max[i] = options.speed_scale * model.actuatedJoint(i).limits.velocity;
    a_max[i] = options.speed_scale * model.actuatedJoint(i).limits.acceleration;
  }
  // The grid over the path parameter s (GP time). Points are spaced evenly in time at full
  // speed (the length of q' / v_max), about kGridPerInterval per support interval on average, and
  // every support state is one: near a rest the path's own speed |q'| vanishes, and points evenly
  // in s would leave the start and the end too coarse.
  GridLimits limits(states, dt, v_max, a_max);
  const Controllable sets = backwardPass(limits);
  const PathSpeeds speeds = forwardPass(limits, sets, options.start_path_speed);
  const std::vector<double> t = gridTimes(limits.s, speeds.x);
  Sampler sampler(states, dt, limits.s, speeds, t, v_max, a_max, options);
  return sampleWithinLimits(sampler);
}

}  // namespace cast::planning
