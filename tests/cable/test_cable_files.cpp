// The housings of bar_lab simulated through CableSimulator, and the data and model files: round
// trips, fingerprints, typed errors naming the file and line, and the checks against the robot.

#include "cast/cable/cable_dataset.hpp"
#include "cast/cable/cable_model.hpp"
#include "cast/cable/cable_simulation.hpp"
#include "cast/cable/cable_training.hpp"
#include "cast/robot/robot_spheres.hpp"
#include "cast/robot/self_collision_pairs.hpp"
#include "support/bar_lab.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <unistd.h>

namespace cast::cable {
namespace {

class BarLabCables : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    spheres_ = std::make_unique<robot::RobotSpheres>(robot::fitRobotSpheres(*testing::barLab()));
    pairs_ = robot::selfCollisionPairs(*testing::barLab(), *spheres_);
  }
  static CableSimulator simulator(int cable) {
    return CableSimulator(testing::barLab(), *spheres_, pairs_, cable);
  }
  ~BarLabCables() override { std::filesystem::remove_all(dir()); }
  static std::filesystem::path dir() {
    return std::filesystem::temp_directory_path() / ("cast_cable_" + std::to_string(::getpid()));
  }
  std::filesystem::path temporary(const std::string& name) const {
    std::filesystem::create_directories(dir());
    return dir() / name;
  }
  static std::unique_ptr<robot::RobotSpheres> spheres_;
  static std::vector<std::pair<int, int>> pairs_;
};
std::unique_ptr<robot::RobotSpheres> BarLabCables::spheres_;
std::vector<std::pair<int, int>> BarLabCables::pairs_;

TEST_F(BarLabCables, RestShapesRunBetweenTheAttachmentsAtTheirLength) {
  const robot::RobotModel& model = *testing::barLab();
  robot::KinematicsWorkspace ws(model);
  for (int cable : {0, 2}) {  // the forearm runs (1 and 3 are the enveloped tool loops)
    const CableSimulator sim = simulator(cable);
    const robot::Cable& c = sim.cable();
    Eigen::VectorXd inputs(5);
    inputs << 0.3, -0.8, 0.5, 0.9, -0.4;
    const CableRest rest = sim.rest(inputs, ws, StartBow::kDown);
    ASSERT_TRUE(rest.rod.rested);
    // The chain's ends are the attachments, seen from the prediction frame.
    robot::forwardKinematics(model, ws, sim.configuration(inputs));
    const Eigen::Isometry3d X_FW = ws.X_WL(c.frame_link).inverse();
    EXPECT_LT((rest.chain_F.col(0) - X_FW * (ws.X_WL(c.link_a) * c.p_a)).norm(), 1e-12);
    EXPECT_LT(
        (rest.chain_F.col(rest.chain_F.cols() - 1) - X_FW * (ws.X_WL(c.link_b) * c.p_b)).norm(),
        1e-12);
    EXPECT_NEAR(polylineLength(rest.chain_F), c.rest_length_m, 0.005 * c.rest_length_m);
  }
}

TEST_F(BarLabCables, FindsABracketThatAFoldedElbowPutsInsideTheArm) {
  // With the upper arm folded back onto the forearm, the forearm's bracket (0.35 m off its axis
  // on link_4) reaches into link_2; with the arm stretched it is clear of every link.
  const CableSimulator sim = simulator(0);
  robot::KinematicsWorkspace ws(*testing::barLab());
  Eigen::VectorXd stretched(5), folded(5);
  stretched << 0.0, 0.0, 0.0, 0.0, 0.0;
  EXPECT_FALSE(sim.attachmentInsideArm(stretched, ws));
  bool found = false;
  for (double q3 = -3.0; q3 <= 1.2 && !found; q3 += 0.05) {
    for (double q4 = -3.0; q4 <= 3.0 && !found; q4 += 0.25) {
      folded << 0.0, q3, q4, 0.0, 0.0;
      found = !sim.selfColliding(folded, ws) && sim.attachmentInsideArm(folded, ws);
    }
  }
  EXPECT_TRUE(found) << "no configuration puts the forearm's bracket inside the arm";
  // Such a bracket is inside a sphere of a link that does not hold it.
  robot::forwardKinematics(sim.model(), ws, sim.configuration(folded));
  const robot::Cable& c = sim.cable();
  const Eigen::Vector3d bracket = ws.X_WL(c.link_a) * c.p_a;
  bool inside_other = false;
  for (const robot::LinkSphere& s : spheres_->spheres()) {
    if (s.link == c.link_a || s.link == c.link_b) continue;
    inside_other |= (ws.X_WL(s.link) * s.sphere.center - bracket).norm() < s.sphere.radius ||
                    (ws.X_WL(s.link) * s.sphere.center - ws.X_WL(c.link_b) * c.p_b).norm() <
                        s.sphere.radius;
  }
  EXPECT_TRUE(inside_other);
}

TEST_F(BarLabCables, TwoStartsFindBothRestShapesWhereTheHoseCanFlip) {
  // Seen in robot1's data (seed 1): with these joints the hose rests on one side of the forearm
  // when it starts hanging and 0.2 m away on the other when it starts standing.
  const CableSimulator sim = simulator(0);
  robot::KinematicsWorkspace ws(*testing::barLab());
  Eigen::VectorXd flip(5);
  flip << 1.13, 0.25, 2.23, -1.20, -1.65;
  const CableRest down = sim.rest(flip, ws, StartBow::kDown);
  const CableRest up = sim.rest(flip, ws, StartBow::kUp);
  ASSERT_TRUE(down.rod.rested && up.rod.rested);
  EXPECT_GT((down.chain_F - up.chain_F).colwise().norm().maxCoeff(), 0.10);
  // Both are rest shapes of the same housing: same ends, same length.
  EXPECT_LT((down.chain_F.col(0) - up.chain_F.col(0)).norm(), 1e-12);
  EXPECT_NEAR(polylineLength(up.chain_F), sim.cable().rest_length_m, 0.005);

  // Generated from both starts: the same inputs, and the report counts what branchGap measures.
  GenerationOptions options;
  options.samples = 12;
  options.seed = 5;
  options.starts = {StartBow::kDown, StartBow::kUp};
  GenerationReport report;
  const std::vector<CableDataset> sets = generateDatasets(sim, "bar_lab", options, report);
  ASSERT_EQ(sets.size(), 2u);
  EXPECT_EQ(sets[0].start, StartBow::kDown);
  EXPECT_EQ(sets[1].start, StartBow::kUp);
  EXPECT_TRUE(sets[0].inputs == sets[1].inputs);
  int apart = 0;
  double largest = 0.0;
  for (int k = 0; k < options.samples; ++k) {
    const double gap = branchGap(sets[0], sets[1], k);
    apart += gap > 0.02 ? 1 : 0;
    largest = std::max(largest, gap);
  }
  EXPECT_EQ(report.branches_apart, apart);
  EXPECT_DOUBLE_EQ(report.largest_branch_gap_m, largest);
  // The start is recorded in the file.
  const std::filesystem::path file = temporary("up.txt");
  writeDataset(file, sets[1]);
  EXPECT_EQ(readDataset(file).start, StartBow::kUp);
}

TEST_F(BarLabCables, IsRepeatableAndChecksItsInputs) {
  const CableSimulator sim = simulator(0);
  robot::KinematicsWorkspace ws(*testing::barLab());
  Eigen::VectorXd inputs(5);
  inputs << 0.2, -0.5, 1.0, 0.4, 0.0;
  const CableRest first = sim.rest(inputs, ws, StartBow::kDown);
  const CableRest second = sim.rest(inputs, ws, StartBow::kDown);
  EXPECT_TRUE(first.chain_F == second.chain_F);
  EXPECT_THROW(sim.rest(Eigen::VectorXd::Zero(4), ws, StartBow::kUp), std::invalid_argument);
}

TEST_F(BarLabCables, DatasetAndModelFilesRoundTrip) {
  GenerationOptions options;
  options.samples = 40;
  options.seed = 3;
  GenerationReport report;
  const CableSimulator sim = simulator(2);
  const CableDataset data = generateDatasets(sim, "bar_lab", options, report).front();
  ASSERT_EQ(data.samples(), 40);
  EXPECT_EQ(data.cable, "robot2_cable");
  EXPECT_EQ(data.input_names.front(), "robot2_joint_2");
  // Inputs within the limits, none self-colliding, no bracket inside the arm, and no rested
  // housing inside it.
  robot::KinematicsWorkspace ws(*testing::barLab());
  for (int k = 0; k < data.samples(); ++k) {
    for (int i = 0; i < 5; ++i) {
      const robot::JointLimits& limits =
          testing::barLab()->actuatedJoint(sim.cable().inputs[i]).limits;
      EXPECT_GE(data.inputs(i, k), limits.lower);
      EXPECT_LE(data.inputs(i, k), limits.upper);
    }
    EXPECT_FALSE(sim.selfColliding(data.inputs.col(k), ws));
    EXPECT_FALSE(sim.attachmentInsideArm(data.inputs.col(k), ws));
  }
  // The same data for one thread and for two.
  options.threads = 1;
  const CableDataset serial = generateDatasets(sim, "bar_lab", options, report).front();
  EXPECT_TRUE(serial.inputs == data.inputs);
  EXPECT_TRUE(serial.chains.back() == data.chains.back());

  const std::filesystem::path file = temporary("data.txt");
  writeDataset(file, data);
  const CableDataset read = readDataset(file);
  EXPECT_EQ(read.samples(), data.samples());
  EXPECT_LT((read.inputs - data.inputs).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((read.chains[7] - data.chains[7]).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((read.residuals[7] - data.residuals[7]).cwiseAbs().maxCoeff(), 1e-15);
  const std::string fingerprint = fileFingerprint(file);
  EXPECT_EQ(fingerprint.rfind("fnv1a64:", 0), 0u);
  EXPECT_EQ(fingerprint.size(), 8u + 16u);

  TrainingOptions training;
  training.hidden = {8};
  training.max_epochs = 5;
  const CableModel model = trainCableModel(read, fingerprint, *testing::barLab(), training);
  EXPECT_EQ(model.figures().data_fingerprint, fingerprint);
  EXPECT_EQ(model.figures().train_samples + model.figures().validation_samples +
                model.figures().test_samples,
            40);
  const std::filesystem::path model_file = temporary("robot2_cable.cable");
  writeCableModel(model_file, model);
  const CableModel loaded = readCableModel(model_file);
  EXPECT_EQ(loaded.network(0).hiddenWidths(), std::vector<int>{8});
  EXPECT_DOUBLE_EQ(loaded.figures().test_rmse_m, model.figures().test_rmse_m);
  MlpWorkspace mws;
  Eigen::VectorXd rho_a(24), rho_b(24);
  model.residuals(0, read.inputs.col(0), rho_a, nullptr, mws);
  loaded.residuals(0, read.inputs.col(0), rho_b, nullptr, mws);
  EXPECT_LT((rho_a - rho_b).cwiseAbs().maxCoeff(), 1e-14);

  // A model of two branches keeps each network apart.
  std::vector<MlpLayer> other = model.network(0).layers();
  other.back().bias.array() += 0.25;
  const CableModel two(model.robot(), model.cable(), model.inputNames(), model.inputLower(),
                       model.inputUpper(), model.basis().nodes(), {model.network(0), Mlp(other)},
                       model.figures());
  writeCableModel(model_file, two);
  const CableModel two_loaded = readCableModel(model_file);
  ASSERT_EQ(two_loaded.branches(), 2);
  two_loaded.residuals(1, read.inputs.col(0), rho_b, nullptr, mws);
  EXPECT_LT((rho_b - rho_a - Eigen::VectorXd::Constant(24, 0.25)).cwiseAbs().maxCoeff(), 1e-12);
  CableModelFigures worse = model.figures();
  worse.test_p99_m += 0.01;
  const CableModel combined = combineBranches(
      {model, CableModel(model.robot(), model.cable(), model.inputNames(), model.inputLower(),
                         model.inputUpper(), model.basis().nodes(), {Mlp(other)}, worse)});
  EXPECT_EQ(combined.branches(), 2);
  EXPECT_DOUBLE_EQ(combined.figures().test_p99_m, worse.test_p99_m);  // the worst branch
  EXPECT_EQ(combined.figures().data_fingerprint, fingerprint + "+" + fingerprint);
  EXPECT_THROW(CableModel(model.robot(), model.cable(), model.inputNames(), model.inputLower(),
                          model.inputUpper(), model.basis().nodes(), {}, model.figures()),
               std::invalid_argument);
}

TEST_F(BarLabCables, BrokenFilesNameTheirLine) {
  const std::filesystem::path file = temporary("broken.cable");
  {
    std::ofstream out(file);
    out << "cast-cable-model 1\nrobot bar_lab\ncable robot1_cable\ninputs a b\ninput_lower 0\n";
  }
  try {
    readCableModel(file);
    FAIL() << "accepted";
  } catch (const CableFileError& error) {
    EXPECT_EQ(std::string(error.what()), file.string() + ":5: 'input_lower' needs 2 values");
  }
  {
    std::ofstream out(file);
    out << "cast-cable-data 2\n";
  }
  EXPECT_THROW(readDataset(file), CableFileError);
  // A damaged header is refused before anything is allocated for it.
  {
    std::ofstream out(file);
    out << "cast-cable-data 1\nrobot bar_lab\ncable c\ninputs a\nparticles 48\nnodes 10\n"
        << "seed 1\nsamples 999999999999\n";
  }
  EXPECT_THROW(readDataset(file), CableFileError);
  {
    std::ofstream out(file);
    out << "cast-cable-data 1\nrobot bar_lab\ncable c\ninputs a\nparticles 48\nnodes 10\n"
        << "seed 1\nsamples 2000000000\n";
  }
  try {
    readDataset(file);
    FAIL() << "accepted";
  } catch (const CableFileError& error) {
    EXPECT_NE(std::string(error.what()).find("samples 0..10000000"), std::string::npos)
        << error.what();
  }
  // A model directory without the cable's file; enveloped cables (the tool loops) need none.
  try {
    loadCableModels(*testing::barLab(), temporary("empty"));
    FAIL() << "accepted";
  } catch (const CableFileError& error) {
    EXPECT_NE(std::string(error.what()).find("robot1_cable.cable"), std::string::npos);
    EXPECT_EQ(std::string(error.what()).find("tool_loop"), std::string::npos);
  }
}

}  // namespace
}  // namespace cast::cable
