#include "cast/geometry/mesh_import.hpp"

#include "mesh_import_isolated.hpp"

#include <assimp/BaseImporter.h>
#include <assimp/config.h>
#include <assimp/importerdesc.h>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/IOStream.hpp>
#include <assimp/IOSystem.hpp>
#include <assimp/Importer.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

namespace cast::geometry {
namespace {

using Kind = MeshError::Kind;

// assimp's aiImporterDesc::mName of the importers CAST allows (assimp 5.2.5 spelling), by
// format. Only the requested format's importers stay registered: when the importers claiming an
// extension all decline (two claim .gltf and .glb), assimp falls back to sniffing the content
// with every registered importer, and would read OBJ, PLY or STL bytes passed as "gltf".
std::vector<std::string_view> allowedImporters(MeshFormat format) {
  switch (format) {
    case MeshFormat::kStl: return {"Stereolithography (STL) Importer"};
    case MeshFormat::kObj: return {"Wavefront Object Importer"};
    case MeshFormat::kPly: return {"Stanford Polygon Library (PLY) Importer"};
    case MeshFormat::kGltf:
    case MeshFormat::kGlb: return {"glTF Importer", "glTF2 Importer"};
    case MeshFormat::kDae: return {"Collada Importer"};
  }
  return {};
}

// Distinct refused paths kept in ImportAudit::refused (all of them are counted).
constexpr std::size_t kMaxRecordedRefusals = 32;

// Guards the node walk against a malformed (cyclic) node graph.
constexpr std::size_t kMaxSceneNodes = 1'000'000;

bool containsIgnoringCase(std::string_view text, std::string_view word) {
  const auto lower = [](char c) {
    return static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  };
  const auto it = std::search(text.begin(), text.end(), word.begin(), word.end(),
                              [&](char a, char b) { return lower(a) == lower(b); });
  return it != text.end();
}

std::string asciiLower(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string asciiUpper(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

void replaceAll(std::string& text, std::string_view from, std::string_view to) {
  if (from.empty()) return;
  for (std::size_t pos = text.find(from); pos != std::string::npos;
       pos = text.find(from, pos + to.size())) {
    text.replace(pos, from.size(), to);
  }
}

// ---------------------------------------------------------------------------------------------
// The IO system: the input bytes under one name, nothing else.

class MemoryStream final : public Assimp::IOStream {
 public:
  explicit MemoryStream(std::span<const std::byte> bytes) : bytes_(bytes) {}

  size_t Read(void* buffer, size_t size, size_t count) override {
    if (size == 0 || count == 0) return 0;
    const size_t whole = std::min(count, (bytes_.size() - pos_) / size);
    if (whole > 0) std::memcpy(buffer, bytes_.data() + pos_, whole * size);
    pos_ += whole * size;
    return whole;
  }

  size_t Write(const void* /*buffer*/, size_t /*size*/, size_t /*count*/) override { return 0; }

  aiReturn Seek(size_t offset, aiOrigin origin) override {
    size_t base = 0;
    switch (origin) {
      case aiOrigin_SET: base = 0; break;
      case aiOrigin_CUR: base = pos_; break;
      case aiOrigin_END:  // offset counts back from the end, as in assimp's own memory stream
        if (offset > bytes_.size()) return AI_FAILURE;
        pos_ = bytes_.size() - offset;
        return AI_SUCCESS;
      default: return AI_FAILURE;
    }
    if (offset > bytes_.size() - base) return AI_FAILURE;
    pos_ = base + offset;
    return AI_SUCCESS;
  }

  size_t Tell() const override { return pos_; }
  size_t FileSize() const override { return bytes_.size(); }
  void Flush() override {}

 private:
  std::span<const std::byte> bytes_;
  size_t pos_ = 0;
};

// Serves the bytes under audit.served_name (read-only) and refuses — and records in `audit` —
// every other Open and Exists, and every directory change, creation or deletion (the base
// class would call mkdir/chdir/remove on the real filesystem).
class SingleBufferIoSystem final : public Assimp::IOSystem {
 public:
  SingleBufferIoSystem(std::span<const std::byte> bytes, ImportAudit& audit)
      : bytes_(bytes), audit_(&audit) {}

  bool Exists(const char* file) const override {
    if (isServed(file)) return true;
    refuse(file);
    return false;
  }

  char getOsSeparator() const override { return '/'; }

  Assimp::IOStream* Open(const char* file, const char* mode) override {
    if (isServed(file) && isReadMode(mode)) {
      ++audit_->served_opens;
      // Ownership passes to assimp, which deletes it directly or through Close().
      return std::make_unique<MemoryStream>(bytes_).release();
    }
    refuse(file);
    return nullptr;
  }

  void Close(Assimp::IOStream* stream) override {
    std::unique_ptr<Assimp::IOStream> release(stream);  // takes back what Open() handed out
  }

  bool CreateDirectory(const std::string& path) override { return refuse(path.c_str()); }
  bool ChangeDirectory(const std::string& path) override { return refuse(path.c_str()); }
  bool DeleteFile(const std::string& file) override { return refuse(file.c_str()); }

 private:
  bool isServed(const char* file) const { return file != nullptr && audit_->served_name == file; }

  static bool isReadMode(const char* mode) {
    return mode == nullptr || std::strpbrk(mode, "wa+") == nullptr;
  }

  bool refuse(const char* file) const {
    ++audit_->refused_requests;
    const std::string path = file == nullptr ? std::string("(null)") : std::string(file);
    auto& refused = audit_->refused;
    if (refused.size() < kMaxRecordedRefusals &&
        std::find(refused.begin(), refused.end(), path) == refused.end()) {
      refused.push_back(path);
    }
    return false;
  }

  std::span<const std::byte> bytes_;
  ImportAudit* audit_;  // outlives the importer that owns this IO system
};

// Removes every importer but those of `format`. UnregisterLoader does not delete, so the
// removed ones are deleted here. Fails closed if assimp refuses.
void restrictImporters(Assimp::Importer& importer, MeshFormat format, const std::string& object) {
  const std::vector<std::string_view> allowed_names = allowedImporters(format);
  std::vector<Assimp::BaseImporter*> others;
  for (size_t i = 0; i < importer.GetImporterCount(); ++i) {
    const aiImporterDesc* desc = importer.GetImporterInfo(i);
    const bool allowed =
        desc != nullptr && desc->mName != nullptr &&
        std::find(allowed_names.begin(), allowed_names.end(), desc->mName) != allowed_names.end();
    if (!allowed) others.push_back(importer.GetImporter(i));
  }
  for (Assimp::BaseImporter* other : others) {
    if (other == nullptr) continue;
    if (importer.UnregisterLoader(other) != AI_SUCCESS) {
      throw MeshError(Kind::kParseFailed, object, "could not restrict the mesh importers");
    }
    std::unique_ptr<Assimp::BaseImporter> removed(other);
  }
  if (importer.GetImporterCount() > allowed_names.size()) {
    throw MeshError(Kind::kParseFailed, object, "could not restrict the mesh importers");
  }
}

std::string servedName(MeshFormat format) {
  // Random so that the file cannot refer to itself by name: every reference is refused.
  std::random_device device;
  const std::uint64_t nonce = (std::uint64_t{device()} << 32) ^ std::uint64_t{device()};
  std::array<char, 17> hex{};
  std::snprintf(hex.data(), hex.size(), "%016llx", static_cast<unsigned long long>(nonce));
  return "cast-input-" + std::string(hex.data()) + "." + std::string(meshFormatName(format));
}

// ---------------------------------------------------------------------------------------------
// Checks before assimp parses: it trusts declared sizes.

std::string_view asText(std::span<const std::byte> bytes) {
  return {reinterpret_cast<const char*>(bytes.data()), bytes.size()};
}

bool looksLikeAsciiStl(std::string_view text) {
  const std::size_t start = text.find_first_not_of(" \t\r\n");
  if (start == std::string_view::npos) return false;
  if (!containsIgnoringCase(text.substr(start, 5), "solid")) return false;
  return text.find('\0') == std::string_view::npos;  // binary STLs are full of zero bytes
}

std::uint32_t littleEndian32(std::span<const std::byte> bytes, std::size_t at) {
  std::array<unsigned char, 4> b{};
  std::memcpy(b.data(), bytes.data() + at, b.size());
  return std::uint32_t{b[0]} | std::uint32_t{b[1]} << 8 | std::uint32_t{b[2]} << 16 |
         std::uint32_t{b[3]} << 24;
}

// A GLB's header and chunk lengths against the bytes themselves, before assimp allocates what
// they claim (a 22-byte file claiming a 4 GiB JSON chunk once took 4.5 GB).
void checkGlb(std::span<const std::byte> bytes, const std::string& object) {
  auto refuse = [&](const std::string& why) {
    throw MeshError(Kind::kParseFailed, object, "not a valid GLB file: " + why);
  };
  constexpr std::uint32_t kMagic = 0x46546C67;  // "glTF"
  if (bytes.size() < 12 || littleEndian32(bytes, 0) != kMagic) {
    refuse("no 'glTF' header (" + std::to_string(bytes.size()) + " bytes)");
  }
  const std::uint32_t version = littleEndian32(bytes, 4);
  const std::uint32_t length = littleEndian32(bytes, 8);
  if (length != bytes.size()) {
    refuse("the header claims " + std::to_string(length) + " bytes, the input has " +
           std::to_string(bytes.size()));
  }
  if (version == 1) {  // glTF 1 binary: one JSON content of contentLength after 20 bytes
    if (bytes.size() < 20 || 20 + std::uint64_t{littleEndian32(bytes, 12)} > bytes.size()) {
      refuse("its content length exceeds the input");
    }
    return;
  }
  for (std::size_t at = 12; at < bytes.size();) {  // glTF 2: chunks of (length, type, data)
    if (at + 8 > bytes.size()) refuse("a truncated chunk header at byte " + std::to_string(at));
    const std::uint64_t chunk = littleEndian32(bytes, at);
    if (at + 8 + chunk > bytes.size()) {
      refuse("a chunk at byte " + std::to_string(at) + " claims " + std::to_string(chunk) +
             " bytes, " + std::to_string(bytes.size() - at - 8) + " remain");
    }
    at += 8 + static_cast<std::size_t>(chunk);
  }
}

void checkStl(std::span<const std::byte> bytes, const std::string& object,
              const MeshLimits& limits) {
  constexpr std::size_t kHeader = 84;
  constexpr std::size_t kTriangle = 50;
  std::uint32_t declared = 0;
  if (bytes.size() >= kHeader) {
    std::array<unsigned char, 4> count{};
    std::memcpy(count.data(), bytes.data() + 80, count.size());
    declared = std::uint32_t{count[0]} | std::uint32_t{count[1]} << 8 |
               std::uint32_t{count[2]} << 16 | std::uint32_t{count[3]} << 24;
    if (kHeader + std::uint64_t{kTriangle} * declared == bytes.size()) {  // a binary STL
      if (declared == 0) {
        throw MeshError(Kind::kEmpty, object, "has no triangles (binary STL with 0 triangles)");
      }
      if (declared > limits.max_triangles) {
        throw MeshError(Kind::kTooLarge, object,
                        std::to_string(declared) + " triangles exceed the limit of " +
                            std::to_string(limits.max_triangles));
      }
      return;
    }
  }
  if (looksLikeAsciiStl(asText(bytes))) return;
  if (bytes.size() < kHeader) {
    throw MeshError(Kind::kParseFailed, object,
                    "neither an ASCII STL (starting with 'solid') nor a binary STL (" +
                        std::to_string(bytes.size()) + " bytes, less than the 84-byte header)");
  }
  const std::size_t room = (bytes.size() - kHeader) / kTriangle;
  const bool truncated = kHeader + std::uint64_t{kTriangle} * declared > bytes.size();
  throw MeshError(
      Kind::kParseFailed, object,
      std::string(truncated ? "truncated binary STL" : "binary STL") + ": header says " +
          std::to_string(declared) + " triangles, file has bytes for " + std::to_string(room) +
          (truncated
               ? std::string()
               : " (and " + std::to_string((bytes.size() - kHeader) % kTriangle) + " more bytes)"));
}

std::vector<std::string_view> words(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t pos = 0;
  while (true) {
    pos = line.find_first_not_of(" \t\r", pos);
    if (pos == std::string_view::npos) break;
    const std::size_t end = std::min(line.find_first_of(" \t\r", pos), line.size());
    out.push_back(line.substr(pos, end - pos));
    pos = end;
  }
  return out;
}

std::optional<std::size_t> plyTypeSize(std::string_view type) {
  static constexpr std::array<std::pair<std::string_view, std::size_t>, 16> kSizes = {{
      {"char", 1},
      {"uchar", 1},
      {"int8", 1},
      {"uint8", 1},
      {"short", 2},
      {"ushort", 2},
      {"int16", 2},
      {"uint16", 2},
      {"int", 4},
      {"uint", 4},
      {"int32", 4},
      {"uint32", 4},
      {"float", 4},
      {"float32", 4},
      {"double", 8},
      {"float64", 8},
  }};
  for (const auto& [name, size] : kSizes) {
    if (name == type) return size;
  }
  return std::nullopt;
}

// Bounds every element count of a PLY header by the bytes after the header (each value takes
// at least its binary size, or 2 characters in ASCII), and the face and vertex counts by the
// triangle cap. A header line this does not understand is rejected rather than left to assimp:
// an unchecked count is what makes assimp allocate without bound.
// An ASCII PLY body walked as its header describes it (found by scripts/fuzz: assimp 5.2.5 trusts
// a list's count, and a face line "0333333333 0 1" made it allocate 11 GB): printable bytes and
// whitespace only; each list count an integer no larger than the values that follow it.
template <typename Element, typename Fail>
void checkPlyAsciiBody(std::string_view body, const std::vector<Element>& elements,
                       const Fail& fail) {
  for (std::size_t i = 0; i < body.size(); ++i) {
    const auto c = static_cast<unsigned char>(body[i]);
    if ((c < 0x20 || c > 0x7e) && c != '\t' && c != '\n' && c != '\r') {
      fail("the ASCII body holds the byte " + std::to_string(c) + " at offset " +
           std::to_string(i));
    }
  }
  std::size_t at = 0;
  const auto next = [&]() -> std::string_view {
    while (at < body.size() && std::isspace(static_cast<unsigned char>(body[at]))) ++at;
    const std::size_t start = at;
    while (at < body.size() && !std::isspace(static_cast<unsigned char>(body[at]))) ++at;
    if (start == at) fail("the ASCII body ends before the elements its header declares");
    return body.substr(start, at - start);
  };
  for (const Element& element : elements) {
    for (std::uint64_t n = 0; n < element.count; ++n) {
      for (const bool list : element.lists) {
        const std::string_view token = next();
        if (!list) continue;
        std::uint64_t count = 0;
        const auto [end, error] =
            std::from_chars(token.data(), token.data() + token.size(), count);
        // Each value takes at least two bytes (a digit and a separator).
        if (error != std::errc() || end != token.data() + token.size() ||
            count > (body.size() - at) / 2 + 1) {
          fail("'" + element.name + "' " + std::to_string(n) + " has a list count '" +
               std::string(token.substr(0, 40)) + "' that the rest of the file cannot hold");
        }
        for (std::uint64_t k = 0; k < count; ++k) next();
      }
    }
  }
}

void checkPly(std::span<const std::byte> bytes, const std::string& object,
              const MeshLimits& limits) {
  const std::string_view text = asText(bytes);
  const auto fail = [&](const std::string& message) {
    throw MeshError(Kind::kParseFailed, object, "not a valid PLY file: " + message);
  };
  const std::size_t marker = text.find("\nend_header");
  if (text.substr(0, 3) != "ply" || marker == std::string_view::npos) {
    fail("expected a header from 'ply' to 'end_header'");
  }
  // 'end_header' alone on its line: assimp reads "end_headerX" as another header line, and so
  // the bytes after it differently from this check (found by scripts/fuzz: it crashed assimp).
  const std::string_view after = text.substr(marker + 11);
  if (after.rfind("\n", 0) != 0 && after.rfind("\r\n", 0) != 0) {
    fail("expected 'end_header' alone on its line");
  }
  const std::size_t header_end = std::min(text.find('\n', marker + 1), text.size() - 1) + 1;
  const std::size_t body = text.size() - header_end;

  struct Element {
    std::string name;
    std::uint64_t count = 0;
    std::size_t min_bytes = 0;
    std::vector<bool> lists;  // per property: a list (a count, then that many values)
  };
  std::vector<Element> elements;
  bool ascii = true;
  std::size_t line_number = 0;
  for (std::size_t line_start = 0; line_start <= marker;) {
    const std::size_t line_end = text.find('\n', line_start);
    const std::string_view line = text.substr(line_start, line_end - line_start);
    const std::vector<std::string_view> w = words(line);
    line_start = line_end + 1;
    ++line_number;
    const auto bad = [&] {
      fail("header line " + std::to_string(line_number) + " not understood: '" +
           std::string(line.substr(0, 80)) + "'");
    };
    if (w.empty() || w[0] == "comment" || w[0] == "obj_info" ||
        (line_number == 1 && w[0] == "ply")) {
      continue;
    }
    if (w[0] == "format" && w.size() == 3) {
      if (w[1] != "ascii" && w[1] != "binary_little_endian" && w[1] != "binary_big_endian") bad();
      ascii = w[1] == "ascii";
    } else if (w[0] == "element" && w.size() == 3) {
      Element element;
      element.name = std::string(w[1]);
      const char* first = w[2].data();
      const auto [end, error] = std::from_chars(first, first + w[2].size(), element.count);
      if (error != std::errc() || end != first + w[2].size()) bad();
      elements.push_back(std::move(element));
    } else if (w[0] == "property" && !elements.empty() && w.size() >= 3) {
      const bool list = w[1] == "list";
      if (list && w.size() != 5) bad();
      if (!list && w.size() != 3) bad();
      const std::optional<std::size_t> size = plyTypeSize(list ? w[2] : w[1]);
      if (!size || (list && !plyTypeSize(w[3]))) bad();
      elements.back().min_bytes += ascii ? 2 : *size;
      elements.back().lists.push_back(list);
    } else {
      bad();
    }
  }
  for (const Element& element : elements) {
    if (element.count == 0) continue;
    if (element.min_bytes == 0) {
      throw MeshError(Kind::kParseFailed, object,
                      "PLY element '" + element.name + "' declares " +
                          std::to_string(element.count) + " entries but has no properties");
    }
    // The last ASCII value may end the file without a separator: one byte of slack.
    if (element.count > (body + 1) / element.min_bytes) {
      throw MeshError(Kind::kParseFailed, object,
                      "PLY header declares " + std::to_string(element.count) + " '" + element.name +
                          "' elements of at least " + std::to_string(element.min_bytes) +
                          " bytes each, but only " + std::to_string(body) +
                          " bytes follow the header");
    }
    const std::uint64_t cap = element.name == "face" ? limits.max_triangles
                              : element.name == "vertex"
                                  ? 3 * std::uint64_t{limits.max_triangles}
                                  : std::numeric_limits<std::uint64_t>::max();
    if (element.count > cap) {
      throw MeshError(Kind::kTooLarge, object,
                      "PLY header declares " + std::to_string(element.count) + " '" + element.name +
                          "' elements, more than the limit of " + std::to_string(cap) +
                          " for at most " + std::to_string(limits.max_triangles) + " triangles");
    }
  }
  if (ascii) checkPlyAsciiBody(text.substr(header_end), elements, fail);
}

// ---------------------------------------------------------------------------------------------
// Checks of assimp's scene.

void throwExternalReference(const ImportAudit& audit, const std::string& object) {
  const std::string first = audit.refused.empty() ? std::string("?") : audit.refused.front();
  const std::size_t others = audit.refused.size() - (audit.refused.empty() ? 0 : 1);
  throw MeshError(Kind::kExternalReference, object,
                  "refers to external file '" + first + "'" +
                      (others > 0 ? " (and " + std::to_string(others) + " more paths)" : "") +
                      "; only the mesh's own bytes are read: embed buffers and images (data: "
                      "URIs, GLB) and drop OBJ mtllib");
}

// glTF images with an external uri are not opened by assimp, only named as texture paths;
// embedded textures are named "*<index>".
void recordExternalTextures(const aiScene& scene, ImportAudit& audit) {
  for (unsigned m = 0; m < scene.mNumMaterials; ++m) {
    const aiMaterial* material = scene.mMaterials[m];
    if (material == nullptr) continue;
    for (int t = aiTextureType_NONE; t <= AI_TEXTURE_TYPE_MAX; ++t) {
      const auto type = static_cast<aiTextureType>(t);
      for (unsigned k = 0; k < material->GetTextureCount(type); ++k) {
        aiString path;
        if (material->GetTexture(type, k, &path) != AI_SUCCESS) continue;
        const std::string p = path.C_Str();
        if (p.empty() || p.front() == '*') continue;
        ++audit.refused_requests;
        if (audit.refused.size() < kMaxRecordedRefusals &&
            std::find(audit.refused.begin(), audit.refused.end(), p) == audit.refused.end()) {
          audit.refused.push_back(p);
        }
      }
    }
  }
}

// Before post-processing, which would hide both problems.
void checkRawMeshes(const aiScene& scene, const std::string& object) {
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    const aiMesh* mesh = scene.mMeshes[m];
    if (mesh == nullptr || (mesh->mNumVertices > 0 && mesh->mVertices == nullptr) ||
        (mesh->mNumFaces > 0 && mesh->mFaces == nullptr)) {
      throw MeshError(Kind::kParseFailed, object, "mesh " + std::to_string(m) + " has no data");
    }
    const std::string where = scene.mNumMeshes > 1 ? " of mesh " + std::to_string(m) : "";
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D& p = mesh->mVertices[v];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
        throw MeshError(Kind::kNonFinite, object,
                        "vertex " + std::to_string(v) + where + " has a non-finite coordinate");
      }
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices > 0 && face.mIndices == nullptr) {
        throw MeshError(Kind::kParseFailed, object, "face " + std::to_string(f) + " has no data");
      }
      // assimp's Triangulate miscounts such faces and aborts the process on its own assertion
      // (found by scripts/fuzz: a PLY face whose count is not a number).
      if (face.mNumIndices == 0) {
        throw MeshError(Kind::kParseFailed, object,
                        "face " + std::to_string(f) + where + " has no vertices");
      }
      for (unsigned k = 0; k < face.mNumIndices; ++k) {
        if (face.mIndices[k] >= mesh->mNumVertices) {
          throw MeshError(Kind::kIndexOutOfRange, object,
                          "face " + std::to_string(f) + where + " refers to vertex " +
                              std::to_string(face.mIndices[k]) + " but there are " +
                              std::to_string(mesh->mNumVertices) + " vertices");
        }
      }
    }
  }
}

// Appends every mesh instance of the node tree, in the root frame, to `out`.
void mergeScene(const aiScene& scene, const std::string& object, const MeshLimits& limits,
                TriangleMesh& out, std::size_t& non_triangles) {
  if (scene.mRootNode == nullptr) {
    throw MeshError(Kind::kParseFailed, object, "the file has no scene graph");
  }
  struct Pending {
    const aiNode* node;
    Eigen::Affine3d X_parent;
  };
  std::vector<Pending> stack{{scene.mRootNode, Eigen::Affine3d::Identity()}};
  std::size_t visited = 0;
  while (!stack.empty()) {
    const Pending pending = stack.back();
    stack.pop_back();
    if (++visited > kMaxSceneNodes) {
      throw MeshError(Kind::kParseFailed, object, "more than 1000000 scene nodes");
    }
    const aiMatrix4x4& T = pending.node->mTransformation;
    Eigen::Matrix4d M;
    M << T.a1, T.a2, T.a3, T.a4, T.b1, T.b2, T.b3, T.b4, T.c1, T.c2, T.c3, T.c4, T.d1, T.d2, T.d3,
        T.d4;
    if (!M.allFinite() || !M.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1), 1e-12)) {
      throw MeshError(Kind::kParseFailed, object, "a node transform is not a finite affine map");
    }
    Eigen::Affine3d X_node;
    X_node.matrix() = M;
    const Eigen::Affine3d X = pending.X_parent * X_node;
    const bool mirrored = X.linear().determinant() < 0.0;

    for (unsigned i = 0; i < pending.node->mNumMeshes; ++i) {
      const unsigned index = pending.node->mMeshes[i];
      if (index >= scene.mNumMeshes) {
        throw MeshError(Kind::kParseFailed, object,
                        "a node refers to mesh " + std::to_string(index) + " of " +
                            std::to_string(scene.mNumMeshes));
      }
      const aiMesh& mesh = *scene.mMeshes[index];
      std::size_t triangles = 0;
      for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
        if (mesh.mFaces[f].mNumIndices > 3) {
          throw MeshError(Kind::kParseFailed, object,
                          "a polygon with " + std::to_string(mesh.mFaces[f].mNumIndices) +
                              " vertices was left after triangulation");
        }
        if (mesh.mFaces[f].mNumIndices == 3) ++triangles;
      }
      if (out.triangles.size() + triangles > limits.max_triangles) {
        throw MeshError(Kind::kTooLarge, object,
                        "at least " + std::to_string(out.triangles.size() + triangles) +
                            " triangles exceed the limit of " +
                            std::to_string(limits.max_triangles));
      }
      if (out.vertices.size() + mesh.mNumVertices >
          static_cast<std::size_t>(std::numeric_limits<int>::max())) {
        throw MeshError(Kind::kTooLarge, object, "more vertices than fit in an int index");
      }
      const int base = static_cast<int>(out.vertices.size());
      for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
        const aiVector3D& p = mesh.mVertices[v];
        out.vertices.push_back(X * Eigen::Vector3d(p.x, p.y, p.z));
      }
      for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
        const aiFace& face = mesh.mFaces[f];
        if (face.mNumIndices != 3) {
          ++non_triangles;
          continue;
        }
        const int a = base + static_cast<int>(face.mIndices[0]);
        const int b = base + static_cast<int>(face.mIndices[1]);
        const int c = base + static_cast<int>(face.mIndices[2]);
        out.triangles.push_back(mirrored ? std::array<int, 3>{a, c, b}
                                         : std::array<int, 3>{a, b, c});
      }
    }
    for (unsigned c = pending.node->mNumChildren; c-- > 0;) {  // reversed: pre-order on pop
      const aiNode* child = pending.node->mChildren[c];
      if (child != nullptr) stack.push_back({child, X});
    }
  }
}

}  // namespace

std::optional<MeshFormat> meshFormatFromName(std::string_view name) {
  if (name == "stl") return MeshFormat::kStl;
  if (name == "obj") return MeshFormat::kObj;
  if (name == "ply") return MeshFormat::kPly;
  if (name == "gltf") return MeshFormat::kGltf;
  if (name == "glb") return MeshFormat::kGlb;
  if (name == "dae") return MeshFormat::kDae;
  return std::nullopt;
}

std::string_view meshFormatName(MeshFormat format) {
  switch (format) {
    case MeshFormat::kStl: return "stl";
    case MeshFormat::kObj: return "obj";
    case MeshFormat::kPly: return "ply";
    case MeshFormat::kGltf: return "gltf";
    case MeshFormat::kGlb: return "glb";
    case MeshFormat::kDae: return "dae";
  }
  return "unknown";
}

ImportedMesh importMesh(std::span<const std::byte> bytes, MeshFormat format,
                        std::string_view object, const ImportOptions& options) {
  ImportAudit audit;
  return importMesh(bytes, format, object, options, audit);
}

ImportedMesh importMesh(std::span<const std::byte> bytes, MeshFormat format,
                        std::string_view object, const ImportOptions& options, ImportAudit& audit) {
  const std::string name(object);
  audit = ImportAudit{};
  if (!std::isfinite(options.scale) || options.scale <= 0.0) {
    throw std::invalid_argument("importMesh: scale must be finite and positive, got " +
                                std::to_string(options.scale));
  }
  if (bytes.size() > options.max_bytes) {
    throw MeshError(Kind::kTooLarge, name,
                    std::to_string(bytes.size()) + " bytes exceed the limit of " +
                        std::to_string(options.max_bytes) + " bytes");
  }
  if (bytes.empty()) throw MeshError(Kind::kParseFailed, name, "the input is empty (0 bytes)");
  if (!options.isolation.helper.empty()) return internal::importIsolated(bytes, format, name, options);
  if (format == MeshFormat::kStl) checkStl(bytes, name, options.limits);
  if (format == MeshFormat::kPly) checkPly(bytes, name, options.limits);
  if (format == MeshFormat::kGlb) checkGlb(bytes, name);

  audit.served_name = servedName(format);
  Assimp::Importer importer;
  restrictImporters(importer, format, name);
  // A COLLADA file's <up_axis> is not applied (its <unit> is): URDF meshes are used in their own
  // coordinates, as ROS and MoveIt read them.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  importer.SetIOHandler(std::make_unique<SingleBufferIoSystem>(bytes, audit).release());

  // No post-processing yet: the raw data is checked first (see the header).
  const aiScene* scene = nullptr;
  std::string error;
  try {
    scene = importer.ReadFile(audit.served_name, 0);
    if (scene == nullptr) error = importer.GetErrorString();
  } catch (const std::exception& e) {  // assimp catches its own; std::bad_alloc may get out
    scene = nullptr;
    error = e.what();
  }
  if (scene != nullptr) recordExternalTextures(*scene, audit);
  if (audit.refused_requests > 0) throwExternalReference(audit, name);
  if (scene == nullptr) {
    replaceAll(error, audit.served_name, "the input");
    // assimp's OBJ reader checks indices itself ("OBJ: vertex index out of range").
    const Kind kind = containsIgnoringCase(error, "index out of range") ? Kind::kIndexOutOfRange
                                                                        : Kind::kParseFailed;
    throw MeshError(kind, name,
                    "not a valid " + asciiUpper(meshFormatName(format)) +
                        " file: " + (error.empty() ? "unknown error" : error));
  }
  checkRawMeshes(*scene, name);

  scene = importer.ApplyPostProcessing(aiProcess_Triangulate | aiProcess_JoinIdenticalVertices);
  if (scene == nullptr) {
    throw MeshError(Kind::kParseFailed, name,
                    std::string("post-processing failed: ") + importer.GetErrorString());
  }

  ImportedMesh result;
  mergeScene(*scene, name, options.limits, result.mesh, result.non_triangles_dropped);
  if (options.scale != 1.0) {
    for (Eigen::Vector3d& v : result.mesh.vertices) v *= options.scale;
  }
  result.cleanup = validateMesh(result.mesh, name, options.limits);
  return result;
}

ImportedMesh importMeshFile(const std::filesystem::path& file, std::string_view object,
                            const ImportOptions& options) {
  ImportAudit audit;
  return importMeshFile(file, object, options, audit);
}

ImportedMesh importMeshFile(const std::filesystem::path& file, std::string_view object,
                            const ImportOptions& options, ImportAudit& audit) {
  const std::string name(object);
  std::string extension = asciiLower(file.extension().string());
  if (!extension.empty() && extension.front() == '.') extension.erase(0, 1);
  const std::optional<MeshFormat> format = meshFormatFromName(extension);
  if (!format) {
    throw MeshError(Kind::kUnknownFormat, name,
                    "unknown mesh format of '" + file.string() +
                        "' (expected the extension .stl, .obj, .ply, .gltf, .glb or .dae)");
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    throw MeshError(Kind::kParseFailed, name,
                    "cannot read '" + file.string() + "': not a regular file");
  }
  const std::uintmax_t size = std::filesystem::file_size(file, ec);
  if (ec) {
    throw MeshError(Kind::kParseFailed, name,
                    "cannot read '" + file.string() + "': " + ec.message());
  }
  if (size > options.max_bytes) {
    throw MeshError(Kind::kTooLarge, name,
                    "'" + file.string() + "' has " + std::to_string(size) +
                        " bytes, more than the limit of " + std::to_string(options.max_bytes));
  }
  std::vector<std::byte> bytes(static_cast<std::size_t>(size));
  std::ifstream in(file, std::ios::binary);
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!in || in.gcount() != static_cast<std::streamsize>(bytes.size()) ||
      in.peek() != std::ifstream::traits_type::eof()) {
    throw MeshError(Kind::kParseFailed, name,
                    "cannot read '" + file.string() + "' (unreadable or changed while read)");
  }
  return importMesh(bytes, *format, object, options, audit);
}

}  // namespace cast::geometry
