#include "cast/geometry/sphere_model.hpp"

#include "cast/geometry/distance_field.hpp"
#include "cast/geometry/triangle_tree.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <numbers>
#include <optional>
#include <set>
#include <stdexcept>
#include <tuple>
#include <utility>

namespace cast::geometry {
namespace {

// Every surface point lies within this factor times the spacing of a sample (sampleSurface):
// a point p of a triangle lies in a grid cell of diagonal <= spacing; if a corner of that cell
// is in the triangle it is a sample within `spacing`; otherwise the triangle's boundary crosses
// the cell within `spacing` of p, and edge samples are spacing/2 apart, so one lies within
// spacing/4 of the crossing.
constexpr double kFillDistanceFactor = 1.25;

// A fit held to a protrusion bound covers coarse samples no farther apart than this, whatever
// the mesh's size (a 40 m rail's 1500 samples would be 18 cm apart).
constexpr double kMaxBoundedCoarseSpacing_m = 0.04;
// ... and picks among candidate centres no farther apart than this.
constexpr double kMaxBoundedCandidateSpacing_m = 0.02;
// ... but among no more than about this many (a cover's cost grows with their number).
constexpr double kMaxBoundedCandidates = 20000;

struct Candidate {
  Eigen::Vector3d center;
  double depth;
};

double meshVolume(const TriangleMesh& mesh) {
  double volume = 0.0;
  for (const auto& t : mesh.triangles) {
    volume += mesh.vertices[t[0]].dot(mesh.vertices[t[1]].cross(mesh.vertices[t[2]])) / 6.0;
  }
  return std::abs(volume);
}

// Interior nodes of the mesh's own distance field at `cell`, refined until there are enough of
// them.
std::vector<Candidate> interiorCandidates(const TriangleMesh& mesh, double cell) {
  const Eigen::AlignedBox3d box = bounds(mesh);
  const double diagonal = box.diagonal().norm();
  for (int attempt = 0; attempt < 4; ++attempt, cell /= 2.0) {
    FieldOptions options;
    options.cell_m = cell;
    options.max_distance_m = std::max(diagonal, cell);
    options.margin_m = 2.0 * cell;
    options.planes.clear();
    options.threads = 1;
    const DistanceField field = DistanceField::build({{"mesh", mesh}}, options);
    std::vector<Candidate> candidates;
    const Eigen::Vector3i n = field.dims();
    for (int k = 0; k < n.z(); ++k) {
      for (int j = 0; j < n.y(); ++j) {
        for (int i = 0; i < n.x(); ++i) {
          const float value = field.node(i, j, k);
          if (value < 0.0f) {
            candidates.push_back(
                {field.origin() + cell * Eigen::Vector3d(i, j, k), -static_cast<double>(value)});
          }
        }
      }
    }
    if (candidates.size() >= 8) return candidates;
  }
  return {};
}

// Surface samples bucketed in a uniform grid, to find those within a radius of a point.
class SampleGrid {
 public:
  SampleGrid(const std::vector<Eigen::Vector3d>& samples, double cell)
      : samples_(samples), cell_(cell) {
    Eigen::AlignedBox3d box;
    for (const Eigen::Vector3d& p : samples) box.extend(p);
    origin_ = box.min();
    dims_ = ((box.max() - box.min()) / cell_).array().floor().cast<int>() + 1;
    first_.assign(static_cast<std::size_t>(dims_.prod()) + 1, 0);
    std::vector<int> cell_of(samples.size());
    for (std::size_t s = 0; s < samples.size(); ++s) {
      cell_of[s] = index(cellOf(samples[s]));
      ++first_[static_cast<std::size_t>(cell_of[s]) + 1];
    }
    for (std::size_t c = 1; c < first_.size(); ++c) first_[c] += first_[c - 1];
    order_.resize(samples.size());
    std::vector<int> fill(first_.begin(), first_.end() - 1);
    for (std::size_t s = 0; s < samples.size(); ++s)
      order_[fill[cell_of[s]]++] = static_cast<int>(s);
  }

  /// Calls visit(s) for every sample s within `radius` of `center`.
  template <typename Visit>
  void within(const Eigen::Vector3d& center, double radius, Visit visit) const {
    const Eigen::Vector3i lo = cellOf(center.array() - radius).cwiseMax(0);
    const Eigen::Vector3i hi =
        cellOf(center.array() + radius).cwiseMin(dims_ - Eigen::Vector3i::Ones());
    const double r2 = radius * radius;
    for (int k = lo.z(); k <= hi.z(); ++k) {
      for (int j = lo.y(); j <= hi.y(); ++j) {
        for (int i = lo.x(); i <= hi.x(); ++i) {
          const int c = index({i, j, k});
          for (int n = first_[c]; n < first_[c + 1]; ++n) {
            const int s = order_[n];
            if ((samples_[s] - center).squaredNorm() <= r2) visit(s);
          }
        }
      }
    }
  }

 private:
  Eigen::Vector3i cellOf(const Eigen::Vector3d& p) const {
    return ((p - origin_) / cell_).array().floor().cast<int>();
  }
  int index(const Eigen::Vector3i& c) const {
    return c.x() + dims_.x() * (c.y() + dims_.y() * c.z());
  }

  const std::vector<Eigen::Vector3d>& samples_;
  double cell_;
  Eigen::Vector3d origin_;
  Eigen::Vector3i dims_;
  std::vector<int> first_;  ///< samples of cell c: order_[first_[c] .. first_[c + 1])
  std::vector<int> order_;
};

// Greedy set cover of the grid's samples by candidate spheres of radius depth + delta. Returns
// the chosen candidate indices, or nothing when a sample cannot be covered or the budget is
// exceeded.
std::optional<std::vector<int>> greedyCover(const std::vector<Candidate>& candidates,
                                            const SampleGrid& grid, std::size_t sample_count,
                                            double delta, int budget) {
  const std::size_t k_count = candidates.size();
  // Which samples each candidate covers, in one pass, as flat lists (CSR) both ways.
  std::vector<int> cover_first(k_count + 1, 0);
  std::vector<int> cover_samples;
  cover_samples.reserve(k_count * 64);
  std::vector<int> by_count(sample_count + 1, 0);
  for (std::size_t c = 0; c < k_count; ++c) {
    grid.within(candidates[c].center, candidates[c].depth + delta, [&](int s) {
      cover_samples.push_back(s);
      ++by_count[static_cast<std::size_t>(s) + 1];
    });
    cover_first[c + 1] = static_cast<int>(cover_samples.size());
  }
  std::vector<int> gain(k_count);
  for (std::size_t c = 0; c < k_count; ++c) gain[c] = cover_first[c + 1] - cover_first[c];
  {
    // When even the largest covers cannot reach every sample within the budget, refuse early.
    std::vector<int> largest = gain;
    const std::size_t top = std::min<std::size_t>(static_cast<std::size_t>(budget), k_count);
    std::partial_sort(largest.begin(), largest.begin() + static_cast<std::ptrdiff_t>(top),
                      largest.end(), std::greater<>());
    std::size_t reach = 0;
    for (std::size_t i = 0; i < top; ++i) reach += static_cast<std::size_t>(largest[i]);
    if (reach < sample_count) return std::nullopt;
  }
  for (std::size_t s = 0; s < sample_count; ++s) {
    if (by_count[s + 1] == 0) return std::nullopt;  // a sample no candidate covers
    by_count[s + 1] += by_count[s];
  }
  std::vector<int> by_candidates(cover_samples.size());
  {
    std::vector<int> fill(by_count.begin(), by_count.end() - 1);
    for (std::size_t c = 0; c < k_count; ++c) {
      for (int n = cover_first[c]; n < cover_first[c + 1]; ++n) {
        by_candidates[static_cast<std::size_t>(
            fill[static_cast<std::size_t>(cover_samples[n])]++)] = static_cast<int>(c);
      }
    }
  }
  std::vector<bool> covered(sample_count, false);
  std::size_t remaining = sample_count;
  std::vector<int> chosen;
  while (remaining > 0) {
    if (static_cast<int>(chosen.size()) >= budget) return std::nullopt;
    const int best = static_cast<int>(std::max_element(gain.begin(), gain.end()) - gain.begin());
    chosen.push_back(best);
    for (int n = cover_first[best]; n < cover_first[best + 1]; ++n) {
      const int s = cover_samples[static_cast<std::size_t>(n)];
      if (covered[s]) continue;
      covered[s] = true;
      --remaining;
      for (int m = by_count[s]; m < by_count[s + 1]; ++m) --gain[by_candidates[m]];
    }
  }
  return chosen;
}

// The first index in [lo, hi) where the predicate holds, by bisection (hi when none is found;
// the predicate is taken to hold at hi).
template <typename Predicate>
std::size_t bisectFirstTrue(std::size_t lo, std::size_t hi, Predicate holds) {
  while (lo < hi) {
    const std::size_t mid = (lo + hi) / 2;
    if (holds(mid)) {
      hi = mid;
    } else {
      lo = mid + 1;
    }
  }
  return lo;
}

// The first index in [begin, end) where the monotone predicate (false ... false true ... true)
// holds, or end: galloping from begin (the answers are usually near it, and each test costs more
// the farther it lies), then bisection.
template <typename Predicate>
std::size_t firstTrue(std::size_t begin, std::size_t end, Predicate holds) {
  std::size_t known_false = begin;  // every index below it is false
  std::size_t step = 1;
  std::size_t probe = begin;
  while (probe < end && !holds(probe)) {
    known_false = probe + 1;
    probe = begin + 2 * step - 1;
    step *= 2;
  }
  return bisectFirstTrue(known_false, std::min(probe, end), holds);  // holds(probe) or end
}

std::vector<Eigen::Vector3d> fibonacciSphere(const Sphere& sphere, int count) {
  std::vector<Eigen::Vector3d> points;
  points.reserve(static_cast<std::size_t>(count));
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < count; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / count;
    const double r = std::sqrt(1.0 - z * z);
    const double a = golden * i;
    points.push_back(sphere.center +
                     sphere.radius * Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z));
  }
  return points;
}

}  // namespace

std::vector<Eigen::Vector3d> sampleSurface(const TriangleMesh& mesh, double spacing) {
  if (!(spacing > 0.0))
    throw std::invalid_argument("sampleSurface: spacing must be positive, got " +
                                std::to_string(spacing));
  std::vector<Eigen::Vector3d> samples;
  std::set<int> used_vertices;
  std::set<std::pair<int, int>> edges;
  const double grid_step = spacing / std::sqrt(2.0);  // cell diagonal <= spacing
  for (const auto& t : mesh.triangles) {
    for (int e = 0; e < 3; ++e) {
      const int a = t[e];
      const int b = t[(e + 1) % 3];
      used_vertices.insert(a);
      if (!edges.insert({std::min(a, b), std::max(a, b)}).second) continue;
      const Eigen::Vector3d& pa = mesh.vertices[a];
      const Eigen::Vector3d& pb = mesh.vertices[b];
      const int n = static_cast<int>(std::ceil((pb - pa).norm() / (0.5 * spacing)));
      for (int i = 1; i < n; ++i) samples.push_back(pa + (pb - pa) * (static_cast<double>(i) / n));
    }
    // A grid in the triangle's plane aligned with its longest edge; every grid point in the
    // triangle (boundary included) is a sample.
    int first = 0;
    double longest = 0.0;
    for (int e = 0; e < 3; ++e) {
      const double length = (mesh.vertices[t[(e + 1) % 3]] - mesh.vertices[t[e]]).norm();
      if (length > longest) {
        longest = length;
        first = e;
      }
    }
    const Eigen::Vector3d& a = mesh.vertices[t[first]];
    const Eigen::Vector3d& b = mesh.vertices[t[(first + 1) % 3]];
    const Eigen::Vector3d& c = mesh.vertices[t[(first + 2) % 3]];
    const Eigen::Vector3d u_axis = (b - a) / longest;
    const Eigen::Vector3d w = (c - a) - (c - a).dot(u_axis) * u_axis;
    const double height = w.norm();
    const Eigen::Vector3d v_axis = w / height;
    const double cu = (c - a).dot(u_axis);  // apex position along the base, in [0, longest]
    const int nu = std::max(1, static_cast<int>(std::ceil(longest / grid_step)));
    const int nv = std::max(1, static_cast<int>(std::ceil(height / grid_step)));
    for (int j = 0; j <= nv; ++j) {
      const double v = height * j / nv;
      // At height v the triangle spans u in [cu * v / H, L + (cu - L) * v / H].
      const double u_lo = cu * v / height;
      const double u_hi = longest + (cu - longest) * v / height;
      for (int i = 0; i <= nu; ++i) {
        const double u = longest * i / nu;
        if (u >= u_lo && u <= u_hi) samples.push_back(a + u * u_axis + v * v_axis);
      }
    }
  }
  for (int v : used_vertices) samples.push_back(mesh.vertices[v]);
  return samples;
}

SphereModel fitSpheres(const TriangleMesh& mesh, const SphereFitOptions& options,
                       std::vector<double>* protrusion_samples) {
  const std::pair<const char*, double> positive[] = {
      {"max_spheres", static_cast<double>(options.max_spheres)},
      {"dense_spacing_m", options.dense_spacing_m},
      {"coarse_samples", static_cast<double>(options.coarse_samples)},
      {"candidates", static_cast<double>(options.candidates)}};
  for (const auto& [name, value] : positive) {
    if (!(value > 0.0)) {
      throw std::invalid_argument(std::string("fitSpheres: ") + name + " must be positive, got " +
                                  std::to_string(value));
    }
  }
  if (!(options.target_protrusion_m >= 0.0)) {
    throw std::invalid_argument("fitSpheres: target_protrusion_m must be >= 0, got " +
                                std::to_string(options.target_protrusion_m));
  }
  // What a cover at allowance delta works with: coarse surface samples and candidate centres.
  // Unbounded fits use one sampling for every delta; a bounded fit samples and places centres
  // finer for small allowances (no coarser than the allowance, down to 4 cm samples and 3 cm
  // centres), since centres h apart place a sphere up to 0.87 h off where it is needed.
  const double base_spacing =
      std::max(options.dense_spacing_m, std::sqrt(surfaceArea(mesh) / options.coarse_samples));
  const double volume = std::max(meshVolume(mesh), 1e-12);
  const double base_cell = std::clamp(std::cbrt(volume / options.candidates), 0.004, 0.1);
  struct CoverInput {
    std::vector<Eigen::Vector3d> samples;
    std::unique_ptr<SampleGrid> grid;
    std::vector<Candidate> candidates;
  };
  std::map<std::pair<double, double>, CoverInput> inputs;
  const TriangleTree tree(mesh);
  auto inputFor = [&](double delta, bool refined) -> const CoverInput& {
    double spacing = base_spacing;
    double cell = base_cell;
    if (refined) {
      spacing =
          std::min(spacing, std::max({delta, options.dense_spacing_m, kMaxBoundedCoarseSpacing_m}));
      cell = std::min(cell, std::max({0.75 * delta, kMaxBoundedCandidateSpacing_m,
                                      std::cbrt(volume / kMaxBoundedCandidates)}));
    }
    auto [it, added] = inputs.try_emplace({spacing, cell});
    CoverInput& input = it->second;
    if (!added) return input;
    input.samples = sampleSurface(mesh, spacing);
    input.grid = std::make_unique<SampleGrid>(input.samples, std::max(4.0 * spacing, 0.02));
    input.candidates = interiorCandidates(mesh, cell);
    // The bounds' centre is often the best single centre (spheres, cubes); grid nodes miss it.
    const Eigen::Vector3d center = bounds(mesh).center();
    if (tree.windingNumber(center) >= 0.5) {
      input.candidates.push_back(
          {center, tree.distance(center, std::numeric_limits<double>::max())});
    }
    if (input.candidates.empty()) {  // no interior (open or paper-thin): spheres on the surface
      for (const Eigen::Vector3d& p : input.samples) input.candidates.push_back({p, 0.0});
    }
    return input;
  };
  std::map<std::tuple<double, int, bool>, std::optional<std::vector<int>>> covers;  // tried
  auto cover = [&](double delta, int budget,
                   bool refined) -> const std::optional<std::vector<int>>& {
    auto [it, added] = covers.try_emplace({delta, budget, refined});
    if (added) {
      const CoverInput& input = inputFor(delta, refined);
      it->second = greedyCover(input.candidates, *input.grid, input.samples.size(), delta, budget);
    }
    return it->second;
  };

  const double diagonal = bounds(mesh).diagonal().norm();
  std::vector<double> ladder;
  for (double delta :
       {0.005, 0.01, 0.015, 0.02, 0.025, 0.03, 0.035, 0.04, 0.045, 0.05, 0.055, 0.06, 0.07, 0.08,
        0.09,  0.1,  0.125, 0.15, 0.2,   0.25, 0.3,   0.4,  0.5,   0.75, 1.0,   1.5,  2.0,  3.0}) {
    if (delta >= options.target_protrusion_m - 1e-12 && delta < diagonal) ladder.push_back(delta);
  }

  // The spheres of a cover at allowance delta, grown to contain every dense sample and then by
  // the fill distance, with their quality.
  struct Fit {
    SphereModel model;
    std::vector<double> protrusion;
  };
  auto finish = [&](std::vector<Sphere> spheres, double allowance) {
    // A coarse fit (large allowance) needs no finer sampling than a fraction of its allowance.
    const double dense = std::max(options.dense_spacing_m, allowance / 8.0);
    for (const Eigen::Vector3d& p : sampleSurface(mesh, dense)) {
      double least = std::numeric_limits<double>::infinity();
      std::size_t which = 0;
      for (std::size_t s = 0; s < spheres.size(); ++s) {
        const double growth = (p - spheres[s].center).norm() - spheres[s].radius;
        if (growth < least) {
          least = growth;
          which = s;
        }
      }
      if (least > 0.0) spheres[which].radius += least;
    }
    for (Sphere& sphere : spheres) sphere.radius += kFillDistanceFactor * dense;
    Fit fit;
    fit.model.spheres = std::move(spheres);
    fit.model.quality = evaluateSpheres(mesh, fit.model.spheres, 1.37 * dense, &fit.protrusion);
    fit.model.quality.allowance_m = allowance;
    return fit;
  };
  auto fitAt = [&](std::size_t index, int budget, bool refined) -> std::optional<Fit> {
    const std::optional<std::vector<int>> chosen = cover(ladder[index], budget, refined);
    if (!chosen) return std::nullopt;
    const std::vector<Candidate>& candidates = inputFor(ladder[index], refined).candidates;
    std::vector<Sphere> spheres;
    for (int c : *chosen) {
      spheres.push_back({candidates[c].center, candidates[c].depth + ladder[index]});
    }
    return finish(std::move(spheres), ladder[index]);
  };
  auto meets = [&](const Fit& fit) {
    return fit.model.quality.protrusion_p95_m <= options.bound->p95_m &&
           fit.model.quality.protrusion_max_m <= options.bound->max_m;
  };
  // The tightest fit within `budget`: the smallest allowance on the ladder whose cover fits it
  // (one sphere around the whole mesh always does); `refined`: with the finer inputs.
  auto tightest = [&](int budget, bool refined) {
    // Feasibility is not strictly monotone (greedy covers): plain bisection is the fit's
    // long-standing answer (bar_lab's models); the refined tiers gallop up from the smallest
    // allowance, where their answers lie and their covers cost least.
    auto feasible = [&](std::size_t i) { return cover(ladder[i], budget, refined).has_value(); };
    const std::size_t lo = refined ? firstTrue(0, ladder.size(), feasible)
                                   : bisectFirstTrue(0, ladder.size(), feasible);
    std::optional<Fit> fit = lo < ladder.size() ? fitAt(lo, budget, refined) : std::nullopt;
    if (!fit) {
      const Eigen::AlignedBox3d box = bounds(mesh);
      fit = finish({{box.center(), 0.5 * diagonal}}, diagonal);
    }
    return std::move(*fit);
  };

  // With a bound: the tightest fit within preferred_spheres, then (with the finer inputs) within
  // twice, four times ... as many, up to max_spheres, until one meets it (the count grows with
  // the part's size).
  int budget = options.bound ? std::min(options.preferred_spheres, options.max_spheres)
                             : options.max_spheres;
  Fit best = tightest(budget, false);
  while (options.bound && !meets(best) && budget < options.max_spheres) {
    budget = std::min(2 * budget, options.max_spheres);
    best = tightest(budget, true);
  }
  if (options.bound && !meets(best)) best.model.quality.within_bound = false;
  if (protrusion_samples != nullptr) {
    protrusion_samples->insert(protrusion_samples->end(), best.protrusion.begin(),
                               best.protrusion.end());
  }
  return std::move(best.model);
}

SphereQuality evaluateSpheres(const TriangleMesh& mesh, const std::vector<Sphere>& spheres,
                              double spacing, std::vector<double>* protrusion_samples) {
  SphereQuality quality;
  quality.count = static_cast<int>(spheres.size());
  auto inside_union = [&](const Eigen::Vector3d& p, std::size_t skip) {
    for (std::size_t s = 0; s < spheres.size(); ++s) {
      if (s == skip) continue;
      if ((p - spheres[s].center).squaredNorm() < spheres[s].radius * spheres[s].radius) {
        return true;
      }
    }
    return false;
  };
  const std::vector<Eigen::Vector3d> samples = sampleSurface(mesh, spacing);
  std::size_t covered = 0;
  for (const Eigen::Vector3d& p : samples) {
    covered += inside_union(p, spheres.size()) ? 1 : 0;
  }
  quality.coverage =
      samples.empty() ? 0.0 : static_cast<double>(covered) / static_cast<double>(samples.size());

  const TriangleTree tree(mesh);
  std::vector<double> protrusion;
  const double probe_spacing = std::max(spacing * 2.0, 0.005);
  for (std::size_t s = 0; s < spheres.size(); ++s) {
    const double area = 4.0 * std::numbers::pi * spheres[s].radius * spheres[s].radius;
    const int count = std::clamp(static_cast<int>(area / (probe_spacing * probe_spacing)), 64, 600);
    for (const Eigen::Vector3d& p : fibonacciSphere(spheres[s], count)) {
      if (inside_union(p, s)) continue;  // not on the union's boundary
      const bool inside_mesh = tree.windingNumber(p) >= 0.5;
      protrusion.push_back(inside_mesh ? 0.0
                                       : tree.distance(p, std::numeric_limits<double>::max()));
    }
  }
  if (protrusion_samples != nullptr) {
    protrusion_samples->insert(protrusion_samples->end(), protrusion.begin(), protrusion.end());
  }
  if (!protrusion.empty()) {
    std::sort(protrusion.begin(), protrusion.end());
    double sum = 0.0;
    for (double v : protrusion) sum += v;
    quality.protrusion_mean_m = sum / static_cast<double>(protrusion.size());
    quality.protrusion_p95_m = protrusion[std::min(
        protrusion.size() - 1,
        static_cast<std::size_t>(0.95 * static_cast<double>(protrusion.size())))];
    quality.protrusion_max_m = protrusion.back();
  }
  return quality;
}

}  // namespace cast::geometry
