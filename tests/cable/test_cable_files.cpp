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
    const CableRest rest = sim.rest(inputs, ws);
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

TEST_F(BarLabCables, IsRepeatableAndChecksItsInputs) {
  const CableSimulator sim = simulator(0);
  robot::KinematicsWorkspace ws(*testing::barLab());
  Eigen::VectorXd inputs(5);
  inputs << 0.2, -0.5, 1.0, 0.4, 0.0;
  const CableRest first = sim.rest(inputs, ws);
  const CableRest second = sim.rest(inputs, ws);
  EXPECT_TRUE(first.chain_F == second.chain_F);
  EXPECT_THROW(sim.rest(Eigen::VectorXd::Zero(4), ws), std::invalid_argument);
}

TEST_F(BarLabCables, DatasetAndModelFilesRoundTrip) {
  GenerationOptions options;
  options.samples = 40;
  options.seed = 3;
  GenerationReport report;
  const CableSimulator sim = simulator(2);
  const CableDataset data = generateDataset(sim, "bar_lab", options, report);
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
  const CableDataset serial = generateDataset(sim, "bar_lab", options, report);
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
