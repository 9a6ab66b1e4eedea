// The robot geometry cache: a second load reads what the first fitted (the same spheres, reports
// and pairs, bit for bit); a changed mesh is a new key; a damaged file is a miss and is rewritten.

#include "cast/planning/robot_geometry.hpp"
#include "cast/robot/urdf_loader.hpp"
#include "support/temp_dir.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace cast::planning {
namespace {

// An OBJ box of the given sizes centred at the origin.
std::string boxObj(double x, double y, double z) {
  std::string obj;
  for (int i = 0; i < 8; ++i) {
    obj += "v " + std::to_string((i & 1 ? 0.5 : -0.5) * x) + " " +
           std::to_string((i & 2 ? 0.5 : -0.5) * y) + " " +
           std::to_string((i & 4 ? 0.5 : -0.5) * z) + "\n";
  }
  obj += "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
  return obj;
}

void writeFile(const std::filesystem::path& file, const std::string& text) {
  std::ofstream(file, std::ios::binary) << text;
}

class RobotGeometryCache : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::filesystem::path dir = cell_.path();
    writeFile(dir / "upper.obj", boxObj(0.12, 0.12, 0.6));
    writeFile(dir / "fore.obj", boxObj(0.1, 0.1, 0.5));
    auto link = [](const char* name, const char* mesh, double z) {
      return std::string("<link name='") + name + "'><collision><origin xyz='0 0 " +
             std::to_string(z) + "'/><geometry><mesh filename='" + mesh +
             "'/></geometry></collision></link>";
    };
    auto joint = [](const char* name, const char* parent, const char* child, double z) {
      return std::string("<joint name='") + name + "' type='revolute'><parent link='" + parent +
             "'/><child link='" + child + "'/><origin xyz='0 0 " + std::to_string(z) +
             "'/><axis xyz='0 1 0'/><limit lower='-2' upper='2' velocity='1' effort='1'/></joint>";
    };
    writeFile(dir / "arm.urdf",
              "<robot name='arm'><link name='base'/>" + link("upper", "upper.obj", 0.3) +
                  link("fore", "fore.obj", 0.25) + link("hand", "fore.obj", 0.25) +
                  joint("j1", "base", "upper", 0.0) + joint("j2", "upper", "fore", 0.6) +
                  joint("j3", "fore", "hand", 0.5) +
                  "<cast><group name='arm'><joint name='j1'/><joint name='j2'/>"
                  "<joint name='j3'/></group></cast></robot>");
  }
  std::shared_ptr<const robot::RobotModel> model() const {
    return robot::loadRobotModelFile(std::filesystem::path(cell_.path()) / "arm.urdf");
  }
  std::filesystem::path cacheFile(const robot::RobotModel& m) const {
    return std::filesystem::path(cache_.path()) / "robot-geometry" /
           (robotGeometryKey(m, {}) + ".txt");
  }

  testing::TempDir cell_;
  testing::TempDir cache_;
};

void expectSame(const RobotGeometry& a, const RobotGeometry& b) {
  ASSERT_EQ(a.spheres.spheres().size(), b.spheres.spheres().size());
  for (std::size_t i = 0; i < a.spheres.spheres().size(); ++i) {
    EXPECT_EQ(a.spheres.spheres()[i].link, b.spheres.spheres()[i].link);
    EXPECT_EQ(a.spheres.spheres()[i].sphere.center, b.spheres.spheres()[i].sphere.center);
    EXPECT_EQ(a.spheres.spheres()[i].sphere.radius, b.spheres.spheres()[i].sphere.radius);
  }
  ASSERT_EQ(a.spheres.linkReports().size(), b.spheres.linkReports().size());
  for (std::size_t i = 0; i < a.spheres.linkReports().size(); ++i) {
    const auto& qa = a.spheres.linkReports()[i].quality;
    const auto& qb = b.spheres.linkReports()[i].quality;
    EXPECT_EQ(qa.count, qb.count);
    EXPECT_EQ(qa.protrusion_p95_m, qb.protrusion_p95_m);
    EXPECT_EQ(qa.protrusion_max_m, qb.protrusion_max_m);
    EXPECT_EQ(qa.within_bound, qb.within_bound);
  }
  EXPECT_EQ(a.spheres.report().count, b.spheres.report().count);
  EXPECT_EQ(a.spheres.report().protrusion_p95_m, b.spheres.report().protrusion_p95_m);
  EXPECT_EQ(a.spheres.obstacleFacingReport().protrusion_max_m,
            b.spheres.obstacleFacingReport().protrusion_max_m);
  EXPECT_EQ(a.pairs, b.pairs);
}

TEST_F(RobotGeometryCache, ASecondLoadReadsWhatTheFirstFitted) {
  const auto m = model();
  const RobotGeometry fitted = loadRobotGeometry(m, cell_.path(), {}, cache_.path());
  EXPECT_FALSE(fitted.from_cache);
  ASSERT_TRUE(std::filesystem::is_regular_file(cacheFile(*m)));
  EXPECT_FALSE(fitted.pairs.empty());  // upper and hand: two joints apart
  // Another model object of the same files (as a restarted process has) hits.
  const RobotGeometry read = loadRobotGeometry(model(), cell_.path(), {}, cache_.path());
  EXPECT_TRUE(read.from_cache);
  expectSame(fitted, read);
  // Without a cache folder nothing is read.
  EXPECT_FALSE(loadRobotGeometry(m, cell_.path(), {}, {}).from_cache);
}

TEST_F(RobotGeometryCache, AChangedMeshOrOptionIsANewKey) {
  const auto before = model();
  const std::string key = robotGeometryKey(*before, {});
  EXPECT_EQ(key.size(), 64u);
  EXPECT_EQ(robotGeometryKey(*model(), {}), key);
  robot::SphereOptions tighter;
  tighter.bound.p95_m = 0.03;
  EXPECT_NE(robotGeometryKey(*before, tighter), key);
  writeFile(std::filesystem::path(cell_.path()) / "fore.obj", boxObj(0.1, 0.1, 0.52));
  EXPECT_NE(robotGeometryKey(*model(), {}), key);
}

TEST_F(RobotGeometryCache, ADamagedFileIsAMissAndIsRewritten) {
  const auto m = model();
  const RobotGeometry fitted = loadRobotGeometry(m, cell_.path(), {}, cache_.path());
  const std::filesystem::path file = cacheFile(*m);
  for (const std::string& damage :
       {std::string("CASTGEO1\n3\n0 0 0"), std::string("garbage"), std::string("")}) {
    writeFile(file, damage);
    const RobotGeometry again = loadRobotGeometry(m, cell_.path(), {}, cache_.path());
    EXPECT_FALSE(again.from_cache) << damage;
    expectSame(fitted, again);
    EXPECT_TRUE(loadRobotGeometry(m, cell_.path(), {}, cache_.path()).from_cache);
  }
}

}  // namespace
}  // namespace cast::planning
