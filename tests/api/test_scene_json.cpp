// Scenes from JSON: frames, units, the field box, and every malformed input by its JSON pointer.

#include "api_error_of.hpp"
#include "cast/api/api_error.hpp"
#include "cast/api/json_parse.hpp"
#include "cast/api/scene_json.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace cast::api {
namespace {

nlohmann::json box(double x, double y, double z) {
  return {{"dtype", "compas.geometry/Box"},
          {"data",
           {{"frame", {{"point", {0, 0, 0}}, {"xaxis", {1, 0, 0}}, {"yaxis", {0, 1, 0}}}},
            {"xsize", x},
            {"ysize", y},
            {"zsize", z}}}};
}

nlohmann::json frame(double x, double y, double z) {
  return {{"point", {x, y, z}}, {"xaxis", {0, 1, 0}}, {"yaxis", {-1, 0, 0}}};  // yaw 90 degrees
}

nlohmann::json validScene() {
  return {{"robot", "bar_lab"},
          {"objects",
           {{{"id", "beam"}, {"mesh", box(1.2, 0.14, 0.09)}, {"frame", frame(6.5, 3.65, 1.5)}},
            {{"id", "post"}, {"mesh", box(0.09, 0.09, 0.6)}}}},
          {"field", {{"cell_m", 0.05}, {"min", {5, 2, 0}}, {"max", {8, 5, 2}}}}};
}

ApiError rejected(const nlohmann::json& scene) {
  return testing::apiErrorOf([&] { sceneFromJson(scene); });
}

TEST(SceneJson, PlacesObjectsByTheirFrames) {
  const Scene scene = sceneFromJson(validScene());
  EXPECT_EQ(scene.robot, "bar_lab");
  ASSERT_EQ(scene.objects.size(), 2u);
  const Eigen::AlignedBox3d beam = geometry::bounds(scene.objects[0].mesh_W);
  // Yawed 90 degrees: the 1.2 m length now runs along y.
  EXPECT_TRUE(beam.min().isApprox(Eigen::Vector3d(6.5 - 0.07, 3.65 - 0.6, 1.5 - 0.045)));
  EXPECT_TRUE(beam.max().isApprox(Eigen::Vector3d(6.5 + 0.07, 3.65 + 0.6, 1.5 + 0.045)));
  EXPECT_DOUBLE_EQ(scene.field.cell_m, 0.05);
  ASSERT_TRUE(scene.field.region.has_value());
  EXPECT_EQ(scene.field.region->max(), Eigen::Vector3d(8, 5, 2));
  EXPECT_EQ(scene.fieldObjects().size(), 2u);
}

TEST(SceneJson, MillimetreUnitsScaleMeshesFramesAndTheFieldRegion) {
  nlohmann::json scene = validScene();
  scene["units"] = "mm";
  scene["objects"][0]["mesh"] = box(1200, 140, 90);
  scene["objects"][0]["frame"] = frame(6500, 3650, 1500);
  scene["field"]["min"] = {5000, 2000, 0};
  scene["field"]["max"] = {8000, 5000, 2000};
  const Scene decoded = sceneFromJson(scene);
  const Eigen::AlignedBox3d beam = geometry::bounds(decoded.objects[0].mesh_W);
  EXPECT_TRUE(beam.max().isApprox(Eigen::Vector3d(6.5 + 0.07, 3.65 + 0.6, 1.5 + 0.045)));
  ASSERT_TRUE(decoded.field.region.has_value());
  EXPECT_TRUE(decoded.field.region->min().isApprox(Eigen::Vector3d(5, 2, 0)));
  EXPECT_TRUE(decoded.field.region->max().isApprox(Eigen::Vector3d(8, 5, 2)));
  // cell_m and max_distance_m say their unit in their names.
  EXPECT_DOUBLE_EQ(decoded.field.cell_m, 0.05);
}

TEST(SceneJson, ARegionInMillimetresWithoutTheUnitsSaysSo) {
  nlohmann::json scene = validScene();
  scene["field"]["min"] = {5000, 2000, 0};
  scene["field"]["max"] = {8000, 5000, 2000};
  const ApiError e = rejected(scene);
  EXPECT_EQ(e.path(), "/field/min");
  EXPECT_EQ(e.detail(), "beyond the world bound of 1000 m (millimetres? set \"units\": \"mm\": "
                        "it applies to the region too)");
}

TEST(SceneJson, MalformedScenesNameTheField) {
  struct Case {
    const char* what;
    nlohmann::json scene;
    const char* path;
    const char* message;
  };
  std::vector<Case> cases;
  auto with = [](auto change) {
    nlohmann::json s = validScene();
    change(s);
    return s;
  };
  cases.push_back({"not an object", nlohmann::json::array(), "", "expected a scene object"});
  cases.push_back({"no objects", with([](auto& s) { s.erase("objects"); }), "/objects",
                   "missing (a list of objects)"});
  cases.push_back({"duplicate id", with([](auto& s) { s["objects"][1]["id"] = "beam"; }),
                   "/objects/1/id", "duplicate object id 'beam'"});
  cases.push_back({"empty id", with([](auto& s) { s["objects"][0]["id"] = ""; }), "/objects/0/id",
                   "expected a non-empty string id"});
  cases.push_back({"no mesh", with([](auto& s) { s["objects"][1].erase("mesh"); }),
                   "/objects/1/mesh", "missing"});
  cases.push_back({"bad units", with([](auto& s) { s["units"] = "inch"; }), "/units",
                   "expected \"m\" or \"mm\""});
  cases.push_back({"bad cell", with([](auto& s) { s["field"]["cell_m"] = -1; }), "/field/cell_m",
                   "expected a positive number, got -1"});
  cases.push_back({"min without max", with([](auto& s) { s["field"].erase("max"); }), "/field/max",
                   "min and max are given together"});
  cases.push_back({"inverted box", with([](auto& s) {
                     s["field"]["max"] = {8, 1, 2};
                   }),
                   "/field/max", "expected max > min in x, y and z"});
  cases.push_back({"short point", with([](auto& s) {
                     s["field"]["min"] = {1, 2};
                   }),
                   "/field/min", "expected [x, y, z]"});
  cases.push_back({"robot not a string", with([](auto& s) { s["robot"] = 7; }), "/robot",
                   "expected a robot id"});
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    const ApiError e = rejected(c.scene);
    EXPECT_EQ(e.code(), ErrorCode::kInvalidRequest);
    EXPECT_EQ(e.path(), c.path);
    EXPECT_EQ(e.detail(), c.message);
  }
}

TEST(SceneJson, UnknownFieldsAreRefusedWhereverTheyAre) {
  nlohmann::json scene = validScene();
  scene["colour"] = "red";
  ApiError e = rejected(scene);
  EXPECT_EQ(e.code(), ErrorCode::kInvalidRequest);
  EXPECT_EQ(e.path(), "/colour");
  EXPECT_EQ(e.detail(), "unknown field 'colour' (expected one of: robot, units, field, objects)");

  scene = validScene();
  scene["objects"][1]["fram"] = frame(1, 2, 3);  // a typo: the object would sit at the origin
  e = rejected(scene);
  EXPECT_EQ(e.path(), "/objects/1/fram");

  scene = validScene();
  scene["field"]["cell"] = 0.01;
  e = rejected(scene);
  EXPECT_EQ(e.path(), "/field/cell");
  // A caller that reads more fields itself names them.
  scene = validScene();
  scene["steps"] = nlohmann::json::array();
  EXPECT_NO_THROW(sceneFromJson(scene, "", {}, {"steps"}));
}

TEST(SceneJson, ObjectIdsAreUrlPathSegments) {
  for (const std::string& bad :
       std::vector<std::string>{"a/b", "/", "tab\there", std::string(257, 'x')}) {
    nlohmann::json scene = validScene();
    scene["objects"][0]["id"] = bad;
    const ApiError e = rejected(scene);
    EXPECT_EQ(e.code(), ErrorCode::kInvalidRequest) << bad;
    EXPECT_EQ(e.path(), "/objects/0/id") << bad;
  }
  nlohmann::json scene = validScene();
  scene["objects"][0]["id"] = "beam #1 (oak), 1.2 m";
  EXPECT_EQ(sceneFromJson(scene).objects[0].id, "beam #1 (oak), 1.2 m");
}

TEST(SceneJson, MeshContentErrorsAreInvalidMesh) {
  nlohmann::json scene = validScene();
  scene["objects"][1]["mesh"] = box(0.09, 0.0, 0.6);
  const ApiError e = rejected(scene);
  EXPECT_EQ(e.code(), ErrorCode::kInvalidMesh);
  EXPECT_EQ(e.path().rfind("/objects/1/mesh", 0), 0u) << e.path();
}

TEST(SceneJson, GeometryBeyondTheWorldBoundIsRefused) {
  // A box 1e12 m long across the cell (it once went unseen by the field and the certificate).
  nlohmann::json scene = validScene();
  scene["objects"][1]["mesh"] = box(1e12, 0.2, 0.2);
  ApiError e = rejected(scene);
  EXPECT_EQ(e.code(), ErrorCode::kInvalidMesh);
  EXPECT_EQ(e.path(), "/objects/1/mesh/data");
  EXPECT_NE(e.detail().find("within 1000 m (the world bound)"), std::string::npos) << e.detail();
  EXPECT_NE(e.detail().find("mesh 'post'"), std::string::npos) << e.detail();
  // A small box placed 2 km away: refused at its frame.
  scene = validScene();
  scene["objects"][0]["frame"] = frame(2000, 3.65, 1.5);
  e = rejected(scene);
  EXPECT_EQ(e.code(), ErrorCode::kInvalidMesh);
  EXPECT_EQ(e.path(), "/objects/0/frame");
  EXPECT_NE(e.detail().find("once placed"), std::string::npos) << e.detail();
  // Millimetres are scaled before the bound: a 2 km box in mm is 2 m.
  scene = validScene();
  scene["units"] = "mm";
  scene["objects"][0]["mesh"] = box(2000, 140, 90);
  scene["objects"][0]["frame"] = frame(6500, 3650, 1500);
  scene["objects"][1]["mesh"] = box(90, 90, 600);
  EXPECT_NO_THROW(sceneFromJson(scene));
}

TEST(ParseJson, RejectsMalformedAndDeepInput) {
  EXPECT_EQ(parseJson("{\"a\": [1, 2]}").at("a").size(), 2u);
  try {
    parseJson("{\"a\": [1, 2}");
    FAIL();
  } catch (const ApiError& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidRequest);
    EXPECT_NE(e.detail().find("malformed JSON at byte 12"), std::string::npos) << e.detail();
  }
  const std::string deep = std::string(100, '[') + std::string(100, ']');
  try {
    parseJson(deep);
    FAIL();
  } catch (const ApiError& e) {
    EXPECT_EQ(e.detail(), "JSON nested deeper than 64 levels");
  }
  EXPECT_NO_THROW(parseJson(std::string(60, '[') + std::string(60, ']')));
  try {
    parseJson("{\"a\": 1e999}");
    FAIL();
  } catch (const ApiError& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidRequest);
    EXPECT_EQ(e.detail(), "malformed JSON: a number is out of range");
  }
}

}  // namespace
}  // namespace cast::api
