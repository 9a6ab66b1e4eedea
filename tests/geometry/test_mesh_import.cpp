// Importing mesh files through the restricted assimp importer: each format on files written at
// run time, then the bad-geometry suite (RELIABILITY.md), each input with its typed error.

#include "cast/geometry/mesh_import.hpp"
#include "support/mesh_fixtures.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <limits>
#include <string>

namespace cast::geometry {
namespace {

using Kind = MeshError::Kind;
using testing::binaryStl;
using testing::bytesOf;
using testing::TempDir;
using testing::Triangle;

const Triangle kTriangle = {Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(1, 0, 0),
                            Eigen::Vector3f(0, 1, 0)};
const Triangle kLiftedTriangle = {Eigen::Vector3f(0, 0, 2), Eigen::Vector3f(2, 0, 2),
                                  Eigen::Vector3f(0, 2, 2)};

// A unit cube of six outward quads (OBJ, 1-based indices).
constexpr std::string_view kCubeObj = R"(# unit cube
o cube
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
usemtl wood
f 1 4 3 2
f 5 6 7 8
f 1 2 6 5
f 2 3 7 6
f 3 4 8 7
f 4 1 5 8
)";

/// The error an import throws; fails the test if it succeeds or throws something else.
MeshError importError(std::span<const std::byte> bytes, MeshFormat format,
                      const ImportOptions& options = {}, ImportAudit* audit = nullptr) {
  ImportAudit local;
  try {
    importMesh(bytes, format, "part", options, audit ? *audit : local);
  } catch (const MeshError& e) {
    EXPECT_EQ(e.object(), "part");
    EXPECT_EQ(std::string(e.what()).rfind("mesh 'part': ", 0), 0u) << e.what();
    return e;
  }
  ADD_FAILURE() << "import of " << meshFormatName(format) << " succeeded";
  return MeshError(Kind::kInvalidStructure, "part", "no error");
}

MeshError importError(std::string_view text, MeshFormat format, const ImportOptions& options = {},
                      ImportAudit* audit = nullptr) {
  return importError(bytesOf(text), format, options, audit);
}

double signedVolume(const TriangleMesh& mesh) {
  double volume = 0.0;
  for (const auto& t : mesh.triangles) {
    volume += mesh.vertices[t[0]].dot(mesh.vertices[t[1]].cross(mesh.vertices[t[2]])) / 6.0;
  }
  return volume;
}

Eigen::Vector3d normalOf(const TriangleMesh& mesh, std::size_t t) {
  const auto& tri = mesh.triangles[t];
  return (mesh.vertices[tri[1]] - mesh.vertices[tri[0]])
      .cross(mesh.vertices[tri[2]] - mesh.vertices[tri[0]])
      .normalized();
}

// ---------------------------------------------------------------------------------------------
// Formats

TEST(MeshFormat, NamesRoundTripAndOthersAreUnknown) {
  for (MeshFormat f : {MeshFormat::kStl, MeshFormat::kObj, MeshFormat::kPly, MeshFormat::kGltf,
                       MeshFormat::kGlb, MeshFormat::kDae}) {
    EXPECT_EQ(meshFormatFromName(meshFormatName(f)), f);
  }
  EXPECT_FALSE(meshFormatFromName("fbx"));
  EXPECT_FALSE(meshFormatFromName("3ds"));
  EXPECT_FALSE(meshFormatFromName("STL"));  // names are lower case; file extensions are not
  EXPECT_FALSE(meshFormatFromName(""));
}

TEST(MeshImport, AsciiStl) {
  TempDir dir;
  const auto file = dir.write("part.stl", R"(solid part
  facet normal 0 0 1
    outer loop
      vertex 0 0 0
      vertex 1 0 0
      vertex 0 1 0
    endloop
  endfacet
  facet normal 0 0 1
    outer loop
      vertex 1 0 0
      vertex 1 1 0
      vertex 0 1 0
    endloop
  endfacet
endsolid part
)");
  ImportAudit audit;
  const ImportedMesh imported = importMeshFile(file, "part", {}, audit);
  EXPECT_EQ(imported.mesh.triangleCount(), 2u);
  EXPECT_EQ(imported.mesh.vertices.size(), 4u);  // joined
  EXPECT_NEAR(surfaceArea(imported.mesh), 1.0, 1e-12);
  EXPECT_TRUE(normalOf(imported.mesh, 0).isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(audit.refused.empty());
  EXPECT_EQ(audit.refused_requests, 0u);
  EXPECT_GE(audit.served_opens, 1u);
  EXPECT_EQ(audit.served_name.substr(audit.served_name.size() - 4), ".stl");
}

TEST(MeshImport, BinaryStlWithUnitScale) {
  TempDir dir;
  const auto file = dir.write("part.STL", binaryStl({kTriangle, kLiftedTriangle}));  // any case
  const ImportedMesh m = importMeshFile(file, "part");
  ASSERT_EQ(m.mesh.triangleCount(), 2u);
  EXPECT_NEAR(surfaceArea(m.mesh), 0.5 + 2.0, 1e-12);
  const Eigen::AlignedBox3d box = bounds(m.mesh);
  EXPECT_TRUE(box.max().isApprox(Eigen::Vector3d(2, 2, 2)));

  ImportOptions millimetres;
  millimetres.scale = 0.001;
  const ImportedMesh mm = importMeshFile(file, "part", millimetres);
  EXPECT_TRUE(bounds(mm.mesh).max().isApprox(Eigen::Vector3d(0.002, 0.002, 0.002)));
  EXPECT_NEAR(surfaceArea(mm.mesh), 2.5e-6, 1e-15);
}

TEST(MeshImport, BinaryStlWhoseHeaderStartsWithSolidIsStillBinary) {
  // Many exporters write "solid" into the binary header; the size rule decides.
  const ImportedMesh m = importMesh(binaryStl({kTriangle}, -1, "solid exported by a CAD tool"),
                                    MeshFormat::kStl, "part");
  EXPECT_EQ(m.mesh.triangleCount(), 1u);
}

TEST(MeshImport, ObjQuadsAreTriangulated) {
  TempDir dir;
  ImportAudit audit;
  const ImportedMesh m = importMeshFile(dir.write("cube.obj", kCubeObj), "cube", {}, audit);
  EXPECT_EQ(m.mesh.triangleCount(), 12u);
  EXPECT_EQ(m.mesh.vertices.size(), 8u);
  EXPECT_NEAR(surfaceArea(m.mesh), 6.0, 1e-12);
  EXPECT_NEAR(signedVolume(m.mesh), 1.0, 1e-12);  // outward winding kept
  EXPECT_EQ(m.cleanup.degenerate_dropped, 0u);
  EXPECT_TRUE(audit.refused.empty()) << audit.refused.front();  // usemtl alone opens nothing
}

TEST(MeshImport, ObjPointsAndLinesAreDroppedAndCounted) {
  const ImportedMesh m =
      importMesh(bytesOf("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 5 5 5\nf 1 2 3\nl 1 4\np 4\n"),
                 MeshFormat::kObj, "part");
  EXPECT_EQ(m.mesh.triangleCount(), 1u);
  EXPECT_EQ(m.non_triangles_dropped, 2u);
}

TEST(MeshImport, AsciiPly) {
  TempDir dir;
  const auto file = dir.write("part.ply", R"(ply
format ascii 1.0
comment a quad and a triangle
element vertex 5
property float x
property float y
property float z
element face 2
property list uchar int vertex_indices
end_header
0 0 0
2 0 0
2 1 0
0 1 0
0 0 3
4 0 1 2 3
3 0 4 1
)");
  const ImportedMesh m = importMeshFile(file, "part");
  EXPECT_EQ(m.mesh.triangleCount(), 3u);
  EXPECT_NEAR(surfaceArea(m.mesh), 2.0 + 3.0, 1e-12);
  EXPECT_TRUE(bounds(m.mesh).max().isApprox(Eigen::Vector3d(2, 1, 3)));
}

TEST(MeshImport, BinaryPly) {
  std::vector<std::byte> ply = bytesOf(
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float "
      "y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n");
  for (float v : {0.f, 0.f, 0.f, 3.f, 0.f, 0.f, 0.f, 4.f, 0.f}) testing::appendFloat(ply, v);
  ply.push_back(std::byte{3});
  for (std::uint32_t i : {0u, 1u, 2u}) testing::appendLe32(ply, i);
  const ImportedMesh m = importMesh(ply, MeshFormat::kPly, "part");
  EXPECT_EQ(m.mesh.triangleCount(), 1u);
  EXPECT_NEAR(surfaceArea(m.mesh), 6.0, 1e-12);
}

TEST(MeshImport, GltfWithEmbeddedDataUriAppliesNodeTransforms) {
  TempDir dir;
  const std::string json = testing::gltfSquareJson(
      testing::dataUri(testing::gltfSquareBuffer()),
      {R"("translation": [10, 0, 0])", R"("translation": [0, 0, 5], "scale": [2, 2, 2])"});
  ImportAudit audit;
  const ImportedMesh m = importMeshFile(dir.write("part.gltf", json), "part", {}, audit);
  ASSERT_EQ(m.mesh.triangleCount(), 4u);  // the square, instanced twice
  EXPECT_NEAR(surfaceArea(m.mesh), 1.0 + 4.0, 1e-12);
  const Eigen::AlignedBox3d box = bounds(m.mesh);
  EXPECT_TRUE(box.min().isApprox(Eigen::Vector3d(0, 0, 0)));
  EXPECT_TRUE(box.max().isApprox(Eigen::Vector3d(11, 2, 5)));
  bool found_translated_corner = false;
  for (const Eigen::Vector3d& v : m.mesh.vertices) {
    found_translated_corner |= v.isApprox(Eigen::Vector3d(11, 1, 0));
  }
  EXPECT_TRUE(found_translated_corner);
  EXPECT_TRUE(audit.refused.empty());
}

TEST(MeshImport, GltfEmbeddedImageIsFine) {
  const std::vector<std::byte> png = bytesOf("\x89PNG\r\n\x1a\n");
  const std::string json =
      testing::gltfSquareJson(testing::dataUri(testing::gltfSquareBuffer()), {""},
                              R"(, "images": [{"uri": )" + testing::dataUri(png, "image/png") +
                                  R"(}], "textures": [{"source": 0}],
          "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}])",
                              true);
  EXPECT_EQ(importMesh(bytesOf(json), MeshFormat::kGltf, "part").mesh.triangleCount(), 2u);
}

TEST(MeshImport, MirroringNodeKeepsOutwardWinding) {
  const std::string json = testing::gltfSquareJson(testing::dataUri(testing::gltfSquareBuffer()),
                                                   {R"("scale": [1, 1, -1])"});
  const ImportedMesh m = importMesh(bytesOf(json), MeshFormat::kGltf, "part");
  ASSERT_EQ(m.mesh.triangleCount(), 2u);
  // The mirror image of a square facing +z faces -z. Its vertices stay in z = 0, so keeping
  // the vertex order would leave the normal at +z: the winding must be flipped (for a closed
  // mesh, keeping it would turn every face inward).
  EXPECT_TRUE(normalOf(m.mesh, 0).isApprox(-Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(normalOf(m.mesh, 1).isApprox(-Eigen::Vector3d::UnitZ()));
}

TEST(MeshImport, Glb) {
  TempDir dir;
  const std::vector<std::byte> bytes = testing::glb(
      testing::gltfSquareJson("", {R"("translation": [0, 0, 1000])"}), testing::gltfSquareBuffer());
  ImportOptions millimetres;
  millimetres.scale = 0.001;
  ImportAudit audit;
  const ImportedMesh m = importMeshFile(dir.write("part.glb", bytes), "part", millimetres, audit);
  ASSERT_EQ(m.mesh.triangleCount(), 2u);
  EXPECT_TRUE(bounds(m.mesh).max().isApprox(Eigen::Vector3d(0.001, 0.001, 1.0)));
  EXPECT_TRUE(audit.refused.empty());
}

TEST(MeshImport, Gltf1WithEmbeddedBuffer) {
  // glTF 1.0: objects keyed by id, column-major node matrix (translation x = 3).
  const std::string json =
      R"({"asset": {"version": "1.0"}, "scene": "s", "scenes": {"s": {"nodes": ["n"]}},
      "nodes": {"n": {"meshes": ["m"],
                      "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 3, 0, 0, 1]}},
      "meshes": {"m": {"primitives": [{"attributes": {"POSITION": "pos"}, "indices": "idx",
                                        "mode": 4}]}},
      "accessors": {
        "idx": {"bufferView": "bvi", "byteOffset": 0, "componentType": 5123, "count": 6,
                "type": "SCALAR"},
        "pos": {"bufferView": "bvp", "byteOffset": 0, "componentType": 5126, "count": 4,
                "type": "VEC3"}},
      "bufferViews": {
        "bvi": {"buffer": "b", "byteOffset": 48, "byteLength": 12, "target": 34963},
        "bvp": {"buffer": "b", "byteOffset": 0, "byteLength": 48, "target": 34962}},
      "buffers": {"b": {"byteLength": 60, "uri": )" +
      testing::dataUri(testing::gltfSquareBuffer()) + "}}}";
  const ImportedMesh m = importMesh(bytesOf(json), MeshFormat::kGltf, "part");
  ASSERT_EQ(m.mesh.triangleCount(), 2u);
  EXPECT_TRUE(bounds(m.mesh).min().isApprox(Eigen::Vector3d(3, 0, 0)));
  EXPECT_TRUE(bounds(m.mesh).max().isApprox(Eigen::Vector3d(4, 1, 0)));
}

TEST(MeshImport, GlbLengthsAreCheckedBeforeAssimpAllocatesThem) {
  // 22 bytes whose header claims a ~4 GiB JSON chunk (assimp once allocated 4.5 GB for it).
  std::vector<std::byte> hostile =
      testing::bytesOf(std::string("glTF\x02\0\0\0\x16\0\0\0"
                                   "\xf0\xff\xff\xff"
                                   "JSON\0\0",
                                   22));
  MeshError e = importError(hostile, MeshFormat::kGlb);
  EXPECT_EQ(e.kind(), Kind::kParseFailed);
  EXPECT_NE(std::string(e.what()).find("a chunk at byte 12 claims 4294967280 bytes, 2 remain"),
            std::string::npos)
      << e.what();
  // A total length that is not the input's.
  std::vector<std::byte> lying =
      testing::glb(testing::gltfSquareJson(""), testing::gltfSquareBuffer());
  lying[8] = std::byte{0xff};
  e = importError(lying, MeshFormat::kGlb);
  EXPECT_NE(std::string(e.what()).find("the header claims"), std::string::npos) << e.what();
  EXPECT_EQ(importError(std::string("glTF"), MeshFormat::kGlb).kind(), Kind::kParseFailed);
}

TEST(MeshImport, FormatComesFromTheCallerNeverFromTheContent) {
  const std::string gltf = testing::gltfSquareJson(testing::dataUri(testing::gltfSquareBuffer()));
  EXPECT_EQ(importError(gltf, MeshFormat::kStl).kind(), Kind::kParseFailed);
  // assimp's OBJ reader skips lines it does not understand: nothing is left.
  EXPECT_EQ(importError(gltf, MeshFormat::kObj).kind(), Kind::kEmpty);
  EXPECT_EQ(importError(gltf, MeshFormat::kGlb).kind(), Kind::kParseFailed);
  const std::vector<std::byte> glb =
      testing::glb(testing::gltfSquareJson(""), testing::gltfSquareBuffer());
  EXPECT_EQ(importError(glb, MeshFormat::kGltf).kind(), Kind::kParseFailed);
  EXPECT_EQ(importError(kCubeObj, MeshFormat::kPly).kind(), Kind::kParseFailed);
  // When both glTF importers decline, assimp sniffs with every registered importer: only the
  // requested format's importers are registered, so these are not read as OBJ / STL.
  EXPECT_EQ(importError(kCubeObj, MeshFormat::kGltf).kind(), Kind::kParseFailed);
  EXPECT_EQ(importError(kCubeObj, MeshFormat::kGlb).kind(), Kind::kParseFailed);
  EXPECT_EQ(importError(binaryStl({kTriangle}), MeshFormat::kGltf).kind(), Kind::kParseFailed);
  // A format assimp knows but CAST does not register: an OFF file named as OBJ is not read
  // as OFF (which would give one triangle).
  EXPECT_EQ(importError("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", MeshFormat::kObj).kind(),
            Kind::kEmpty);
}

// ---------------------------------------------------------------------------------------------
// Bad geometry

TEST(MeshImportRejects, NanAndInfinityInBinaryStl) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  // assimp passes NaN through, and its JoinIdenticalVertices would merge the NaN vertex with a
  // finite one; the raw check sees it first.
  const MeshError e = importError(
      binaryStl({{Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(nan, 0, 0), Eigen::Vector3f(0, 1, 0)}}),
      MeshFormat::kStl);
  EXPECT_EQ(e.kind(), Kind::kNonFinite) << e.what();
  EXPECT_STREQ(e.what(), "mesh 'part': vertex 1 has a non-finite coordinate");
  EXPECT_EQ(importError(binaryStl({kTriangle,
                                   {Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(1, 0, 0),
                                    Eigen::Vector3f(0, inf, 0)}}),
                        MeshFormat::kStl)
                .kind(),
            Kind::kNonFinite);
}

TEST(MeshImportRejects, NonFiniteTextCoordinates) {
  EXPECT_EQ(importError("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", MeshFormat::kObj).kind(),
            Kind::kNonFinite);
  EXPECT_EQ(importError("solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1e999 0 "
                        "0\nvertex 0 1 0\nendloop\nendfacet\nendsolid s\n",
                        MeshFormat::kStl)
                .kind(),
            Kind::kNonFinite);
}

TEST(MeshImportRejects, IndexOutOfRange) {
  const MeshError obj = importError("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 9\n", MeshFormat::kObj);
  EXPECT_EQ(obj.kind(), Kind::kIndexOutOfRange) << obj.what();
  EXPECT_NE(std::string(obj.what()).find("index out of range"), std::string::npos) << obj.what();
  EXPECT_EQ(importError("v 0 0 0\nv 1 0 0\nv 1 1 0\nf -1 -2 -9\n", MeshFormat::kObj).kind(),
            Kind::kIndexOutOfRange);

  const MeshError ply = importError(R"(ply
format ascii 1.0
element vertex 3
property float x
property float y
property float z
element face 1
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
1 1 0
3 0 1 9
)",
                                    MeshFormat::kPly);
  EXPECT_EQ(ply.kind(), Kind::kIndexOutOfRange) << ply.what();
  EXPECT_STREQ(ply.what(), "mesh 'part': face 0 refers to vertex 9 but there are 3 vertices");
}

TEST(MeshImportRejects, EmptyMeshes) {
  EXPECT_EQ(importError("v 0 0 0\nv 1 0 0\nv 1 1 0\n", MeshFormat::kObj).kind(), Kind::kEmpty);
  EXPECT_EQ(importError("solid empty\nendsolid empty\n", MeshFormat::kStl).kind(), Kind::kEmpty);
  const MeshError binary = importError(binaryStl({}), MeshFormat::kStl);
  EXPECT_EQ(binary.kind(), Kind::kEmpty);
  EXPECT_STREQ(binary.what(), "mesh 'part': has no triangles (binary STL with 0 triangles)");
  // Only zero-area triangles: dropped, then empty.
  EXPECT_EQ(importError("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", MeshFormat::kObj).kind(),
            Kind::kEmpty);
  EXPECT_EQ(importError("", MeshFormat::kObj).kind(), Kind::kParseFailed);
}

TEST(MeshImportRejects, TruncatedBinaryStl) {
  std::vector<std::byte> bytes = binaryStl({kTriangle, kLiftedTriangle}, 3);
  const MeshError e = importError(bytes, MeshFormat::kStl);
  EXPECT_EQ(e.kind(), Kind::kParseFailed);
  EXPECT_STREQ(e.what(),
               "mesh 'part': truncated binary STL: header says 3 triangles, file has bytes for 2");

  bytes = binaryStl({kTriangle, kLiftedTriangle});
  bytes.resize(bytes.size() - 7);  // cut inside the last triangle
  EXPECT_STREQ(importError(bytes, MeshFormat::kStl).what(),
               "mesh 'part': truncated binary STL: header says 2 triangles, file has bytes for 1");

  // A "solid" header does not make a truncated binary file ASCII.
  bytes = binaryStl({kTriangle, kLiftedTriangle}, 3, "solid but binary");
  EXPECT_STREQ(importError(bytes, MeshFormat::kStl).what(),
               "mesh 'part': truncated binary STL: header says 3 triangles, file has bytes for 2");

  EXPECT_EQ(importError(std::vector<std::byte>(40, std::byte{1}), MeshFormat::kStl).kind(),
            Kind::kParseFailed);
}

TEST(MeshImportRejects, ObjMtllibOutsideTheInput) {
  TempDir dir;
  const auto file = dir.write(
      "evil.obj", "mtllib /etc/passwd\nv 0 0 0\nv 1 0 0\nv 1 1 0\nusemtl root\nf 1 2 3\n");
  const std::vector<std::string> before = dir.entries();
  ImportAudit audit;
  try {
    importMeshFile(file, "part", {}, audit);
    FAIL() << "imported";
  } catch (const MeshError& e) {
    EXPECT_EQ(e.kind(), Kind::kExternalReference);
    EXPECT_NE(std::string(e.what()).find("mesh 'part': refers to external file '/etc/passwd'"),
              std::string::npos)
        << e.what();
  }
  ASSERT_FALSE(audit.refused.empty());
  EXPECT_EQ(audit.refused.front(), "/etc/passwd");
  // Nothing but the input was served, and no file appeared next to it.
  for (const std::string& path : audit.refused) EXPECT_NE(path, audit.served_name);
  EXPECT_GE(audit.served_opens, 1u);
  EXPECT_EQ(dir.entries(), before);
}

TEST(MeshImportRejects, ObjMtllibNextToTheFileIsNotReadEither) {
  TempDir dir;
  dir.write("wood.mtl", "newmtl wood\nKd 1 0 0\n");
  const auto file = dir.write("part.obj", "mtllib wood.mtl\n" + std::string(kCubeObj));
  ImportAudit audit;
  try {
    importMeshFile(file, "part", {}, audit);
    FAIL() << "imported";
  } catch (const MeshError& e) {
    EXPECT_EQ(e.kind(), Kind::kExternalReference);
    EXPECT_NE(std::string(e.what()).find("'wood.mtl'"), std::string::npos) << e.what();
  }
  EXPECT_EQ(audit.refused.front(), "wood.mtl");
}

TEST(MeshImportRejects, GltfBufferWithExternalUri) {
  TempDir dir;
  // secret.bin holds exactly the buffer the glTF needs: had it been read, the import would
  // have succeeded.
  dir.write("secret.bin", testing::gltfSquareBuffer());
  const auto file = dir.write("part.gltf", testing::gltfSquareJson(R"("secret.bin")"));
  const std::vector<std::string> before = dir.entries();
  ImportAudit audit;
  try {
    importMeshFile(file, "part", {}, audit);
    FAIL() << "imported";
  } catch (const MeshError& e) {
    EXPECT_EQ(e.kind(), Kind::kExternalReference) << e.what();
    EXPECT_NE(std::string(e.what()).find("refers to external file 'secret.bin'"), std::string::npos)
        << e.what();
  }
  ASSERT_FALSE(audit.refused.empty());
  EXPECT_EQ(audit.refused.front(), "secret.bin");
  EXPECT_EQ(dir.entries(), before);
}

TEST(MeshImportRejects, GltfImageWithExternalUri) {
  // assimp never opens glTF images; the texture path gives the reference away.
  const std::string json = testing::gltfSquareJson(
      testing::dataUri(testing::gltfSquareBuffer()), {""},
      R"(, "images": [{"uri": "../../textures/oak.png"}], "textures": [{"source": 0}],
          "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}])",
      true);
  ImportAudit audit;
  const MeshError e = importError(json, MeshFormat::kGltf, {}, &audit);
  EXPECT_EQ(e.kind(), Kind::kExternalReference) << e.what();
  EXPECT_NE(std::string(e.what()).find("'../../textures/oak.png'"), std::string::npos);
}

TEST(MeshImportRejects, ReferenceToAssimpsInMemoryNameIsStillExternal) {
  // assimp's ReadFileFromMemory serves any name starting with its magic prefix from the
  // buffer; CAST's IO system serves one random name only, so this is a refused reference.
  ImportAudit audit;
  const MeshError e = importError(testing::gltfSquareJson(R"("$$$___magic___$$$.bin")"),
                                  MeshFormat::kGltf, {}, &audit);
  EXPECT_EQ(e.kind(), Kind::kExternalReference) << e.what();
  EXPECT_EQ(audit.refused.front(), "$$$___magic___$$$.bin");
  EXPECT_EQ(importError("mtllib $$$___magic___$$$.obj\n" + std::string(kCubeObj), MeshFormat::kObj)
                .kind(),
            Kind::kExternalReference);
}

TEST(MeshImportRejects, UnknownFormatAndUnreadableFiles) {
  TempDir dir;
  const auto fbx = dir.write("part.fbx", kCubeObj);
  try {
    importMeshFile(fbx, "part");
    FAIL() << "imported";
  } catch (const MeshError& e) {
    EXPECT_EQ(e.kind(), Kind::kUnknownFormat);
    EXPECT_NE(std::string(e.what()).find(".stl, .obj, .ply, .gltf, .glb or .dae"),
              std::string::npos);
  }
  EXPECT_THROW(importMeshFile(dir.write("part", kCubeObj), "part"), MeshError);
  try {
    importMeshFile(dir.path() / "missing.obj", "part");
    FAIL() << "imported";
  } catch (const MeshError& e) {
    EXPECT_EQ(e.kind(), Kind::kParseFailed);
  }
  try {
    std::filesystem::create_directory(dir.path() / "folder.stl");
    importMeshFile(dir.path() / "folder.stl", "part");
    FAIL() << "imported";
  } catch (const MeshError& e) {
    EXPECT_EQ(e.kind(), Kind::kParseFailed);
  }
}

TEST(MeshImportRejects, MoreTrianglesThanTheCap) {
  ImportOptions options;
  options.limits.max_triangles = 11;
  const MeshError obj = importError(kCubeObj, MeshFormat::kObj, options);
  EXPECT_EQ(obj.kind(), Kind::kTooLarge);
  EXPECT_NE(std::string(obj.what()).find("exceed the limit of 11"), std::string::npos);

  options.limits.max_triangles = 1;
  const MeshError stl = importError(binaryStl({kTriangle, kLiftedTriangle}), MeshFormat::kStl,
                                    options);  // from the header, before parsing
  EXPECT_EQ(stl.kind(), Kind::kTooLarge);
  EXPECT_STREQ(stl.what(), "mesh 'part': 2 triangles exceed the limit of 1");

  // Instancing multiplies triangles: two nodes of a 2-triangle mesh.
  options.limits.max_triangles = 3;
  const std::string json = testing::gltfSquareJson(testing::dataUri(testing::gltfSquareBuffer()),
                                                   {"", R"("translation": [2, 0, 0])"});
  EXPECT_EQ(importError(json, MeshFormat::kGltf, options).kind(), Kind::kTooLarge);
}

TEST(MeshImportRejects, MoreBytesThanTheCap) {
  ImportOptions options;
  options.max_bytes = 100;
  const MeshError e = importError(kCubeObj, MeshFormat::kObj, options);
  EXPECT_EQ(e.kind(), Kind::kTooLarge);
  EXPECT_NE(std::string(e.what()).find("exceed the limit of 100 bytes"), std::string::npos);

  TempDir dir;
  const auto file = dir.write("cube.obj", kCubeObj);
  try {
    importMeshFile(file, "part", options);
    FAIL() << "imported";
  } catch (const MeshError& e2) {
    EXPECT_EQ(e2.kind(), Kind::kTooLarge);
  }
}

TEST(MeshImportRejects, PlyHeaderDeclaringMoreThanItsBytesHold) {
  // assimp 5.2.5 allocates for the declared count: this 200-byte file took > 12 GB.
  const std::string header_ascii =
      "ply\nformat ascii 1.0\nelement vertex 2000000000\nproperty float x\nproperty float "
      "y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const auto start = std::chrono::steady_clock::now();
  const MeshError ascii =
      importError(header_ascii + "0 0 0\n1 0 0\n1 1 0\n3 0 1 2\n", MeshFormat::kPly);
  EXPECT_EQ(ascii.kind(), Kind::kParseFailed);
  EXPECT_NE(std::string(ascii.what())
                .find("PLY header declares 2000000000 'vertex' elements of at least 6 bytes"),
            std::string::npos)
      << ascii.what();

  std::vector<std::byte> binary = bytesOf(
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float "
      "y\nproperty float z\nelement face 500000000\nproperty list uchar int "
      "vertex_indices\nend_header\n");
  for (int i = 0; i < 9; ++i) testing::appendFloat(binary, 0.f);
  EXPECT_EQ(importError(binary, MeshFormat::kPly).kind(), Kind::kParseFailed);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(30));  // not hung

  // A header line the check does not understand could hide a count: rejected, not skipped.
  const MeshError unknown = importError(
      "ply\nformat ascii 1.0\nelement vertex 2000000000\nproperty quaternion q\nend_header\n",
      MeshFormat::kPly);
  EXPECT_EQ(unknown.kind(), Kind::kParseFailed);
  EXPECT_STREQ(unknown.what(),
               "mesh 'part': not a valid PLY file: header line 4 not understood: 'property "
               "quaternion q'");

  ImportOptions options;
  options.limits.max_triangles = 1;
  const MeshError capped = importError(R"(ply
format ascii 1.0
element vertex 3
property float x
property float y
property float z
element face 2
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
1 1 0
3 0 1 2
3 0 2 1
)",
                                       MeshFormat::kPly, options);
  EXPECT_EQ(capped.kind(), Kind::kTooLarge) << capped.what();
}

TEST(MeshImportRejects, FacesWithoutVerticesBeforeAssimpAbortsOnThem) {
  // Found by scripts/fuzz (a face count that was no number): on a face of 0 indices assimp
  // 5.2.5's Triangulate fails its own assertion and aborts the whole process.
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n0\n3 0 1 3\n3 1 2 3\n";
  const MeshError e = importError(ply, MeshFormat::kPly);
  EXPECT_EQ(e.kind(), Kind::kParseFailed) << e.what();
  EXPECT_NE(std::string(e.what()).find("has no vertices"), std::string::npos) << e.what();
}

TEST(MeshImportRejects, AnEndHeaderLineWithMoreOnIt) {
  // Found by scripts/fuzz: assimp 5.2.5 took "end_headeroperty ..." for another header line and
  // read the binary body past its end (a segfault).
  std::vector<std::byte> ply = bytesOf(
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\nproperty list uchar int "
      "vertex_indices\nend_headeroperty float x\nproperty float y\nel");
  for (int i = 0; i < 9; ++i) testing::appendFloat(ply, 0.f);
  const MeshError e = importError(ply, MeshFormat::kPly);
  EXPECT_EQ(e.kind(), Kind::kParseFailed);
  EXPECT_NE(std::string(e.what()).find("'end_header' alone on its line"), std::string::npos)
      << e.what();
}

TEST(MeshImportRejects, AsciiPlyListCountsTheFileCannotHold) {
  // Found by scripts/fuzz: assimp 5.2.5 allocated for this face's count (11 GB).
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n";
  const MeshError count = importError(head + "3 0 1 2\n0333333333333333 0 1\n", MeshFormat::kPly);
  EXPECT_EQ(count.kind(), Kind::kParseFailed);
  EXPECT_NE(std::string(count.what()).find("'face' 1 has a list count '0333333333333333'"),
            std::string::npos)
      << count.what();
  const MeshError control = importError(head + "3 0 1 2\b3 0 2 1\n", MeshFormat::kPly);
  EXPECT_NE(std::string(control.what()).find("holds the byte 8"), std::string::npos)
      << control.what();
  const MeshError short_body = importError(head + "3 0 1 2\n3 0 2\n", MeshFormat::kPly);
  EXPECT_NE(std::string(short_body.what()).find("ends before"), std::string::npos)
      << short_body.what();
  // The same file with sane counts imports.
  EXPECT_EQ(importMesh(bytesOf(head + "3 0 1 2\n3 0 2 1\n"), MeshFormat::kPly, "part")
                .mesh.triangleCount(),
            2u);
}

// A COLLADA triangle in millimetres, declared Z-up, placed by a node transform: the unit and the
// node are applied, the up axis is not (URDF meshes are used in their own coordinates, as ROS
// reads them); a second file it refers to is refused.
std::string colladaTriangle(const std::string& extra = "") {
  return R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="millimeter" meter="0.001"/><up_axis>Z_UP</up_axis></asset>)" +
         extra + R"(
  <library_geometries><geometry id="tri"><mesh>
    <source id="p"><float_array id="pa" count="9">0 0 0 100 0 0 0 200 0</float_array>
      <technique_common><accessor source="#pa" count="3" stride="3">
        <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
      </accessor></technique_common></source>
    <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
    <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n">
    <translate>0 0 300</translate><instance_geometry url="#tri"/>
  </node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
)";
}

TEST(MeshImport, ColladaKeepsItsCoordinatesAndAppliesItsUnit) {
  const ImportedMesh imported = importMesh(bytesOf(colladaTriangle()), MeshFormat::kDae, "link");
  ASSERT_EQ(imported.mesh.triangleCount(), 1u);
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& v : imported.mesh.vertices) box.extend(v);
  // (assimp reads COLLADA in single precision)
  EXPECT_LT((box.min() - Eigen::Vector3d(0, 0, 0.3)).norm(), 1e-6) << box.min().transpose();
  EXPECT_LT((box.max() - Eigen::Vector3d(0.1, 0.2, 0.3)).norm(), 1e-6) << box.max().transpose();
  TempDir dir;
  EXPECT_EQ(importMeshFile(dir.write("link.dae", colladaTriangle()), "link").mesh.vertices.size(),
            3u);
  const std::string texture =
      R"(<library_images><image id="i"><init_from>../textures/secret.png</init_from></image>
         </library_images>)";
  const ImportedMesh with_image =
      importMesh(bytesOf(colladaTriangle(texture)), MeshFormat::kDae, "link");
  EXPECT_EQ(with_image.mesh.triangleCount(), 1u);  // an unused image is not opened
}

TEST(MeshImportRejects, GarbageInEveryFormat) {
  const std::string garbage = "\x01\x02 this is not a mesh \xff\xfe";
  for (MeshFormat f : {MeshFormat::kStl, MeshFormat::kObj, MeshFormat::kPly, MeshFormat::kGltf,
                       MeshFormat::kGlb, MeshFormat::kDae}) {
    const MeshError e = importError(garbage, f);
    EXPECT_TRUE(e.kind() == Kind::kParseFailed || e.kind() == Kind::kEmpty)
        << meshFormatName(f) << ": " << e.what();
    // The random in-memory name never leaks into messages.
    EXPECT_EQ(std::string(e.what()).find("cast-input-"), std::string::npos) << e.what();
  }
}

TEST(MeshImportRejects, ScaleMustBeFinitePositive) {
  ImportOptions options;
  options.scale = 0.0;
  EXPECT_THROW(importMesh(bytesOf(kCubeObj), MeshFormat::kObj, "part", options),
               std::invalid_argument);
  options.scale = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(importMesh(bytesOf(kCubeObj), MeshFormat::kObj, "part", options),
               std::invalid_argument);
}

}  // namespace
}  // namespace cast::geometry
