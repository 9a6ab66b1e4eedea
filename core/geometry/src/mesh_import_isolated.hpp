#pragma once
// Private to cast_geometry: importMesh's path when options.isolation.helper is set.

#include "cast/geometry/mesh_import.hpp"

#include <span>
#include <string>

namespace cast::geometry::internal {

/// Runs the import in options.isolation.helper (see ImportIsolation). The size and scale are
/// checked by the caller first. @throws MeshError as importMesh documents.
ImportedMesh importIsolated(std::span<const std::byte> bytes, MeshFormat format,
                            const std::string& object, const ImportOptions& options);

}  // namespace cast::geometry::internal
