// The post-and-lintel geometry as the planner sees it: the committed mesh files import through
// the restricted importer, and sphere models cover the timber members.

#include "cast/geometry/mesh_import.hpp"
#include "cast/geometry/sphere_model.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

namespace cast::geometry {
namespace {

const std::filesystem::path kMeshes =
    std::filesystem::path(CAST_SOURCE_DIR) / "meshes" / "post_and_lintel";

TEST(ExampleGeometry, TimberMembersImportInBothFormatsAlike) {
  for (const char* member : {"base", "column_left", "column_right", "beam"}) {
    SCOPED_TRACE(member);
    const ImportedMesh obj = importMeshFile(kMeshes / (std::string(member) + ".obj"), member);
    const ImportedMesh stl = importMeshFile(kMeshes / (std::string(member) + ".stl"), member);
    EXPECT_EQ(obj.mesh.triangleCount(), stl.mesh.triangleCount());
    EXPECT_TRUE(bounds(obj.mesh).min().isApprox(bounds(stl.mesh).min(), 1e-6));
    EXPECT_TRUE(bounds(obj.mesh).max().isApprox(bounds(stl.mesh).max(), 1e-6));
  }
}

TEST(ExampleGeometry, SphereModelsCoverTheTimberMembers) {
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (const char* member : {"base", "column_left", "column_right", "beam"}) {
    SCOPED_TRACE(member);
    const TriangleMesh mesh = importMeshFile(kMeshes / (std::string(member) + ".obj"), member).mesh;
    const SphereModel model = fitSpheres(mesh);
    EXPECT_DOUBLE_EQ(model.quality.coverage, 1.0);
    EXPECT_LE(model.quality.count, SphereFitOptions{}.max_spheres);
    EXPECT_LT(model.quality.protrusion_p95_m, 0.08);
    // Independent check: random points on random triangles.
    for (int n = 0; n < 5000; ++n) {
      const auto& t = mesh.triangles[static_cast<std::size_t>(n) % mesh.triangles.size()];
      double u = unit(rng), v = unit(rng);
      if (u + v > 1) {
        u = 1 - u;
        v = 1 - v;
      }
      const Eigen::Vector3d& a = mesh.vertices[t[0]];
      const Eigen::Vector3d p = a + u * (mesh.vertices[t[1]] - a) + v * (mesh.vertices[t[2]] - a);
      bool covered = false;
      for (const Sphere& s : model.spheres) covered = covered || (p - s.center).norm() <= s.radius;
      ASSERT_TRUE(covered) << p.transpose();
    }
  }
}

}  // namespace
}  // namespace cast::geometry
