// compas_timber's own test model (examples/timber_frame/model.json: 31 beams, 63 joints, mm) read
// as members: exact boxes in metres, joints with their beams and locations; broken models refused
// naming the field. Their build: test_timber_assembly.cpp.

#include "cast/api/api_error.hpp"
#include "cast/api/timber_model.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <set>

namespace cast::api {
namespace {

const std::filesystem::path kModel =
    std::filesystem::path(CAST_SOURCE_DIR) / "examples" / "timber_frame" / "model.json";

nlohmann::json readModel() {
  std::ifstream in(kModel);
  return nlohmann::json::parse(in);
}

// The box's corners in the model frame.
std::vector<Eigen::Vector3d> corners(const TimberBeam& beam) {
  std::vector<Eigen::Vector3d> out;
  for (int c = 0; c < 8; ++c) {
    out.push_back(beam.X_MB * Eigen::Vector3d(((c & 1) ? 0.5 : -0.5) * beam.size.x(),
                                              ((c & 2) ? 0.5 : -0.5) * beam.size.y(),
                                              ((c & 4) ? 0.5 : -0.5) * beam.size.z()));
  }
  return out;
}

TEST(TimberModel, TheTestModelReadsAsItsBeamsAndJoints) {
  if (!std::filesystem::is_regular_file(kModel)) GTEST_SKIP() << "no " << kModel;
  const nlohmann::json json = readModel();
  const TimberModel model = timberModelFromJson(json, 0.001);
  ASSERT_EQ(model.beams.size(), 31u);
  ASSERT_EQ(model.joints.size(), 63u);
  // Sections 60 x 120 and 120 x 120 mm, lengths up to 3.0 m (the window's short pieces are 0.4
  // and 1.0 m), as the file gives them.
  for (const TimberBeam& beam : model.beams) {
    const nlohmann::json& data = json.at("data").at("elements").at(beam.id).at("data");
    EXPECT_DOUBLE_EQ(beam.size.x(), 0.001 * data.at("length").get<double>());
    EXPECT_DOUBLE_EQ(beam.size.y(), 0.001 * data.at("width").get<double>());
    EXPECT_DOUBLE_EQ(beam.size.z(), 0.001 * data.at("height").get<double>());
    EXPECT_GE(beam.size.x(), 0.4);
    EXPECT_LE(beam.size.x(), 3.0 + 1e-9);
    // The frame is the start of the centreline: the box's centre is half a length along x.
    const nlohmann::json& frame = data.at("frame").at("data");
    const Eigen::Vector3d start(frame.at("point")[0].get<double>(),
                                frame.at("point")[1].get<double>(),
                                frame.at("point")[2].get<double>());
    const Eigen::Vector3d x = beam.X_MB.linear().col(0);
    EXPECT_LT((beam.X_MB.translation() - 0.5 * beam.size.x() * x - 0.001 * start).norm(), 1e-9);
  }
  // The whole frame spans 3.0 x 2.0 x 2.0 m (the boxes' sections beyond the centrelines).
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (const TimberBeam& beam : model.beams) {
    for (const Eigen::Vector3d& c : corners(beam)) {
      lo = lo.cwiseMin(c);
      hi = hi.cwiseMax(c);
    }
  }
  const Eigen::Vector3d span = hi - lo;
  EXPECT_NEAR(span.x(), 3.0, 0.13);
  EXPECT_NEAR(span.y(), 2.0, 0.13);
  EXPECT_NEAR(span.z(), 2.0, 0.13);
  // Every joint names two beams of the model and is located (in metres) near both boxes.
  std::size_t t_butt = 0;
  for (const TimberJoint& joint : model.joints) {
    EXPECT_NE(joint.first, joint.second);
    t_butt += joint.kind == "TButtJoint" ? 1 : 0;
    ASSERT_TRUE(joint.location) << joint.id;
    for (std::size_t b : {joint.first, joint.second}) {
      const TimberBeam& beam = model.beams[b];
      const Eigen::Vector3d local = beam.X_MB.inverse() * *joint.location;
      EXPECT_LE((local.cwiseAbs() - 0.5 * beam.size).maxCoeff(), 0.13) << joint.id;
    }
  }
  EXPECT_EQ(t_butt, 42u);
}

TEST(TimberModel, BrokenModelsAreRefusedNamingTheField) {
  const nlohmann::json beam = {
      {"dtype", "compas_timber.elements/Beam"},
      {"data",
       {{"frame", {{"point", {0, 0, 0}}, {"xaxis", {1, 0, 0}}, {"yaxis", {0, 1, 0}}}},
        {"length", 1000.0},
        {"width", 60.0},
        {"height", 120.0}}}};
  auto model = [&](nlohmann::json elements, nlohmann::json joints) {
    return nlohmann::json{{"dtype", "compas_timber.model/TimberModel"},
                          {"data", {{"elements", elements}, {"joints", joints}}}};
  };
  auto refused = [](const nlohmann::json& value, const std::string& path,
                    const std::string& words) {
    try {
      timberModelFromJson(value, 0.001);
      ADD_FAILURE() << "accepted: " << path;
    } catch (const ApiError& e) {
      EXPECT_EQ(e.path(), path) << e.what();
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  refused({{"dtype", "compas.geometry/Box"}, {"data", {}}}, "/dtype", "");
  refused(model("not beams", nlohmann::json::object()), "/data/elements", "expected {guid: Beam}");
  nlohmann::json thin = beam;
  thin["data"]["width"] = 0.0;
  refused(model({{"a", thin}}, nlohmann::json::object()), "/data/elements/a/data/width",
          "positive");
  refused(model({{"a", beam}, {"b", beam}}, {{"j",
                                              {{"dtype", "compas_timber.connections/TButtJoint"},
                                               {"data", {{"element_guids", {"a", "z"}}}}}}}),
          "/data/joints/j/element_guids/1", "beam 'z'");
  const TimberModel joined = timberModelFromJson(
      model({{"a", beam}, {"b", beam}}, {{"j",
                                          {{"dtype", "compas_timber.connections/LButtJoint"},
                                           {"data", {{"element_guids", {"b", "a"}}}}}}}),
      0.001);
  EXPECT_EQ(joined.joints[0].kind, "LButtJoint");
}

}  // namespace
}  // namespace cast::api
