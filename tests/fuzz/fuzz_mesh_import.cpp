// libFuzzer target: one mesh file format through importMesh (CAST_FUZZ_FORMAT, set per target by
// CMake). Typed MeshErrors are the expected answer to bad bytes; anything else (a crash, a
// sanitizer report, another exception, a mesh that fails validation) is a finding.

#include "cast/geometry/mesh_import.hpp"
#include "cast/geometry/triangle_mesh.hpp"

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cast::geometry;
  ImportOptions options;
  options.max_bytes = 1u << 20;
  options.limits.max_triangles = 100'000;
  try {
    ImportedMesh imported = importMesh(std::as_bytes(std::span(data, size)),
                                       MeshFormat::CAST_FUZZ_FORMAT, "fuzz", options);
    // What comes back must be what the validator accepts, unchanged.
    const std::size_t triangles = imported.mesh.triangleCount();
    validateMesh(imported.mesh, "fuzz", options.limits);
    if (imported.mesh.triangleCount() != triangles) std::abort();
  } catch (const MeshError&) {
  }
  return 0;
}
