#include "cast/robot/robot_spheres.hpp"

#include "cast/geometry/distance_field.hpp"
#include "cast/geometry/mesh_import.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <numeric>
#include <thread>
#include <utility>

namespace cast::robot {

RobotSpheres::RobotSpheres(std::vector<LinkSphere> spheres, std::vector<LinkSphereReport> links,
                           SphereModelReport total, SphereModelReport obstacle_facing)
    : spheres_(std::move(spheres)),
      links_(std::move(links)),
      total_(total),
      obstacle_facing_(obstacle_facing) {}

RobotSpheres RobotSpheres::withAttached(int link,
                                        const std::vector<geometry::Sphere>& object_spheres,
                                        const Eigen::Isometry3d& X_LO) const {
  RobotSpheres out = *this;
  auto position = std::upper_bound(out.spheres_.begin(), out.spheres_.end(), link,
                                   [](int l, const LinkSphere& s) { return l < s.link; });
  std::vector<LinkSphere> added;
  for (const geometry::Sphere& s : object_spheres) {
    added.push_back({link, {X_LO * s.center, s.radius}});
  }
  out.spheres_.insert(position, added.begin(), added.end());
  out.total_.count += static_cast<int>(added.size());
  return out;
}

namespace {

geometry::TriangleMesh mergedMesh(const std::vector<CollisionMesh>& shapes) {
  geometry::TriangleMesh merged;
  for (const CollisionMesh& collision : shapes) {
    using Shape = CollisionMesh::Shape;
    const Eigen::Vector3d& size = collision.size;
    geometry::TriangleMesh mesh =
        collision.shape == Shape::kBox        ? geometry::boxMesh(size)
        : collision.shape == Shape::kCylinder ? geometry::cylinderMesh(size.x(), size.y())
        : collision.shape == Shape::kSphere
            ? geometry::sphereMesh(size.x())
            : geometry::importMeshFile(collision.file, collision.file.filename().string()).mesh;
    const int offset = static_cast<int>(merged.vertices.size());
    for (const Eigen::Vector3d& v : mesh.vertices) {
      merged.vertices.push_back(collision.X_LG * collision.scale.cwiseProduct(v));
    }
    for (const auto& t : mesh.triangles) {
      merged.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
    }
  }
  return merged;
}

}  // namespace

geometry::TriangleMesh linkCollisionMesh(const RobotModel& model, int link) {
  return mergedMesh(model.links()[link].collision_meshes);
}

geometry::TriangleMesh linkVisualMesh(const RobotModel& model, int link) {
  const Link& l = model.links()[link];
  return mergedMesh(l.visual_meshes.empty() ? l.collision_meshes : l.visual_meshes);
}

namespace {

struct LinkFit {
  int link = -1;
  std::string name;
  int budget = 0;
  bool budgeted = false;  // the URDF's <cast> block gave the budget
  geometry::TriangleMesh mesh;
  geometry::SphereModel model;
  std::vector<double> protrusion;
};

void fitLinks(std::vector<LinkFit*>& fits, const SphereOptions& options) {
  std::atomic<std::size_t> next{0};
  std::mutex failure_mutex;  // also serializes the progress calls
  std::exception_ptr failure;
  int fitted = 0;
  auto worker = [&] {
    try {
      for (std::size_t i = next++; i < fits.size(); i = next++) {
        LinkFit& fit = *fits[i];
        geometry::SphereFitOptions fit_options;
        fit_options.max_spheres = fit.budget;
        fit_options.bound = options.bound;
        // A <cast> budget is the link's whole say: the tightest fit within it.
        fit_options.preferred_spheres = fit.budgeted ? fit.budget : options.preferred_link_spheres;
        fit_options.target_protrusion_m = options.target_protrusion_m;
        fit_options.dense_spacing_m = options.dense_spacing_m;
        fit.protrusion.clear();
        try {
          fit.model = geometry::fitSpheres(fit.mesh, fit_options, &fit.protrusion);
        } catch (const geometry::FieldError& e) {
          // The fit samples the link's inside on a grid: a link too large for it is its mesh's
          // fault, said with the link's name.
          Eigen::AlignedBox3d bounds(fit.mesh.vertices.front());
          for (const Eigen::Vector3d& v : fit.mesh.vertices) bounds.extend(v);
          throw geometry::MeshError(
              geometry::MeshError::Kind::kTooLarge, fit.name,
              "the link's collision geometry, " + std::to_string(bounds.diagonal().norm()) +
                  " m across, cannot be fitted with spheres (" + e.what() + ")");
        }
        if (options.progress) {
          const std::lock_guard lock(failure_mutex);
          options.progress(++fitted, static_cast<int>(fits.size()));
        }
      }
    } catch (...) {  // rethrown on the calling thread, whatever the thread count
      const std::lock_guard lock(failure_mutex);
      if (!failure) failure = std::current_exception();
      next = fits.size();
    }
  };
  const int threads = options.threads > 0
                          ? options.threads
                          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& thread : pool) thread.join();
  if (failure) std::rethrow_exception(failure);
}

template <typename Select>
SphereModelReport summarize(const std::vector<LinkFit>& fits, Select select) {
  SphereModelReport report;
  std::vector<double> protrusion;
  for (const LinkFit& fit : fits) {
    if (!select(fit)) continue;
    report.count += fit.model.quality.count;
    report.min_coverage = std::min(report.min_coverage, fit.model.quality.coverage);
    report.links_outside_bound += fit.model.quality.within_bound ? 0 : 1;
    protrusion.insert(protrusion.end(), fit.protrusion.begin(), fit.protrusion.end());
  }
  if (!protrusion.empty()) {
    std::sort(protrusion.begin(), protrusion.end());
    report.protrusion_mean_m = std::accumulate(protrusion.begin(), protrusion.end(), 0.0) /
                               static_cast<double>(protrusion.size());
    report.protrusion_p95_m =
        protrusion[static_cast<std::size_t>(0.95 * static_cast<double>(protrusion.size() - 1))];
    report.protrusion_max_m = protrusion.back();
  }
  return report;
}

}  // namespace

RobotSpheres fitRobotSpheres(const RobotModel& model, const SphereOptions& options) {
  std::vector<LinkFit> fits;
  for (int link = 0; link < static_cast<int>(model.links().size()); ++link) {
    const Link& l = model.links()[link];
    if (l.collision_meshes.empty() || model.supportingJoints(link).empty()) continue;
    LinkFit fit;
    fit.link = link;
    fit.name = model.links()[link].name;
    fit.budgeted = l.sphere_budget > 0;
    fit.budget = fit.budgeted ? l.sphere_budget : options.max_link_spheres;
    fit.mesh = linkCollisionMesh(model, link);
    fits.push_back(std::move(fit));
  }
  std::vector<LinkFit*> all;
  for (LinkFit& fit : fits) all.push_back(&fit);
  fitLinks(all, options);

  std::vector<LinkSphere> spheres;
  std::vector<LinkSphereReport> reports;
  for (const LinkFit& fit : fits) {
    for (const geometry::Sphere& s : fit.model.spheres) spheres.push_back({fit.link, s});
    reports.push_back({fit.link, fit.model.quality});
  }
  const SphereModelReport total = summarize(fits, [](const LinkFit&) { return true; });
  const SphereModelReport facing =
      summarize(fits, [&](const LinkFit& fit) { return model.links()[fit.link].meetsScene(); });
  return RobotSpheres(std::move(spheres), std::move(reports), total, facing);
}

}  // namespace cast::robot
