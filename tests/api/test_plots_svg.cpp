// The assembly plots: one polyline per joint and per tool with a point per sample, the limit and
// target lines, one clearance curve per planned maneuver and clearance kind.

#include "cast/api/plots_svg.hpp"
#include "support/bar_lab.hpp"

#include <gtest/gtest.h>

#include <unistd.h>
#include <filesystem>
#include <regex>
#include <string>

namespace cast::api {
namespace {

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// The number of x,y pairs in each points="..." attribute, in order.
std::vector<std::size_t> pointCounts(const std::string& svg) {
  std::vector<std::size_t> counts;
  const std::regex points("points=\"([^\"]*)\"");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), points); it != std::sregex_iterator();
       ++it) {
    counts.push_back(count((*it)[1].str(), ","));
  }
  return counts;
}

planning::TimedTrajectory ramp(int samples, double duration, double offset) {
  const robot::RobotModel& model = *testing::barLab();
  planning::TimedTrajectory t;
  for (int k = 0; k < samples; ++k) {
    const double s = static_cast<double>(k) / (samples - 1);
    Eigen::VectorXd q(model.dof());
    for (int j = 0; j < model.dof(); ++j) {
      const robot::JointLimits& l = model.actuatedJoint(j).limits;
      q[j] = l.lower + (0.25 + 0.5 * s * offset) * (l.upper - l.lower);
    }
    t.samples.push_back({s * duration, q, Eigen::VectorXd::Constant(model.dof(), 0.1 * offset),
                         Eigen::VectorXd::Zero(model.dof())});
  }
  t.duration_s = duration;
  return t;
}

TEST(PlotsSvg, EveryJointAndToolHasAPointPerSample) {
  const robot::RobotModel& model = *testing::barLab();
  const planning::TimedTrajectory a = ramp(11, 2.0, 1.0), b = ramp(5, 1.0, 0.5);
  const std::vector<PlotManeuver> maneuvers = {
      {"step / carry",
       &a,
       true,
       0.12,
       0.3,
       {{0.0, 0.2, 0.3, 0.4}, {1.0, 0.12, 0.35, 0.4}, {2.0, 0.25, 0.3, 0.45}}},
      {"step / turn", &b, false, 0.0, 0.0, {}}};
  for (const JointQuantity quantity : {JointQuantity::kPosition, JointQuantity::kVelocity}) {
    const std::string svg = jointPlotSvg(model, maneuvers, quantity);
    EXPECT_EQ(count(svg, "class=\"joint\""), static_cast<std::size_t>(model.dof()));
    EXPECT_EQ(count(svg, "class=\"limit\""), 2u * model.dof());
    for (std::size_t n : pointCounts(svg)) EXPECT_EQ(n, 16u);  // 11 + 5 samples
    EXPECT_NE(svg.find("robot1_joint_6"), std::string::npos);
  }
  const std::string paths = toolPathsSvg(model, maneuvers);
  EXPECT_EQ(count(paths, "class=\"tool\""), model.tools().size());
  for (std::size_t n : pointCounts(paths)) EXPECT_EQ(n, 16u);
  EXPECT_NE(paths.find("timber_gripper"), std::string::npos);

  const std::string clearance = clearancePlotSvg(maneuvers, 0.10);
  // The planned one: obstacle, self and arm, a point per clearance time.
  EXPECT_EQ(count(clearance, "class=\"clearance\""), 3u);
  for (std::size_t n : pointCounts(clearance)) EXPECT_EQ(n, 3u);
  EXPECT_EQ(count(clearance, "class=\"limit\""), 1u);  // the target
  EXPECT_NE(clearance.find("step / carry: obstacle, certified minimum 0.12 m"), std::string::npos);
  EXPECT_NE(clearance.find("cable: in the tables, not plotted"), std::string::npos);
}

TEST(PlotsSvg, WritesTheFourFilesAndRefusesWrongSizes) {
  const robot::RobotModel& model = *testing::barLab();
  const planning::TimedTrajectory a = ramp(4, 1.0, 1.0);
  const std::vector<PlotManeuver> maneuvers = {{"m", &a, true, 0.2, 0.2, {{0.0, 0.2, 0.3, 0.4}}}};
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("cast_plots_" + std::to_string(::getpid()));
  const auto written = writeAssemblyPlots(model, maneuvers, 0.1, dir);
  ASSERT_EQ(written.size(), 4u);
  for (const auto& file : written) EXPECT_GT(std::filesystem::file_size(file), 200u) << file;
  std::filesystem::remove_all(dir);

  planning::TimedTrajectory bad = a;
  bad.samples[1].q.resize(17);
  const std::vector<PlotManeuver> wrong = {{"bad", &bad, true, 0.2, 0.2, {}}};
  EXPECT_THROW(jointPlotSvg(model, wrong, JointQuantity::kPosition), std::invalid_argument);
}

}  // namespace
}  // namespace cast::api
