// Isolated mesh import (ImportIsolation): the real cast-mesh-import child gives the same meshes and
// the same typed errors as an import in this process, and a file that exhausts the child's memory
// or time, or a cancel, ends the child with a typed error while this process carries on.

#include "cast/geometry/mesh_import.hpp"
#include "support/mesh_fixtures.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <string>
#include <thread>

namespace cast::geometry {
namespace {

using Kind = MeshError::Kind;
using testing::binaryStl;
using testing::bytesOf;
using testing::Triangle;

ImportOptions isolated() {
  ImportOptions options;
  options.isolation.helper = CAST_MESH_IMPORT;
  return options;
}

// n triangles in rows of 500, each of its own three vertices (as STL stores them).
std::vector<Triangle> strip(int n) {
  std::vector<Triangle> triangles;
  for (int i = 0; i < n; ++i) {
    const float x = static_cast<float>(i % 500);
    const float y = static_cast<float>(i / 500);
    triangles.push_back({Eigen::Vector3f(x, y, 0), Eigen::Vector3f(x + 1, y, 0),
                         Eigen::Vector3f(x, y + 1, 0)});
  }
  return triangles;
}

MeshError errorOf(std::span<const std::byte> bytes, MeshFormat format,
                  const ImportOptions& options) {
  try {
    importMesh(bytes, format, "part", options);
  } catch (const MeshError& e) {
    return e;
  }
  ADD_FAILURE() << "the import succeeded";
  return MeshError(Kind::kInvalidStructure, "part", "no error");
}

TEST(MeshImportIsolated, GivesTheSameMeshAsInProcess) {
  const std::vector<std::byte> stl = binaryStl(strip(50));
  ImportOptions in_process;
  in_process.scale = 0.001;
  ImportOptions child = isolated();
  child.scale = 0.001;
  const ImportedMesh here = importMesh(stl, MeshFormat::kStl, "part", in_process);
  const ImportedMesh there = importMesh(stl, MeshFormat::kStl, "part", child);
  EXPECT_EQ(there.mesh.vertices, here.mesh.vertices);
  EXPECT_EQ(there.mesh.triangles, here.mesh.triangles);
  EXPECT_EQ(there.cleanup.degenerate_dropped, here.cleanup.degenerate_dropped);

  const std::string obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\nl 1 3\n";
  const ImportedMesh quad = importMesh(bytesOf(obj), MeshFormat::kObj, "part", isolated());
  EXPECT_EQ(quad.mesh.triangleCount(), 2u);
  EXPECT_EQ(quad.non_triangles_dropped, 1u);
}

TEST(MeshImportIsolated, TypedErrorsComeBackWithTheirKindAndText) {
  const std::string mtllib = "mtllib /etc/passwd\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  const MeshError here = errorOf(bytesOf(mtllib), MeshFormat::kObj, ImportOptions{});
  const MeshError there = errorOf(bytesOf(mtllib), MeshFormat::kObj, isolated());
  EXPECT_EQ(there.kind(), Kind::kExternalReference);
  EXPECT_STREQ(there.what(), here.what());
  EXPECT_EQ(there.object(), "part");
  const std::vector<std::byte> empty = bytesOf("solid x\nendsolid x\n");
  EXPECT_EQ(errorOf(empty, MeshFormat::kStl, isolated()).kind(),
            errorOf(empty, MeshFormat::kStl, ImportOptions{}).kind());
}

TEST(MeshImportIsolated, RunningOutOfMemoryEndsTheChildNotThisProcess) {
  // 100000 triangles need more than a child's 64 MB of address space (its code and libraries
  // included): a typed error, and this process is untouched and imports the same file itself.
  const std::vector<std::byte> stl = binaryStl(strip(100000));
  ImportOptions options = isolated();
  options.isolation.memory_mb = 64;
  const MeshError e = errorOf(stl, MeshFormat::kStl, options);
  const std::string what = e.what();
  // assimp reports the failed allocation (or we do, or the child dies of it).
  EXPECT_TRUE(what.find("bad_alloc") != what.npos || what.find("memory limit") != what.npos ||
              what.find("isolated importer crashed") != what.npos)
      << what;
  EXPECT_EQ(importMesh(stl, MeshFormat::kStl, "part").mesh.triangleCount(), 100000u);
}

TEST(MeshImportIsolated, TheTimeLimitAndACancelKillTheChild) {
  const std::vector<std::byte> stl = binaryStl(strip(200000));
  ImportOptions options = isolated();
  options.isolation.termination = Termination::after(1e-3);  // less than starting a process takes
  const MeshError late = errorOf(stl, MeshFormat::kStl, options);
  EXPECT_EQ(late.kind(), Kind::kTooLarge) << late.what();
  EXPECT_NE(std::string(late.what()).find("took longer than the limit"), std::string::npos)
      << late.what();

  const std::atomic<bool> cancel = true;
  options = isolated();
  options.isolation.termination = Termination::onCancel(cancel);
  const MeshError cancelled = errorOf(stl, MeshFormat::kStl, options);
  EXPECT_NE(std::string(cancelled.what()).find("import cancelled"), std::string::npos)
      << cancelled.what();
}

TEST(MeshImportIsolated, AHelperThatCannotRunIsATypedError) {
  ImportOptions options;
  options.isolation.helper = "/nonexistent/cast-mesh-import";
  const MeshError e = errorOf(binaryStl(strip(2)), MeshFormat::kStl, options);
  EXPECT_EQ(e.kind(), Kind::kParseFailed);
  EXPECT_NE(std::string(e.what()).find("cannot run"), std::string::npos) << e.what();
}

}  // namespace
}  // namespace cast::geometry
