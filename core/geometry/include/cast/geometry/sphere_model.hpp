#pragma once
// Conservative sphere models of meshes (robot links, tools, carried timber): a small set of
// spheres, in the mesh's own frame, whose union contains every dense surface sample of the mesh.
// The planner's collision costs see only these spheres (GPMP2's sphere-based body model); exact
// clearances are certified on the meshes.
//
// Fitting (deterministic):
//  1. Candidate centres are the interior nodes of the mesh's own distance field, each with its
//     depth D (distance to the surface).
//  2. For a protrusion allowance delta, candidate c may take radius D(c) + delta; a greedy set
//     cover over coarse surface samples (at most 4 cm apart) picks candidates until every sample
//     is covered. Deltas come from a fixed ladder, at least target_protrusion_m.
//  3. Every dense surface sample (spacing dense_spacing_m, or allowance / 8 when that is larger)
//     still outside the union enlarges the
//     sphere that needs the least growth to contain it, so coverage of the dense samples is 100%
//     by construction; then every radius grows by the samples' fill distance (1.25 x
//     dense_spacing_m, see sampleSurface) so that every point of the surface is covered.
//  Which delta: without a bound, the smallest whose cover fits max_spheres (the tightest fit the
//  budget allows). With a ProtrusionBound: that tightest fit within preferred_spheres when it
//  meets the bound (a small part stays as tight as a few spheres make it); otherwise the
//  tightest within twice, four times ... as many (up to max_spheres) that does, with samples and
//  candidate centres finer for small allowances (so the count grows with the part's size); when
//  none does, the tightest within max_spheres, and SphereQuality::within_bound says so.
//
// Quality: coverage = share of an independent surface sampling (1.37 x the dense spacing) inside
// the union;
// protrusion = how far the union's boundary lies outside the mesh (distance from sample points
// on the spheres' surfaces that are not inside another sphere, 0 for points inside the mesh),
// summarized by mean, 95th percentile and maximum.

#include "cast/geometry/triangle_mesh.hpp"

#include <Eigen/Core>

#include <optional>
#include <vector>

namespace cast::geometry {

struct Sphere {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 0.0;
};

/// How far a sphere model may stick out of its mesh (SphereQuality's protrusion figures).
struct ProtrusionBound {
  double p95_m = 0.05;
  double max_m = 0.10;
};

struct SphereFitOptions {
  int max_spheres = 24;               ///< budget (with a bound: the cap) for this mesh
  std::optional<ProtrusionBound> bound;  ///< fit the fewest spheres meeting it (see above)
  int preferred_spheres = 16;            ///< with a bound: tried first (see above)
  double target_protrusion_m = 0.02;  ///< no point fitting tighter than this
  double dense_spacing_m = 0.006;     ///< surface sampling that coverage is guaranteed on
  int coarse_samples = 1500;          ///< about this many samples drive the set cover
  int candidates = 800;               ///< about this many interior candidate centres
};

struct SphereQuality {
  int count = 0;
  double coverage = 0.0;  ///< fraction in [0, 1] of fine surface samples covered
  double protrusion_mean_m = 0.0;
  double protrusion_p95_m = 0.0;
  double protrusion_max_m = 0.0;
  double allowance_m = 0.0;  ///< the protrusion allowance delta the fit settled on
  bool within_bound = true;  ///< false: a bound was asked for and the budget could not meet it
};

struct SphereModel {
  std::vector<Sphere> spheres;
  SphereQuality quality;
};

/// Deterministic surface samples with fill distance at most 1.25 x `spacing` (every surface point
/// lies that close to a sample): vertices, edge samples spacing/2 apart and, on every triangle, a
/// grid whose cells have diagonal `spacing`.
std::vector<Eigen::Vector3d> sampleSurface(const TriangleMesh& mesh, double spacing);

/// Fits a conservative sphere set; the quality's protrusion samples go to `protrusion_samples`
/// when given. @pre mesh passed validateMesh.
/// @throws std::invalid_argument for non-positive budgets or spacings.
SphereModel fitSpheres(const TriangleMesh& mesh, const SphereFitOptions& options = {},
                       std::vector<double>* protrusion_samples = nullptr);

/// Measures coverage (at `spacing`) and protrusion of `spheres` against `mesh`; the individual
/// protrusion samples go to `protrusion_samples` when given (to pool them over many meshes).
SphereQuality evaluateSpheres(const TriangleMesh& mesh, const std::vector<Sphere>& spheres,
                              double spacing, std::vector<double>* protrusion_samples = nullptr);

}  // namespace cast::geometry
