#pragma once
// Importing untrusted mesh files (STL ascii/binary, OBJ, PLY, glTF, GLB) through assimp,
// restricted for safety (RELIABILITY.md): only these five importers are registered, the format
// comes from the caller (never guessed), the input is read from memory, and the IO system
// refuses to open any second file (OBJ `mtllib`, glTF external `uri`). The size is capped
// before parsing and the result is checked by validateMesh (finite, indices, degenerate faces,
// triangle cap). Unit scale is applied after import.

#include "cast/geometry/triangle_mesh.hpp"

#include <cstddef>
#include <filesystem>
#include <optional>
#include <span>
#include <string_view>

namespace cast::geometry {

enum class MeshFormat { kStl, kObj, kPly, kGltf, kGlb };

/// "stl", "obj", "ply", "gltf", "glb" (lower case) -> format; anything else -> nullopt.
std::optional<MeshFormat> meshFormatFromName(std::string_view name);
std::string_view meshFormatName(MeshFormat format);

struct ImportOptions {
  double scale = 1.0;  ///< applied to every coordinate (mm -> m: 0.001)
  MeshLimits limits;
  std::size_t max_bytes = 256u << 20;  ///< input size cap, checked before parsing
};

struct ImportedMesh {
  TriangleMesh mesh;
  MeshCleanup cleanup;
};

/// Imports one mesh file's bytes. All meshes of a multi-mesh file are merged (node transforms
/// applied). @throws MeshError naming `object`.
ImportedMesh importMesh(std::span<const std::byte> bytes, MeshFormat format,
                        std::string_view object, const ImportOptions& options = {});

/// Reads a file (format from its extension) and imports it as above.
/// @throws MeshError (kUnknownFormat for another extension, kParseFailed when unreadable).
ImportedMesh importMeshFile(const std::filesystem::path& file, std::string_view object,
                            const ImportOptions& options = {});

}  // namespace cast::geometry
