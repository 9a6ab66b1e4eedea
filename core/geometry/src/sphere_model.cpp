#include "cast/geometry/sphere_model.hpp"

#include "cast/geometry/distance_field.hpp"
#include "cast/geometry/triangle_tree.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <set>
#include <stdexcept>
#include <utility>

namespace cast::geometry {
namespace {

// Every surface point lies within this factor times the spacing of a sample (sampleSurface):
// a point p of a triangle lies in a grid cell of diagonal <= spacing; if a corner of that cell
// is in the triangle it is a sample within `spacing`; otherwise the triangle's boundary crosses
// the cell within `spacing` of p, and edge samples are spacing/2 apart, so one lies within
// spacing/4 of the crossing.
constexpr double kFillDistanceFactor = 1.25;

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

// Interior nodes of the mesh's own distance field, refined until there are enough of them.
std::vector<Candidate> interiorCandidates(const TriangleMesh& mesh, int wanted) {
  const Eigen::AlignedBox3d box = bounds(mesh);
  const double diagonal = box.diagonal().norm();
  const double volume = std::max(meshVolume(mesh), 1e-12);
  double cell = std::clamp(std::cbrt(volume / std::max(wanted, 1)), 0.004, 0.1);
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

// Greedy set cover of `samples` by candidate spheres of radius depth + delta. Returns the chosen
// candidate indices, or nothing when a sample cannot be covered or the budget is exceeded.
std::optional<std::vector<int>> greedyCover(const std::vector<Candidate>& candidates,
                                            const std::vector<Eigen::Vector3d>& samples,
                                            double delta, int budget) {
  const std::size_t k_count = candidates.size();
  std::vector<std::vector<int>> covers(k_count);
  std::vector<std::vector<int>> covered_by(samples.size());
  for (std::size_t c = 0; c < k_count; ++c) {
    const double r = candidates[c].depth + delta;
    const double r2 = r * r;
    for (std::size_t s = 0; s < samples.size(); ++s) {
      if ((samples[s] - candidates[c].center).squaredNorm() <= r2) {
        covers[c].push_back(static_cast<int>(s));
        covered_by[s].push_back(static_cast<int>(c));
      }
    }
  }
  for (const auto& by : covered_by) {
    if (by.empty()) return std::nullopt;
  }
  std::vector<int> gain(k_count);
  for (std::size_t c = 0; c < k_count; ++c) gain[c] = static_cast<int>(covers[c].size());
  std::vector<bool> covered(samples.size(), false);
  std::size_t remaining = samples.size();
  std::vector<int> chosen;
  while (remaining > 0) {
    if (static_cast<int>(chosen.size()) >= budget) return std::nullopt;
    const int best = static_cast<int>(std::max_element(gain.begin(), gain.end()) - gain.begin());
    chosen.push_back(best);
    for (int s : covers[best]) {
      if (covered[s]) continue;
      covered[s] = true;
      --remaining;
      for (int c : covered_by[s]) --gain[c];
    }
  }
  return chosen;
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
  const double area = surfaceArea(mesh);
  const double coarse_spacing =
      std::max(options.dense_spacing_m, std::sqrt(area / options.coarse_samples));
  const std::vector<Eigen::Vector3d> coarse = sampleSurface(mesh, coarse_spacing);
  std::vector<Candidate> candidates = interiorCandidates(mesh, options.candidates);
  {
    // The bounds' centre is often the best single centre (spheres, cubes); grid nodes miss it.
    const TriangleTree tree(mesh);
    const Eigen::Vector3d center = bounds(mesh).center();
    if (tree.windingNumber(center) >= 0.5) {
      candidates.push_back({center, tree.distance(center, std::numeric_limits<double>::max())});
    }
  }
  if (candidates.empty()) {  // no interior (open or paper-thin): spheres on the surface
    for (const Eigen::Vector3d& p : coarse) candidates.push_back({p, 0.0});
  }

  // The smallest allowance on the ladder whose cover fits the budget (one sphere around the
  // whole mesh always does).
  const double diagonal = bounds(mesh).diagonal().norm();
  std::vector<double> ladder;
  for (double delta :
       {0.005, 0.01, 0.015, 0.02, 0.025, 0.03, 0.035, 0.04, 0.045, 0.05, 0.055, 0.06, 0.07, 0.08,
        0.09,  0.1,  0.125, 0.15, 0.2,   0.25, 0.3,   0.4,  0.5,   0.75, 1.0,   1.5,  2.0,  3.0}) {
    if (delta >= options.target_protrusion_m - 1e-12 && delta < diagonal) ladder.push_back(delta);
  }
  std::vector<Sphere> spheres;
  double allowance = diagonal;
  std::size_t lo = 0;
  std::size_t hi = ladder.size();  // ladder[hi] (or the whole-mesh sphere) is feasible
  std::optional<std::vector<int>> best;
  while (lo < hi) {
    const std::size_t mid = (lo + hi) / 2;
    auto cover = greedyCover(candidates, coarse, ladder[mid], options.max_spheres);
    if (cover) {
      best = std::move(cover);
      allowance = ladder[mid];
      hi = mid;
    } else {
      lo = mid + 1;
    }
  }
  if (best) {
    for (int c : *best) spheres.push_back({candidates[c].center, candidates[c].depth + allowance});
  } else {
    const Eigen::AlignedBox3d box = bounds(mesh);
    spheres.push_back({box.center(), 0.5 * diagonal});
  }

  // Grow spheres until every dense sample is inside, then by the fill distance. A coarse fit
  // (large allowance) needs no finer sampling than a fraction of its allowance.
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

  SphereModel model;
  model.spheres = std::move(spheres);
  model.quality = evaluateSpheres(mesh, model.spheres, 1.37 * dense, protrusion_samples);
  model.quality.allowance_m = allowance;
  return model;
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
