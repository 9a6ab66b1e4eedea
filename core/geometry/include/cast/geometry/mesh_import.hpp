#pragma once
// Importing untrusted mesh files (STL ascii/binary, OBJ, PLY, glTF, GLB, COLLADA) through assimp,
// restricted for safety (RELIABILITY.md): only the importers of these formats exist — and per
// call only those of the requested format (assimp would otherwise fall back to sniffing the
// content with every registered importer when the format's importers decline) — the format
// comes from the caller (never guessed), the input is read from memory, and the IO system
// refuses to open any second file (OBJ `mtllib`, glTF external `uri`). The size is capped
// before parsing and the result is checked by validateMesh (finite, indices, degenerate faces,
// triangle cap). Unit scale is applied after import.
//
// How the restriction works (mesh_import.cpp): assimp sees the bytes as one file with a
// per-call random name ending in the format's extension (the format hint: assimp picks the
// importer by extension only, so content is never sniffed into another format). The IO system
// serves the bytes under exactly that name; every other Open/Exists is refused and recorded,
// and directory or delete requests are refused, so nothing on disk is read, created or changed.
// If anything was refused the import fails with kExternalReference, even when assimp itself
// tolerated the missing file (it does for an OBJ `mtllib`). A glTF image with an external
// `uri` is never opened by assimp; it is caught from the material's texture path. `data:` URIs
// and GLB chunks are embedded and fine.
//
// Checks before assimp parses (assimp trusts declared counts): binary STL must be exactly
// 84 + 50 n bytes and n within the triangle cap; each PLY header element count must fit in the
// bytes that follow the header (a 200-byte PLY declaring 2e9 vertices made assimp 5.2.5
// allocate > 12 GB) and face / vertex counts within the cap. After parsing, before any
// post-processing, every coordinate must be finite and every index in range (assimp's
// JoinIdenticalVertices merges NaN vertices with real ones and scrambles out-of-range indices,
// hiding both). Only Triangulate and JoinIdenticalVertices post-processing is applied; point
// and line primitives are dropped and counted.
//
// Thread safety: each call uses its own assimp::Importer; concurrent calls are fine.

#include "cast/common/termination.hpp"
#include "cast/geometry/triangle_mesh.hpp"

#include <atomic>
#include <cstddef>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace cast::geometry {

enum class MeshFormat { kStl, kObj, kPly, kGltf, kGlb, kDae };

/// "stl", "obj", "ply", "gltf", "glb", "dae" (COLLADA; lower case) -> format; anything else ->
/// nullopt.
std::optional<MeshFormat> meshFormatFromName(std::string_view name);
std::string_view meshFormatName(MeshFormat format);

/// Importing in a child process, the server's way: assimp's crashes, its aborting assertions and
/// runaway allocations or loops then end the child (and the import, with a MeshError), never the
/// caller. The child is `helper` (the cast-mesh-import executable), which sets its own memory and
/// CPU limits, reads the bytes on stdin and writes the mesh or the MeshError on stdout; the
/// caller re-validates what comes back.
struct ImportIsolation {
  std::filesystem::path helper;  ///< empty: import in this process
  std::size_t memory_mb = 2048;  ///< the child's address space
  /// The import's stop condition, checked every 50 ms: at the deadline (MeshError kTooLarge) or
  /// once a cancel flag is set (a server stop; kParseFailed) the child is killed and the import
  /// fails. The child's CPU limit is the time left at its start, rounded up (at least 1 s;
  /// kCpuLimitWithoutDeadline_s without a deadline). Its iteration cap is not used.
  Termination termination;
  static constexpr double kCpuLimitWithoutDeadline_s = 30.0;
};

struct ImportOptions {
  double scale = 1.0;  ///< applied to every coordinate (mm -> m: 0.001)
  MeshLimits limits;
  std::size_t max_bytes = 256u << 20;  ///< input size cap, checked before parsing
  ImportIsolation isolation;
};

struct ImportedMesh {
  TriangleMesh mesh;
  MeshCleanup cleanup;
  std::size_t non_triangles_dropped = 0;  ///< point and line primitives (no area) ignored
};

/// What the importer asked the IO system for during one import (filled even when the import
/// throws): for logs and for tests that prove no other file was touched.
struct ImportAudit {
  std::string served_name;           ///< the one name the input bytes were served under
  std::size_t served_opens = 0;      ///< how often assimp opened it
  std::vector<std::string> refused;  ///< every other path asked for (Open, Exists, directory
                                     ///< and delete requests, external texture paths), in
                                     ///< order, without repeats, at most 32
  std::size_t refused_requests = 0;  ///< how many requests were refused in all
};

/// Imports one mesh file's bytes. All meshes of a multi-mesh file are merged (node transforms
/// applied; a mirroring transform flips the winding back to counter-clockwise).
/// @throws MeshError naming `object`: kTooLarge (more than max_bytes, or declared counts over
///   the triangle cap), kParseFailed (assimp's error text, a truncated binary STL, a PLY header
///   declaring more elements than its bytes hold, `scale` not finite and positive ...),
///   kExternalReference (names the first refused path), kNonFinite, kIndexOutOfRange (also when
///   assimp's OBJ reader reports an index out of range), kEmpty; isolated, also kParseFailed when
///   the child crashed or could not run, kTooLarge when it ran out of its memory or time, and
///   kParseFailed "cancelled" on a cancel.
ImportedMesh importMesh(std::span<const std::byte> bytes, MeshFormat format,
                        std::string_view object, const ImportOptions& options = {});

/// The child's side of an isolated import (the cast-mesh-import executable's main): argv is
/// FORMAT OBJECT MAX_BYTES MAX_TRIANGLES MEMORY_MB CPU_S; the bytes come on stdin; the answer goes
/// to stdout. Returns the exit status.
int runMeshImportChild(int argc, char** argv);

/// As above, reporting the IO requests in `audit` (in this process only: an isolated import
/// leaves it empty).
ImportedMesh importMesh(std::span<const std::byte> bytes, MeshFormat format,
                        std::string_view object, const ImportOptions& options, ImportAudit& audit);

/// Reads a file (format from its extension, case-insensitive) and imports it as above: the
/// file's folder is not visible to assimp, so a file it refers to is refused even if it exists.
/// @throws MeshError (kUnknownFormat for another extension, kParseFailed when unreadable or not
///   a regular file, kTooLarge when bigger than max_bytes — checked before reading).
ImportedMesh importMeshFile(const std::filesystem::path& file, std::string_view object,
                            const ImportOptions& options = {});

/// As above, reporting the IO requests in `audit`.
ImportedMesh importMeshFile(const std::filesystem::path& file, std::string_view object,
                            const ImportOptions& options, ImportAudit& audit);

}  // namespace cast::geometry
