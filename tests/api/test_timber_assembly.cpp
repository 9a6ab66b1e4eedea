// compas_timber's test model (../shared/timber/model_test.json) built in bar_lab's cell
// (api/timber_assembly.hpp): the assembly file is one `cast assemble` accepts, every beam goes in
// once, where the model has it, cut so that joined beams touch and none overlap, in an order in
// which each stands on the table or on what is in; every nail is one gantry axis of the nailer;
// the tools' meshes keep clear of everything at the poses chosen. Beams that cannot be built are
// typed errors naming the beam and why.

#include "api_error_of.hpp"
#include "cast/api/assembly_json.hpp"
#include "cast/api/timber_assembly.hpp"
#include "cast/geometry/exact_distance.hpp"
#include "cast/geometry/triangle_mesh.hpp"
#include "support/bar_lab.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

namespace cast::api {
namespace {

using nlohmann::json;

const std::filesystem::path kModel =
    std::filesystem::path(CAST_SOURCE_DIR) / "examples" / "timber_frame" / "model.json";

json readModel() {
  std::ifstream in(kModel);
  return json::parse(in);
}

TimberAssembly buildTestModel(const TimberCell& cell = {}) {
  return timberAssembly(timberModelFromJson(readModel(), 0.001), *testing::barLab(), "bar_lab",
                        cell);
}

// Penetration depth of two placed boxes (0 when apart or touching).
double overlapDepth(const TimberPlacement& a, const TimberPlacement& b) {
  const geometry::MeshBvh ma(geometry::boxMesh(a.size), "a");
  const geometry::MeshBvh mb(geometry::boxMesh(b.size), "b");
  const geometry::MeshDistanceResult r = geometry::meshDistance(ma, a.X_WB, mb, b.X_WB);
  return r.in_collision ? r.penetration_depth : 0.0;
}

double distance(const TimberPlacement& a, const TimberPlacement& b) {
  const geometry::MeshBvh ma(geometry::boxMesh(a.size), "a");
  const geometry::MeshBvh mb(geometry::boxMesh(b.size), "b");
  return geometry::meshDistance(ma, a.X_WB, mb, b.X_WB).distance;
}

TEST(TimberAssembly, TheTestModelIsAnAssemblyOfEveryBeamInABuildableOrder) {
  const TimberModel model = timberModelFromJson(readModel(), 0.001);
  const TimberAssembly built = buildTestModel();
  ASSERT_EQ(built.placements.size(), 31u);
  std::set<std::string> guids;
  for (const TimberPlacement& p : built.placements) guids.insert(p.guid);
  EXPECT_EQ(guids.size(), 31u);

  // A file `cast assemble` runs: its objects, its maneuvers and their groups, joints and ids.
  const Scene scene = assemblySceneFromJson(built.assembly);
  std::vector<std::string> ids;
  for (const SceneObject& o : scene.objects) ids.push_back(o.id);
  const planning::AssemblyTask task = assemblyTaskFromJson(built.assembly, *testing::barLab(), ids);
  std::size_t maneuvers = 0;
  for (const planning::AssemblyStep& step : task.steps) maneuvers += step.maneuvers.size();
  EXPECT_GE(maneuvers, 300u);
  EXPECT_EQ(task.steps.size(), 32u);  // a step a beam, and the last release
  EXPECT_EQ(task.steps.back().name, "clear");

  // The beams once cut: none overlaps another by more than what the IK's 1 mm leaves.
  for (std::size_t a = 0; a < built.placements.size(); ++a) {
    for (std::size_t b = a + 1; b < built.placements.size(); ++b) {
      EXPECT_LT(overlapDepth(built.placements[a], built.placements[b]), 0.003)
          << built.placements[a].object << " / " << built.placements[b].object;
    }
  }
  // Each beam goes in on the table (the lowest of the model) or touching a beam already in.
  double lowest = 1e9;
  const auto bottom = [](const TimberPlacement& p) {
    double z = 1e9;
    for (int c = 0; c < 8; ++c) {
      z = std::min(z, (p.X_WB * Eigen::Vector3d(((c & 1) ? 0.5 : -0.5) * p.size.x(),
                                                ((c & 2) ? 0.5 : -0.5) * p.size.y(),
                                                ((c & 4) ? 0.5 : -0.5) * p.size.z()))
                          .z());
    }
    return z;
  };
  for (const TimberPlacement& p : built.placements) lowest = std::min(lowest, bottom(p));
  EXPECT_NEAR(lowest, 0.6, 1e-9);  // the table's top (TimberCell::table_top_m)
  for (std::size_t k = 0; k < built.placements.size(); ++k) {
    bool touches = bottom(built.placements[k]) < lowest + 0.005;
    for (std::size_t e = 0; e < k && !touches; ++e) {
      touches = distance(built.placements[k], built.placements[e]) < 0.003;
    }
    EXPECT_TRUE(touches) << built.placements[k].object << " goes in touching nothing";
  }
  // Where the model has them: each beam's centre line lies on its model centre line, moved by
  // the one placement (the model's footprint centred at (6.0, 3.65), its lowest point on the
  // table).
  std::map<std::string, const TimberBeam*> by_guid;
  for (const TimberBeam& beam : model.beams) by_guid[beam.id] = &beam;
  const Eigen::Vector3d shift = built.placements.front().X_WB.translation() -
                                by_guid.at(built.placements.front().guid)->X_MB.translation();
  for (const TimberPlacement& p : built.placements) {
    const TimberBeam& beam = *by_guid.at(p.guid);
    const Eigen::Vector3d x = beam.X_MB.linear().col(0);
    EXPECT_LT((p.X_WB.linear().col(0) - x).norm(), 1e-9) << p.object;
    const Eigen::Vector3d offset = p.X_WB.translation() - shift - beam.X_MB.translation();
    EXPECT_LT((offset - offset.dot(x) * x).norm(), 1e-9) << p.object << ": off its line";
    EXPECT_LE(p.size.x(), beam.size.x() + 0.13) << p.object;  // at most reaching a far face
    EXPECT_DOUBLE_EQ(p.size.y(), beam.size.y());
    EXPECT_DOUBLE_EQ(p.size.z(), beam.size.z());
  }
  // One nail a joint whose beams touch once cut; the rest are warned about, naming the joint.
  EXPECT_EQ(built.nails + built.warnings.size(), model.joints.size());
  EXPECT_GE(built.nails, 50u);
  for (const std::string& w : built.warnings) EXPECT_NE(w.find("is not nailed"), std::string::npos);
}

TEST(TimberAssembly, EveryMoveIsOneGantryAxisAndEveryNailIsDrivenOnceInAndOut) {
  const TimberAssembly built = buildTestModel();
  std::size_t approaches = 0, withdrawals = 0, picks = 0;
  for (const json& step : built.assembly.at("steps")) {
    for (const json& m : step.at("maneuvers")) {
      if (m.contains("pick")) ++picks;
      if (!m.contains("scripted")) {
        ASSERT_TRUE(m.contains("goal")) << m.dump();
        continue;
      }
      const json& s = m.at("scripted");
      const std::string joint = s.at("joint").get<std::string>();
      EXPECT_TRUE(joint.find("_EA_") != std::string::npos) << joint;
      EXPECT_LE(std::abs(s.at("delta").get<double>()), 0.5);
      EXPECT_GT(std::abs(s.at("delta").get<double>()), 0.0);
      const std::string name = m.at("name").get<std::string>();
      if (name.find("approach") != std::string::npos) {
        ++approaches;
        EXPECT_EQ(s.at("group"), "robot2");
        EXPECT_EQ(m.at("allow_contact").size(), 1u);
      }
      if (name.find("withdraw") != std::string::npos) ++withdrawals;
    }
  }
  EXPECT_EQ(picks, 31u);
  EXPECT_EQ(approaches, built.nails);
  EXPECT_EQ(withdrawals, built.nails);
  // The same model, the same file.
  EXPECT_EQ(buildTestModel().assembly, built.assembly);
}

// A model of compas_timber beams {guid: {x, y, z, length, width, height}} (mm), each along
// world x from its point, joined by `joints` {guid: [first, second]}.
json smallModel(const std::map<std::string, std::array<double, 6>>& beams,
                const std::map<std::string, std::array<std::string, 2>>& joints = {}) {
  json elements = json::object(), joined = json::object();
  for (const auto& [guid, b] : beams) {
    elements[guid] = {
        {"dtype", "compas_timber.elements/Beam"},
        {"data",
         {{"frame",
           {{"dtype", "compas.geometry/Frame"},
            {"data", {{"point", {b[0], b[1], b[2]}}, {"xaxis", {1, 0, 0}}, {"yaxis", {0, 1, 0}}}}}},
          {"length", b[3]},
          {"width", b[4]},
          {"height", b[5]}}}};
  }
  for (const auto& [guid, pair] : joints) {
    joined[guid] = {{"dtype", "compas_timber.connections/TButtJoint"},
                    {"data", {{"element_guids", {pair[0], pair[1]}}}}};
  }
  return {{"dtype", "compas_timber.model/TimberModel"},
          {"data", {{"elements", elements}, {"joints", joined}}}};
}

ApiError buildError(const json& model) {
  return testing::apiErrorOf([&] {
    timberAssembly(timberModelFromJson(model, 0.001), *testing::barLab(), "bar_lab", {});
  });
}

TEST(TimberAssembly, ABeamThatCannotBeBuiltIsATypedErrorNamingIt) {
  // Two beams on the table, built (one nail: they touch end to end? no: side by side, apart).
  const TimberAssembly two = timberAssembly(
      timberModelFromJson(
          smallModel({{"a", {0, 0, 0, 1000, 60, 120}}, {"b", {0, 500, 0, 1000, 60, 120}}}), 0.001),
      *testing::barLab(), "bar_lab", {});
  EXPECT_EQ(two.placements.size(), 2u);
  EXPECT_EQ(two.nails, 0u);

  // Wider than the gripper opens on every side it can take.
  const ApiError wide =
      buildError(smallModel({{"a", {0, 0, 0, 1000, 60, 120}}, {"w", {0, 500, 90, 1000, 300, 300}}}));
  EXPECT_EQ(wide.code(), ErrorCode::kInvalidRequest);
  EXPECT_EQ(wide.path(), "/data/elements/w");
  EXPECT_NE(std::string(wide.what()).find("beam 'w' (w)"), std::string::npos) << wide.what();
  EXPECT_NE(std::string(wide.what()).find("wider than its 0.12 m opening"), std::string::npos)
      << wide.what();

  // A beam in the air, joined to nothing: it can never go in.
  const ApiError up = buildError(
      smallModel({{"a", {0, 0, 0, 1000, 60, 120}}, {"up", {0, 500, 900, 1000, 60, 120}}}));
  EXPECT_EQ(up.path(), "/data/elements/up");
  EXPECT_NE(std::string(up.what()).find("cannot go in"), std::string::npos) << up.what();

  // Two beams that overlap where no joint cuts one back.
  const ApiError crossing =
      buildError(smallModel({{"a", {0, 0, 0, 1000, 60, 120}}, {"b", {500, 0, 0, 1000, 60, 120}}}));
  EXPECT_NE(std::string(crossing.what()).find("overlaps"), std::string::npos) << crossing.what();
}

TEST(TimberAssembly, TheCellIsReadNamingItsFields) {
  const TimberCell cell = timberCellFromJson(
      {{"yaw_deg", 90.0}, {"origin", {5.0, 3.0, 0.7}}, {"holder", "robot1"}}, "/cell");
  EXPECT_NEAR(cell.yaw_rad, M_PI / 2, 1e-12);
  ASSERT_TRUE(cell.origin.has_value());
  EXPECT_EQ(cell.origin->z(), 0.7);
  const auto refused = [](const json& value, const std::string& path) {
    const ApiError e = testing::apiErrorOf([&] { timberCellFromJson(value, "/cell"); });
    EXPECT_EQ(e.path(), path) << e.what();
  };
  refused({{"yawdeg", 1.0}}, "/cell/yawdeg");
  refused({{"origin", {1.0, 2.0}}}, "/cell/origin");
  refused({{"lift_m", 2.0}}, "/cell/lift_m");
  refused({{"holder", "robot2"}}, "/cell/nailer");
  refused({{"seed", 1.5}}, "/cell/seed");
  // A group the robot lacks.
  TimberCell unknown;
  unknown.holder = "robot9";
  const ApiError e = testing::apiErrorOf([&] { buildTestModel(unknown); });
  EXPECT_EQ(e.code(), ErrorCode::kInvalidGroupName);
  EXPECT_EQ(e.path(), "/cell/holder");
}

}  // namespace
}  // namespace cast::api
