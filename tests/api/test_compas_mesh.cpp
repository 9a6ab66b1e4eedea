// Mesh values of API.md: COMPAS Mesh and Box in both envelopes and bare, COMPAS Frames, and
// embedded files in base64; every bad input with its error code and exact JSON pointer.

#include "cast/api/api_error.hpp"
#include "cast/api/base64.hpp"
#include "cast/api/compas_mesh.hpp"
#include "support/mesh_fixtures.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <limits>
#include <numbers>
#include <string>

namespace cast::api {
namespace {

using nlohmann::json;

// A unit square (quad, keys 0-3) and a convex pentagon (keys 4-8) in z = 1, with the
// attributes COMPAS writes besides the geometry.
json slabVertices() {
  return {{"0", {{"x", 0.0}, {"y", 0.0}, {"z", 1.0}}},
          {"1", {{"x", 1.0}, {"y", 0.0}, {"z", 1.0}}},
          {"2", {{"x", 1.0}, {"y", 1.0}, {"z", 1.0}, {"is_support", true}}},
          {"3", {{"x", 0.0}, {"y", 1.0}, {"z", 1.0}}},
          {"4", {{"x", 3.0}, {"y", 0.0}, {"z", 1.0}}},
          {"5", {{"x", 4.0}, {"y", 0.0}, {"z", 1.0}}},
          {"6", {{"x", 4.5}, {"y", 1.0}, {"z", 1.0}}},
          {"7", {{"x", 3.5}, {"y", 2.0}, {"z", 1.0}}},
          {"8", {{"x", 2.5}, {"y", 1.0}, {"z", 1.0}}}};
}

json slabFaces() {
  return {{"0", {0, 1, 2, 3}}, {"1", {4, 5, 6, 7, 8}}};
}

// Shoelace areas: 1 for the square, 2.5 for the pentagon.
constexpr double kSlabArea = 1.0 + 2.5;

json compas2Data() {
  return {{"attributes", {{"name", "slab"}}},
          {"default_vertex_attributes", {{"x", 0.0}, {"y", 0.0}, {"z", 0.0}}},
          {"default_edge_attributes", json::object()},
          {"default_face_attributes", json::object()},
          {"vertex", slabVertices()},
          {"face", slabFaces()},
          {"facedata", {{"0", {{"color", "red"}}}, {"1", json::object()}}},
          {"edgedata", json::object()},
          {"max_vertex", 8},
          {"max_face", 1}};
}

json compas1Data() {
  return {{"attributes", {{"name", "slab"}}},
          {"dva", {{"x", 0.0}, {"y", 0.0}, {"z", 0.0}}},
          {"dea", json::object()},
          {"dfa", json::object()},
          {"vertex", slabVertices()},
          {"face", slabFaces()},
          {"facedata", json::object()},
          {"edgedata", json::object()},
          {"max_vertex", 8},
          {"max_face", 1}};
}

json compas2Mesh() {
  return {{"dtype", "compas.datastructures/Mesh"},
          {"data", compas2Data()},
          {"guid", "6c1e4f8a-3c9f-4a57-9b3e-6a1f0a2f9d11"}};
}

json compas1Mesh() {
  return {{"dtype", "compas.datastructures/Mesh"}, {"value", compas1Data()}};
}

json frame(const json& point, const json& xaxis, const json& yaxis) {
  return {{"point", point}, {"xaxis", xaxis}, {"yaxis", yaxis}};
}

geometry::ImportedMesh decode(const json& value, const geometry::ImportOptions& options = {}) {
  return meshFromJson(value, "/mesh", "slab", options);
}

struct Expected {
  ErrorCode code;
  std::string path;
  std::string message_part;
};

/// Decoding `value` at "/mesh" throws ApiError with this code, path and message fragment.
void expectError(const json& value, const Expected& expected,
                 const geometry::ImportOptions& options = {}) {
  try {
    decode(value, options);
    ADD_FAILURE() << "accepted: " << value.dump().substr(0, 200);
  } catch (const ApiError& e) {
    EXPECT_STREQ(errorName(e.code()), errorName(expected.code)) << e.what();
    EXPECT_EQ(e.path(), expected.path) << e.what();
    EXPECT_NE(e.detail().find(expected.message_part), std::string::npos)
        << "message: " << e.detail() << "\nexpected to contain: " << expected.message_part;
  }
}

double signedVolume(const geometry::TriangleMesh& mesh) {
  double volume = 0.0;
  for (const auto& t : mesh.triangles) {
    volume += mesh.vertices[t[0]].dot(mesh.vertices[t[1]].cross(mesh.vertices[t[2]])) / 6.0;
  }
  return volume;
}

// ---------------------------------------------------------------------------------------------
// COMPAS Mesh

TEST(CompasMesh, BothEnvelopesAndBareDataGiveTheSameTriangles) {
  const geometry::ImportedMesh two = decode(compas2Mesh());
  EXPECT_EQ(two.mesh.triangleCount(), 2u + 3u);  // quad -> 2, pentagon -> 3 (fan)
  EXPECT_EQ(two.mesh.vertices.size(), 9u);
  EXPECT_NEAR(geometry::surfaceArea(two.mesh), kSlabArea, 1e-12);
  EXPECT_EQ(two.cleanup.degenerate_dropped, 0u);
  // Counter-clockwise faces seen from +z stay so.
  for (std::size_t t = 0; t < two.mesh.triangleCount(); ++t) {
    const auto& tri = two.mesh.triangles[t];
    const Eigen::Vector3d n = (two.mesh.vertices[tri[1]] - two.mesh.vertices[tri[0]])
                                  .cross(two.mesh.vertices[tri[2]] - two.mesh.vertices[tri[0]]);
    EXPECT_GT(n.z(), 0.0) << "triangle " << t;
  }

  const geometry::ImportedMesh one = decode(compas1Mesh());
  const geometry::ImportedMesh bare = decode(compas2Data());
  for (const geometry::ImportedMesh* other : {&one, &bare}) {
    EXPECT_EQ(other->mesh.triangles, two.mesh.triangles);
    EXPECT_EQ(other->mesh.vertices, two.mesh.vertices);
  }
}

TEST(CompasMesh, SparseKeysInNumericOrder) {
  // After deletions COMPAS keys have gaps; "10" sorts before "2" as a string.
  const json mesh = {{"vertex",
                      {{"2", {{"x", 0}, {"y", 0}, {"z", 0}}},
                       {"10", {{"x", 2}, {"y", 0}, {"z", 0}}},
                       {"7", {{"x", 0}, {"y", 3}, {"z", 0}}}}},
                     {"face", {{"4", {2, 10, 7}}}}};
  const geometry::ImportedMesh m = decode(mesh);
  ASSERT_EQ(m.mesh.triangleCount(), 1u);
  EXPECT_NEAR(geometry::surfaceArea(m.mesh), 3.0, 1e-12);
  EXPECT_EQ(m.mesh.vertices[1], Eigen::Vector3d(0, 3, 0));  // key 7 is the second key
}

TEST(CompasMesh, MissingCoordinatesFallBackToTheVertexDefaults) {
  // mesh.add_vertex(x=1, y=0) stores no "z": COMPAS reads it from the defaults.
  json data = compas2Data();
  data["vertex"]["0"].erase("z");
  data["default_vertex_attributes"]["z"] = 1.0;
  EXPECT_NEAR(geometry::surfaceArea(decode(data).mesh), kSlabArea, 1e-12);

  json one = compas1Data();
  one["vertex"]["0"].erase("z");
  one["dva"]["z"] = 1.0;
  EXPECT_NEAR(geometry::surfaceArea(decode(one).mesh), kSlabArea, 1e-12);

  data.erase("default_vertex_attributes");
  expectError(data, {ErrorCode::kInvalidRequest, "/mesh/vertex/0/z", "required: a number"});
}

TEST(CompasMesh, UnitScale) {
  geometry::ImportOptions mm;
  mm.scale = 0.001;
  const geometry::ImportedMesh m = decode(compas2Mesh(), mm);
  EXPECT_NEAR(geometry::surfaceArea(m.mesh), kSlabArea * 1e-6, 1e-15);
  EXPECT_TRUE(geometry::bounds(m.mesh).max().isApprox(Eigen::Vector3d(0.0045, 0.002, 0.001)));
}

TEST(CompasMesh, ShapeErrorsAreInvalidRequestAtTheField) {
  json m = compas2Mesh();
  m["data"]["vertex"]["3"]["y"] = "one";
  expectError(
      m, {ErrorCode::kInvalidRequest, "/mesh/data/vertex/3/y", "expected a number, got string"});

  m = compas2Mesh();
  m["data"]["vertex"]["3"] = json::array({0, 1, 1});
  expectError(m, {ErrorCode::kInvalidRequest, "/mesh/data/vertex/3", "expected an object"});

  for (const std::string key : {"a", "-1", "01", " 1", "1.0", "99999999999"}) {
    m = compas2Mesh();
    m["data"]["vertex"][key] = {{"x", 0}, {"y", 0}, {"z", 0}};
    expectError(m, {ErrorCode::kInvalidRequest, "/mesh/data/vertex/" + key,
                    "expected an integer vertex key"});
  }
  m = compas2Mesh();
  m["data"]["vertex"]["a/b~c"] = {{"x", 0}, {"y", 0}, {"z", 0}};  // escaped in the pointer
  expectError(m, {ErrorCode::kInvalidRequest, "/mesh/data/vertex/a~1b~0c", "integer vertex key"});

  m = compas2Mesh();
  m["data"]["face"]["x"] = {0, 1, 2};
  expectError(m, {ErrorCode::kInvalidRequest, "/mesh/data/face/x", "expected an integer face key"});

  m = compas2Mesh();
  m["data"]["face"]["0"] = {{"a", 1}};
  expectError(m, {ErrorCode::kInvalidRequest, "/mesh/data/face/0", "expected an array"});

  m = compas2Mesh();
  m["data"]["face"]["0"] = {0, "1", 2};
  expectError(m, {ErrorCode::kInvalidRequest, "/mesh/data/face/0/1", "expected a vertex key"});
  m["data"]["face"]["0"] = {0, 1.5, 2};
  expectError(m, {ErrorCode::kInvalidRequest, "/mesh/data/face/0/1", "got a fraction"});

  m = compas2Mesh();
  m["data"].erase("vertex");
  expectError(m, {ErrorCode::kInvalidRequest, "/mesh/data/vertex", "required"});
  m = compas2Mesh();
  m["data"]["face"] = json::array();
  expectError(m, {ErrorCode::kInvalidRequest, "/mesh/data/face", "got array"});

  expectError(json::array({1, 2, 3}), {ErrorCode::kInvalidRequest, "/mesh", "expected a mesh"});
  expectError({{"something", 1}}, {ErrorCode::kInvalidRequest, "/mesh", "expected a mesh"});

  m = compas2Mesh();
  m["dtype"] = "compas.datastructures/Network";
  expectError(m, {ErrorCode::kInvalidRequest, "/mesh/dtype",
                  "expected \"compas.datastructures/Mesh\" or \"compas.geometry/Box\", got "
                  "\"compas.datastructures/Network\""});
  m["dtype"] = 3;
  expectError(m, {ErrorCode::kInvalidRequest, "/mesh/dtype", "expected a string"});

  m = compas2Mesh();
  m.erase("data");
  expectError(m, {ErrorCode::kInvalidRequest, "/mesh", "expected \"data\" (compas 2.x)"});
  m["value"] = json::array();
  expectError(m, {ErrorCode::kInvalidRequest, "/mesh/value", "expected an object"});
}

TEST(CompasMesh, ContentErrorsAreInvalidMesh) {
  json m = compas2Mesh();
  m["data"]["face"]["1"] = {4, 5, 9};  // no vertex 9
  expectError(m, {ErrorCode::kInvalidMesh, "/mesh/data/face/1/2",
                  "mesh 'slab': face 1 refers to vertex 9, which is not in \"vertex\""});
  m["data"]["face"]["1"] = {4, -5, 6};
  expectError(m, {ErrorCode::kInvalidMesh, "/mesh/data/face/1/1", "refers to vertex -5"});

  m = compas2Mesh();
  m["data"]["face"]["1"] = {4, 5};
  expectError(m, {ErrorCode::kInvalidMesh, "/mesh/data/face/1",
                  "mesh 'slab': face 1 has 2 vertices, expected at least 3"});

  m = compas2Mesh();
  m["data"]["face"] = json::object();
  expectError(m, {ErrorCode::kInvalidMesh, "/mesh/data", "mesh 'slab': has no triangles"});

  m = compas2Mesh();
  m["data"]["face"] = {{"0", {0, 1, 1}}};  // zero area only
  expectError(m, {ErrorCode::kInvalidMesh, "/mesh/data", "no triangles with non-zero area"});

  m = compas2Mesh();
  m["data"]["vertex"]["2"]["x"] = std::numeric_limits<double>::quiet_NaN();  // not from a parser
  expectError(m, {ErrorCode::kInvalidMesh, "/mesh/data/vertex/2/x",
                  "mesh 'slab': vertex 2 has a non-finite coordinate"});

  geometry::ImportOptions four;
  four.limits.max_triangles = 4;
  expectError(compas2Mesh(),
              {ErrorCode::kInvalidMesh, "/mesh/data/face/1", "more than 4 triangles"}, four);
}

// ---------------------------------------------------------------------------------------------
// COMPAS Frame and Box

TEST(CompasFrame, OrthonormalizesAndAcceptsEveryEnvelope) {
  const json bare = frame({1, 2, 3}, {2, 0, 0}, {1, 1, 0});  // y not orthogonal to x
  for (const json& value : {bare, json{{"dtype", "compas.geometry/Frame"}, {"data", bare}},
                            json{{"dtype", "compas.geometry/Frame"}, {"value", bare}}}) {
    const Eigen::Isometry3d X = compasFrameFromJson(value, "/frame");
    EXPECT_TRUE(X.linear().isApprox(Eigen::Matrix3d::Identity(), 1e-15));
    EXPECT_EQ(X.translation(), Eigen::Vector3d(1, 2, 3));
  }
  const Eigen::Isometry3d X = compasFrameFromJson(frame({0, 0, 0}, {0, 1, 0}, {-1, 0, 0}), "/f");
  EXPECT_TRUE(X.linear().col(2).isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_NEAR(X.linear().determinant(), 1.0, 1e-15);
}

// A COMPAS Transformation (row-major, translation in the last column) is a frame too.
json transformation(const Eigen::Isometry3d& X) {
  json rows = json::array();
  for (int r = 0; r < 4; ++r) {
    json row = json::array();
    for (int c = 0; c < 4; ++c) row.push_back(X.matrix()(r, c));
    rows.push_back(row);
  }
  return {{"matrix", rows}};
}

TEST(CompasFrame, AcceptsARigidTransformationInEveryEnvelope) {
  Eigen::Isometry3d X_expected = Eigen::Isometry3d::Identity();
  X_expected.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  X_expected.translation() = Eigen::Vector3d(0.5, -1.0, 2.0);
  const json bare = transformation(X_expected);
  for (const json& value :
       {bare, json{{"dtype", "compas.geometry/Transformation"}, {"data", bare}},
        json{{"dtype", "compas.geometry/Transformation"}, {"value", bare}}}) {
    const Eigen::Isometry3d X = compasFrameFromJson(value, "/frame");
    EXPECT_TRUE(X.matrix().isApprox(X_expected.matrix(), 1e-12)) << value.dump();
  }
}

TEST(CompasFrame, RefusesTransformationsThatAreNoPose) {
  const auto detail = [](const json& value) {
    try {
      compasFrameFromJson(value, "/goal/frame");
    } catch (const ApiError& e) {
      EXPECT_EQ(e.path().rfind("/goal/frame/data/matrix", 0), 0u) << e.path();
      return e.detail();
    }
    ADD_FAILURE() << "accepted " << value.dump();
    return std::string();
  };
  const auto envelope = [](const json& data) {
    return json{{"dtype", "compas.geometry/Transformation"}, {"data", data}};
  };
  Eigen::Isometry3d scaled = Eigen::Isometry3d::Identity();
  scaled.linear() *= 2.0;
  EXPECT_NE(detail(envelope(transformation(scaled))).find("got scale, shear or a reflection"),
            std::string::npos);
  Eigen::Isometry3d mirrored = Eigen::Isometry3d::Identity();
  mirrored.linear()(2, 2) = -1.0;
  EXPECT_NE(detail(envelope(transformation(mirrored))).find("reflection"), std::string::npos);
  json projective = transformation(Eigen::Isometry3d::Identity());
  projective["matrix"][3][0] = 0.1;
  EXPECT_NE(detail(envelope(projective)).find("the last row must be 0 0 0 1"), std::string::npos);
  EXPECT_NE(detail(envelope({{"matrix", {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}}})).find("4 x 4"),
            std::string::npos);
}

TEST(CompasFrame, AcceptsSubclassesByTheirInheritance) {
  const json data = frame({1, 2, 3}, {1, 0, 0}, {0, 1, 0});
  const json subclass = {{"dtype", "my_tools/TimberFrame"},
                         {"inheritance", {"compas.geometry/Frame", "compas.data/Data"}},
                         {"data", data}};
  EXPECT_EQ(compasFrameFromJson(subclass, "/f").translation(), Eigen::Vector3d(1, 2, 3));
  const json unrelated = {{"dtype", "my_tools/Beam"}, {"inheritance", {"compas.data/Data"}},
                          {"data", data}};
  try {
    compasFrameFromJson(unrelated, "/f");
    FAIL() << "accepted";
  } catch (const ApiError& e) {
    EXPECT_EQ(e.path(), "/f/dtype");
    EXPECT_NE(e.detail().find("got \"my_tools/Beam\" (a subclass is accepted when its "
                              "\"inheritance\" names one)"),
              std::string::npos)
        << e.detail();
  }
}

TEST(CompasFrame, BadFrames) {
  const auto expectFrameError = [](const json& value, const std::string& path,
                                   const std::string& part) {
    try {
      compasFrameFromJson(value, "/objects/0/frame");
      ADD_FAILURE() << "accepted " << value.dump();
    } catch (const ApiError& e) {
      EXPECT_STREQ(errorName(e.code()), "INVALID_REQUEST");
      EXPECT_EQ(e.path(), path) << e.what();
      EXPECT_NE(e.detail().find(part), std::string::npos) << e.detail();
    }
  };
  expectFrameError(frame({0, 0, 0}, {0, 0, 0}, {0, 1, 0}), "/objects/0/frame/xaxis",
                   "expected a non-zero vector");
  expectFrameError(frame({0, 0, 0}, {1, 0, 0}, {0, 0, 0}), "/objects/0/frame/yaxis",
                   "expected a non-zero vector");
  expectFrameError(frame({0, 0, 0}, {1, 0, 0}, {-3, 0, 0}), "/objects/0/frame/yaxis",
                   "not parallel to xaxis");
  expectFrameError(frame({0, "a", 0}, {1, 0, 0}, {0, 1, 0}), "/objects/0/frame/point/1",
                   "expected a number");
  expectFrameError(frame({0, 0}, {1, 0, 0}, {0, 1, 0}), "/objects/0/frame/point",
                   "expected 3 numbers [x, y, z], got 2");
  expectFrameError({{"point", {0, 0, 0}}, {"xaxis", {1, 0, 0}}}, "/objects/0/frame/yaxis",
                   "required");
  expectFrameError(
      {{"dtype", "compas.geometry/Plane"}, {"data", frame({0, 0, 0}, {1, 0, 0}, {0, 1, 0})}},
      "/objects/0/frame/dtype", "expected \"compas.geometry/Frame\"");
  expectFrameError(
      {{"dtype", "compas.geometry/Frame"},
       {"data", frame({0, 0, 0}, {1, 0, std::numeric_limits<double>::infinity()}, {0, 1, 0})}},
      "/objects/0/frame/data/xaxis/2", "expected a finite number");
  expectFrameError("frame", "/objects/0/frame", "expected a COMPAS Frame");
}

TEST(CompasBox, TwelveTrianglesPlacedByItsFrameInBothEnvelopes) {
  // Rotated a quarter turn about z: x extent is ysize, y extent is xsize; centred on point.
  const json box_frame = frame({1, 2, 3}, {0, 1, 0}, {-1, 0, 0});
  const json data = {{"frame", box_frame}, {"xsize", 2}, {"ysize", 4}, {"zsize", 6}};
  const json frame1 = {{"dtype", "compas.geometry/Frame"}, {"value", box_frame}};
  const json data1 = {{"frame", frame1}, {"xsize", 2}, {"ysize", 4}, {"zsize", 6}};
  for (const json& box : {json{{"dtype", "compas.geometry/Box"}, {"data", data}},
                          json{{"dtype", "compas.geometry/Box"}, {"value", data1}}, data}) {
    const geometry::ImportedMesh m = decode(box);
    ASSERT_EQ(m.mesh.triangleCount(), 12u) << box.dump();
    const Eigen::AlignedBox3d b = geometry::bounds(m.mesh);
    EXPECT_TRUE(b.min().isApprox(Eigen::Vector3d(-1, 1, 0))) << b.min().transpose();
    EXPECT_TRUE(b.max().isApprox(Eigen::Vector3d(3, 3, 6))) << b.max().transpose();
    EXPECT_NEAR(signedVolume(m.mesh), 48.0, 1e-9);  // outward
  }
  geometry::ImportOptions mm;
  mm.scale = 0.001;
  const geometry::ImportedMesh m = decode({{"dtype", "compas.geometry/Box"}, {"data", data}}, mm);
  EXPECT_TRUE(geometry::bounds(m.mesh).max().isApprox(Eigen::Vector3d(0.003, 0.003, 0.006)));
}

TEST(CompasBox, BadBoxes) {
  const json good_frame = frame({0, 0, 0}, {1, 0, 0}, {0, 1, 0});
  const auto box = [&](const json& data) {
    return json{{"dtype", "compas.geometry/Box"}, {"data", data}};
  };
  expectError(box({{"frame", good_frame}, {"xsize", -1}, {"ysize", 1}, {"zsize", 1}}),
              {ErrorCode::kInvalidMesh, "/mesh/data/xsize",
               "mesh 'slab': box xsize must be finite and positive, got -1"});
  expectError(box({{"frame", good_frame}, {"xsize", 1}, {"ysize", 0}, {"zsize", 1}}),
              {ErrorCode::kInvalidMesh, "/mesh/data/ysize", "must be finite and positive"});
  expectError(box({{"frame", good_frame}, {"xsize", 1}, {"ysize", 1}, {"zsize", "2"}}),
              {ErrorCode::kInvalidRequest, "/mesh/data/zsize", "expected a positive number"});
  expectError(box({{"frame", good_frame}, {"xsize", 1}, {"ysize", 1}}),
              {ErrorCode::kInvalidRequest, "/mesh/data/zsize", "required"});
  expectError(box({{"xsize", 1}, {"ysize", 1}, {"zsize", 1}}),
              {ErrorCode::kInvalidRequest, "/mesh/data/frame", "required: a COMPAS Frame"});
  expectError(box({{"frame", frame({0, 0, 0}, {1, 0, 0}, {2, 0, 0})},
                   {"xsize", 1},
                   {"ysize", 1},
                   {"zsize", 1}}),
              {ErrorCode::kInvalidRequest, "/mesh/data/frame/yaxis", "not parallel"});
}

// ---------------------------------------------------------------------------------------------
// Embedded files

json embedded(const std::string& format, std::span<const std::byte> bytes) {
  return {{"format", format}, {"data_base64", testing::base64Encode(bytes)}};
}

TEST(EmbeddedMesh, Base64FilesOfEachFormat) {
  const testing::Triangle a = {Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(1000, 0, 0),
                               Eigen::Vector3f(0, 1000, 0)};
  geometry::ImportOptions mm;
  mm.scale = 0.001;
  const geometry::ImportedMesh stl = decode(embedded("stl", testing::binaryStl({a})), mm);
  EXPECT_EQ(stl.mesh.triangleCount(), 1u);
  EXPECT_NEAR(geometry::surfaceArea(stl.mesh), 0.5, 1e-12);

  const geometry::ImportedMesh obj =
      decode(embedded("obj", testing::bytesOf("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")));
  EXPECT_EQ(obj.mesh.triangleCount(), 2u);

  const geometry::ImportedMesh glb = decode(
      embedded("glb", testing::glb(testing::gltfSquareJson(""), testing::gltfSquareBuffer())));
  EXPECT_EQ(glb.mesh.triangleCount(), 2u);
}

TEST(EmbeddedMesh, BadRequests) {
  const std::vector<std::byte> obj = testing::bytesOf("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n");
  json m = embedded("fbx", obj);
  expectError(m, {ErrorCode::kInvalidRequest, "/mesh/format",
                  "expected one of \"stl\", \"obj\", \"ply\", \"gltf\", \"glb\", got \"fbx\""});
  m["format"] = "OBJ";  // names are lower case, as in API.md
  expectError(m, {ErrorCode::kInvalidRequest, "/mesh/format", "got \"OBJ\""});
  m["format"] = 7;
  expectError(m, {ErrorCode::kInvalidRequest, "/mesh/format", "got number"});
  expectError({{"format", "obj"}}, {ErrorCode::kInvalidRequest, "/mesh/data_base64", "required"});
  expectError({{"data_base64", "AAAA"}}, {ErrorCode::kInvalidRequest, "/mesh/format", "required"});
  expectError({{"format", "obj"}, {"data_base64", json::array()}},
              {ErrorCode::kInvalidRequest, "/mesh/data_base64", "got array"});

  const std::string good = testing::base64Encode(obj);
  const auto withText = [](const std::string& text) {
    return json{{"format", "obj"}, {"data_base64", text}};
  };
  expectError(withText(good.substr(0, 8) + "#" + good.substr(9)),
              {ErrorCode::kInvalidRequest, "/mesh/data_base64",
               "invalid base64: character '#' at offset 8"});
  expectError(withText(good.substr(0, 4) + "\n" + good.substr(4, good.size() - 5)),
              {ErrorCode::kInvalidRequest, "/mesh/data_base64", "byte 0x0a at offset 4"});
  expectError(withText(good.substr(0, 4) + "-_AA" + good.substr(8)),  // base64url alphabet
              {ErrorCode::kInvalidRequest, "/mesh/data_base64", "character '-' at offset 4"});
  expectError(withText("QUJD"
                       "RA"),  // padding left out
              {ErrorCode::kInvalidRequest, "/mesh/data_base64", "not a multiple of 4"});
  expectError(withText("QU=D"), {ErrorCode::kInvalidRequest, "/mesh/data_base64",
                                 "character '=' at offset 2 (padding is only allowed at the end)"});
  expectError(withText("QR=="),
              {ErrorCode::kInvalidRequest, "/mesh/data_base64", "non-zero padding bits"});
}

TEST(EmbeddedMesh, FileContentErrorsAreInvalidMesh) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  expectError(
      embedded("stl", testing::binaryStl({{Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(1, nan, 0),
                                           Eigen::Vector3f(0, 1, 0)}})),
      {ErrorCode::kInvalidMesh, "/mesh/data_base64",
       "mesh 'slab': vertex 1 has a non-finite coordinate"});
  expectError(embedded("obj", testing::bytesOf("mtllib /etc/passwd\nv 0 0 0\nv 1 0 0\nv 1 1 "
                                               "0\nf 1 2 3\n")),
              {ErrorCode::kInvalidMesh, "/mesh/data_base64",
               "mesh 'slab': refers to external file '/etc/passwd'"});
  expectError(embedded("ply", testing::bytesOf("v 0 0 0\n")),
              {ErrorCode::kInvalidMesh, "/mesh/data_base64", "not a valid PLY file"});
  expectError(embedded("obj", {}), {ErrorCode::kInvalidMesh, "/mesh/data_base64", "empty"});

  geometry::ImportOptions small;
  small.max_bytes = 10;
  expectError(embedded("obj", testing::bytesOf("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n")),
              {ErrorCode::kInvalidMesh, "/mesh/data_base64",
               "mesh 'slab': 32 bytes exceed the limit of 10 bytes"},
              small);
}

TEST(Base64, DecodesStandardBase64Exactly) {
  const auto text = [](const std::vector<std::byte>& bytes) { return testing::textOf(bytes); };
  EXPECT_EQ(text(decodeBase64("", "/d")), "");
  EXPECT_EQ(text(decodeBase64("QQ==", "/d")), "A");
  EXPECT_EQ(text(decodeBase64("QUI=", "/d")), "AB");
  EXPECT_EQ(text(decodeBase64("QUJD", "/d")), "ABC");
  EXPECT_EQ(text(decodeBase64("QUJDRA==", "/d")), "ABCD");
  EXPECT_EQ(base64DecodedSize("QUJDRA=="), 4u);
  std::vector<std::byte> all;
  for (int i = 0; i < 256; ++i) all.push_back(static_cast<std::byte>(i));
  EXPECT_EQ(decodeBase64(testing::base64Encode(all), "/d"), all);
  EXPECT_EQ(base64DecodedSize(testing::base64Encode(all)), 256u);
}

}  // namespace
}  // namespace cast::api
