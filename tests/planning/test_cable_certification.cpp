// The cables in the certificate (certification.hpp, "cable clearance"): a box placed where a
// learned housing's tube is predicted (bar_lab's committed models), or where a tool loop's
// gravity bin has a sphere (the fixture's two-bin envelopes; the committed envelopes are loaded
// by the server's tests), but where none of the links are, is caught and named with the cable
// and its branch; without it the cables, which lie round their own arms, pass (they are not
// checked against their own arm).

#include "cast/cable/cable_model.hpp"
#include "cast/planning/certification.hpp"
#include "cast/planning/gpmp.hpp"
#include "cast/planning/robot_geometry.hpp"
#include "cast/robot/builtin_robots.hpp"
#include "support/cable_fixture.hpp"
#include "support/collision_fixture.hpp"
#include "support/meshes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <atomic>
#include <chrono>
#include <cmath>

namespace cast::planning {
namespace {

TimedTrajectory sweep() {
  const auto robot = testing::barLab();
  Eigen::VectorXd start = testing::reachingDown();
  Eigen::VectorXd goal = start;
  start[0] = 3.5;
  goal[0] = 5.5;
  return timeParameterize(*robot, straightLine(start, goal, 6, 5.0), 1.0);
}

// Only the learned curves of bar_lab's committed models (their files alone).
std::shared_ptr<const cable::CableModels> barLabLearnedModels() {
  auto out = std::make_shared<cable::CableModels>();
  for (const robot::Cable& c : testing::barLab()->cables()) {
    out->curves.push_back(c.model != robot::Cable::Model::kCurve
                              ? nullptr
                              : std::make_shared<const cable::CableModel>(cable::readCableModel(
                                    robot::builtinRobotsDir() / "bar_lab" / (c.name + ".cable"))));
  }
  return out;
}

// The fixture's two-bin tool-loop envelopes (gravity along link_5's -z or +z) alone.
std::shared_ptr<const cable::CableModels> testEnvelopes() {
  auto none = std::make_shared<cable::CableModels>();
  none->curves.assign(testing::barLab()->cables().size(), nullptr);
  return testing::withTestEnvelopes(none);
}

int cableIndex(const std::string& name) {
  const auto& cables = testing::barLab()->cables();
  for (std::size_t i = 0; i < cables.size(); ++i) {
    if (cables[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

CertifyScene boxAt(const Eigen::Vector3d& p_W, double size = 0.04) {
  CertifyScene scene;
  scene.obstacles.push_back(std::make_shared<const geometry::MeshBvh>(
      testing::placedBox(Eigen::Vector3d::Constant(size), p_W), "hose_catcher"));
  return scene;
}

// Points of `curve` from its middle outwards (the middle is farthest from the brackets' links).
std::vector<Eigen::Vector3d> middleOutwards(const Eigen::Matrix3Xd& curve) {
  std::vector<Eigen::Vector3d> out;
  const Eigen::Index middle = curve.cols() / 2;
  for (Eigen::Index step = 0; step <= middle; ++step) {
    for (Eigen::Index k : {middle - step, middle + step}) {
      if (k >= 0 && k < curve.cols()) out.push_back(curve.col(k));
    }
  }
  return out;
}

TEST(CableCertification, CatchesAPlantedContactWithTheLearnedForearmHose) {
  const auto robot = testing::barLab();
  const auto models = barLabLearnedModels();
  ASSERT_NE(models, nullptr);
  const int index = cableIndex("robot1_cable");
  ASSERT_GE(index, 0);
  const cable::CableModel& model = *models->curves[static_cast<std::size_t>(index)];
  const robot::Cable& hose = robot->cables()[static_cast<std::size_t>(index)];
  const MeshCertifier certifier(robot);
  const TimedTrajectory trajectory = sweep();

  CertifyScene free;
  free.cables = models;
  const Certificate clear = certifier.certify(*testing::barLabCollision(), free, trajectory);
  EXPECT_TRUE(clear.passed()) << clear.violation;
  // Nothing within the report limit of the hose: reported as the limit.
  EXPECT_DOUBLE_EQ(clear.cable.distance_m, CertifyOptions{}.report_limit_m);

  // The predicted hose at the start configuration.
  robot::KinematicsWorkspace ws(*robot);
  const Eigen::VectorXd& q0 = trajectory.samples.front().q;
  robot::forwardKinematics(*robot, ws, q0);
  cable::MlpWorkspace mlp;
  const Eigen::Matrix3Xd curve = cable::predictedCurve(model, hose, ws, q0, 0, 21, mlp);
  bool planted = false;
  for (const Eigen::Vector3d& p_W : middleOutwards(curve)) {
    CertifyScene scene = boxAt(p_W);
    const Certificate links_only =
        certifier.certify(*testing::barLabCollision(), scene, trajectory);
    if (!links_only.collision_free) continue;  // a link touches this box too
    planted = true;
    EXPECT_EQ(links_only.cable.link, "");  // no cable model given: no cable checked
    scene.cables = models;
    const Certificate c = certifier.certify(*testing::barLabCollision(), scene, trajectory);
    EXPECT_FALSE(c.collision_free);
    EXPECT_FALSE(c.passed());
    EXPECT_NE(c.violation.find("t = 0 s: robot1_cable (branch 1) touches 'hose_catcher'"),
              std::string::npos)
        << c.violation;
    EXPECT_EQ(c.cable.link, "robot1_cable");
    EXPECT_EQ(c.cable.branch, 1);
    EXPECT_EQ(c.cable.other, "hose_catcher");
    EXPECT_EQ(c.cable.distance_m, 0.0);
    // Not enforced ("cable_contact_fails": false): the same contact is measured and reported.
    CertifyOptions reporting;
    reporting.cable_contact_fails = false;
    const Certificate r =
        certifier.certify(*testing::barLabCollision(), scene, trajectory, reporting);
    EXPECT_TRUE(r.passed()) << r.violation;
    EXPECT_EQ(r.cable.distance_m, 0.0);
    EXPECT_NE(r.cable_contact.find("robot1_cable (branch 1) touches 'hose_catcher'"),
              std::string::npos)
        << r.cable_contact;
    EXPECT_TRUE(c.cable_contact.empty());
    const std::vector<Eigen::VectorXd> at{q0};
    const auto clearance = certifier.clearances(*testing::barLabCollision(), scene, trajectory, at);
    EXPECT_EQ(clearance[0].cable.link, "robot1_cable");
    EXPECT_EQ(clearance[0].cable.other, "hose_catcher");
    EXPECT_EQ(clearance[0].cable.distance_m, 0.0);
    break;
  }
  EXPECT_TRUE(planted) << "no point of the predicted hose whose box the links clear";
}

// `network` with every nodal residual moved by `offset` (prediction frame, m): the same shape
// bowed to one side.
cable::Mlp shifted(const cable::Mlp& network, const Eigen::Vector3d& offset) {
  std::vector<cable::MlpLayer> layers = network.layers();
  Eigen::VectorXd& bias = layers.back().bias;
  for (Eigen::Index k = 0; k + 2 < bias.size(); k += 3) bias.segment<3>(k) += offset;
  return cable::Mlp(std::move(layers));
}

TEST(CableCertification, KeepsEveryBranchClear) {
  // A two-branch model (the fixture's network and the same bowed 0.3 m to one side): a box on
  // branch 2's tube, clear of branch 1's and of the links, passes with branch 1 alone and fails
  // with both, naming branch 2.
  const auto robot = testing::barLab();
  const auto one = testing::barLabCableModels(1);
  const int index = cableIndex("robot1_cable");
  const cable::CableModel& first = *one->curves[static_cast<std::size_t>(index)];
  const robot::Cable& hose = robot->cables()[static_cast<std::size_t>(index)];
  const MeshCertifier certifier(robot);
  const TimedTrajectory trajectory = sweep();
  robot::KinematicsWorkspace ws(*robot);
  const Eigen::VectorXd& q0 = trajectory.samples.front().q;
  robot::forwardKinematics(*robot, ws, q0);
  cable::MlpWorkspace mlp;
  const Eigen::Matrix3Xd branch1 = cable::predictedCurve(first, hose, ws, q0, 0, 41, mlp);

  bool planted = false;
  for (const Eigen::Vector3d& offset :
       {Eigen::Vector3d(0, 0, 0.3), Eigen::Vector3d(0, 0, -0.3), Eigen::Vector3d(0.3, 0, 0),
        Eigen::Vector3d(-0.3, 0, 0), Eigen::Vector3d(0, 0.3, 0), Eigen::Vector3d(0, -0.3, 0)}) {
    auto two = std::make_shared<cable::CableModels>(*one);
    two->curves[static_cast<std::size_t>(index)] = std::make_shared<const cable::CableModel>(
        first.robot(), first.cable(), first.inputNames(), first.inputLower(), first.inputUpper(),
        first.basis().nodes(),
        std::vector<cable::Mlp>{first.network(0), shifted(first.network(0), offset)},
        first.figures());
    const cable::CableModel& both = *two->curves[static_cast<std::size_t>(index)];
    const Eigen::Matrix3Xd branch2 = cable::predictedCurve(both, hose, ws, q0, 1, 41, mlp);
    for (const Eigen::Vector3d& p_W : middleOutwards(branch2)) {
      CertifyScene scene = boxAt(p_W);
      if (!certifier.certify(*testing::barLabCollision(), scene, trajectory).collision_free) {
        continue;  // a link touches this box
      }
      scene.cables = one;
      const Certificate single = certifier.certify(*testing::barLabCollision(), scene, trajectory);
      if (!single.collision_free) continue;  // branch 1's tube reaches this box too
      planted = true;
      EXPECT_GT((branch1.colwise() - p_W).colwise().norm().minCoeff(), hose.radius_m);
      scene.cables = two;
      const Certificate c = certifier.certify(*testing::barLabCollision(), scene, trajectory);
      EXPECT_FALSE(c.passed());
      EXPECT_NE(c.violation.find("t = 0 s: robot1_cable (branch 2) touches 'hose_catcher'"),
                std::string::npos)
          << c.violation;
      EXPECT_EQ(c.cable.branch, 2);
      EXPECT_EQ(c.cable.distance_m, 0.0);
      break;
    }
    if (planted) break;
  }
  EXPECT_TRUE(planted) << "no point of branch 2 clear of branch 1's tube and of the links";
}

TEST(CableCertification, CatchesAToolLoopContactInTheBinOfItsGravity) {
  // The loop is its envelope's bin for the direction of gravity seen from link_5 at each
  // configuration, refined by simulating the loop where the bin touches: a box on the loop
  // inside that bin, clear of the links, is caught; a box in the bin away from the loop is not;
  // a box on a sphere of the other bin (pointed away from gravity: never selected in this sweep
  // along y, which keeps the arm's orientation) is not.
  const auto robot = testing::barLab();
  const MeshCertifier certifier(robot);
  const int index = cableIndex("robot1_tool_loop");
  ASSERT_GE(index, 0);
  Eigen::VectorXd start = testing::reachingDown();
  Eigen::VectorXd goal = start;
  goal[1] = 3.0;  // robot1_joint_EA_Y
  const TimedTrajectory trajectory =
      timeParameterize(*robot, straightLine(start, goal, 6, 5.0), 1.0);
  const TimedSample& middle = trajectory.samples[trajectory.samples.size() / 2];
  robot::KinematicsWorkspace ws(*robot);
  robot::forwardKinematics(*robot, ws, middle.q);
  const int frame = robot->cables()[static_cast<std::size_t>(index)].frame_link;
  const Eigen::Isometry3d& X_WF = ws.X_WL(frame);
  const Eigen::Vector3d gravity_F = X_WF.linear().transpose() * Eigen::Vector3d(0, 0, -1);

  // The loop's own rest shapes at the middle configuration (the sweep along y keeps them in
  // link_5): where the bin touches, the certificate simulates the loop, so a box on the loop is
  // caught and a box in the bin away from the loop is not.
  const double q6 = middle.q[robot->cables()[static_cast<std::size_t>(index)].inputs.back()];
  cable::XpbdSettings settings;
  const std::vector<Eigen::Matrix3Xd> rest =
      cable::envelopeRestShapes(*robot, testing::barLabCollision()->spheres(), index, {q6},
                                {gravity_F}, settings, 1, 1);
  ASSERT_EQ(rest.size(), 1u);
  ASSERT_GT(rest[0].cols(), 0);
  // The first bin pointed at gravity, one sphere round the loop's rest shape; the second pointed
  // away, its sphere the first's moved 0.5 m along `shift` (world; chosen below so that the
  // links clear it).
  Eigen::Vector3d around = rest[0].rowwise().mean();
  double reach = 0.0;
  for (Eigen::Index k = 0; k < rest[0].cols(); ++k) {
    reach = std::max(reach, (rest[0].col(k) - around).norm());
  }
  auto withBins = [&](const Eigen::Vector3d& shift) {
    auto models = std::make_shared<cable::CableModels>(*testEnvelopes());
    auto turned =
        std::make_shared<cable::CableEnvelope>(*models->envelopes[static_cast<std::size_t>(index)]);
    turned->bins.resize(2);
    turned->bins[0] = {gravity_F, {{around, reach + 0.06}}};
    turned->bins[1] = {-gravity_F, turned->bins[0].spheres};
    for (geometry::Sphere& sphere : turned->bins[1].spheres) {
      sphere.center += X_WF.linear().transpose() * (0.5 * shift);
    }
    models->envelopes[static_cast<std::size_t>(index)] = turned;
    return std::make_pair(std::shared_ptr<const cable::CableModels>(models),
                          std::shared_ptr<const cable::CableEnvelope>(turned));
  };
  const auto [loops, turned] = withBins(Eigen::Vector3d::UnitZ());
  const std::vector<geometry::Sphere>& chosen = turned->spheresFor(gravity_F, q6);
  ASSERT_EQ(&chosen, &turned->bins[0].spheres);

  // Without an obstacle the loops pass: they lie round their own wrist and tool.
  CertifyScene free;
  free.cables = loops;
  const Certificate clear = certifier.certify(*testing::barLabCollision(), free, trajectory);
  EXPECT_TRUE(clear.collision_free) << clear.violation;
  EXPECT_EQ(clear.cable.branch, 0);
  auto clearOfLinks = [&](const CertifyScene& scene) {
    return certifier.certify(*testing::barLabCollision(), scene, trajectory).collision_free;
  };

  const Eigen::Matrix3Xd loop_W = X_WF * rest[0];
  auto inChosen = [&](const Eigen::Vector3d& p_W) {
    return std::any_of(chosen.begin(), chosen.end(), [&](const geometry::Sphere& c) {
      return (X_WF * c.center - p_W).norm() < c.radius;
    });
  };
  bool planted = false;
  for (const Eigen::Vector3d& p_W : middleOutwards(loop_W)) {
    if (!inChosen(p_W)) continue;
    CertifyScene scene = boxAt(p_W);
    if (!clearOfLinks(scene)) continue;
    planted = true;
    scene.cables = loops;
    const Certificate c = certifier.certify(*testing::barLabCollision(), scene, trajectory);
    EXPECT_FALSE(c.collision_free);
    EXPECT_FALSE(c.passed());
    EXPECT_NE(c.violation.find("robot1_tool_loop touches 'hose_catcher'"), std::string::npos)
        << c.violation;
    EXPECT_EQ(c.envelope.link, "robot1_tool_loop");
    EXPECT_EQ(c.envelope.branch, 0);
    EXPECT_EQ(c.envelope.distance_m, 0.0);
    // The clearance at that configuration names the loop too.
    const std::vector<Eigen::VectorXd> at{middle.q};
    const auto clearance = certifier.clearances(*testing::barLabCollision(), scene, trajectory, at);
    EXPECT_EQ(clearance[0].cable.link, "robot1_tool_loop");
    EXPECT_EQ(clearance[0].cable.distance_m, 0.0);
    break;
  }
  EXPECT_TRUE(planted) << "no point of the loop in its bin whose box the links clear";


  // A box in the bin but away from the loop (in the plane across the sweep): the bin touches,
  // the simulated loop does not.
  bool loose = false;
  std::vector<Eigen::Vector3d> candidates;
  for (const geometry::Sphere& sphere : chosen) {
    for (const Eigen::Vector3d& d : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0),
                                     Eigen::Vector3d(-1, 0, 0), Eigen::Vector3d(0, 0, 1),
                                     Eigen::Vector3d(0, 0, -1)}) {
      candidates.push_back(X_WF * sphere.center + 0.7 * sphere.radius * d);
    }
  }
  for (const Eigen::Vector3d& p_W : candidates) {
    double across = std::numeric_limits<double>::infinity();
    for (Eigen::Index k = 0; k < loop_W.cols(); ++k) {
      const Eigen::Vector3d gap = loop_W.col(k) - p_W;
      across = std::min(across, std::hypot(gap.x(), gap.z()));
    }
    if (across < 0.04 + 0.02 + 0.05) continue;
    CertifyScene scene = boxAt(p_W);
    if (!clearOfLinks(scene)) continue;
    loose = true;
    scene.cables = loops;
    const Certificate c = certifier.certify(*testing::barLabCollision(), scene, trajectory);
    EXPECT_TRUE(c.collision_free) << c.violation;
    EXPECT_GT(c.loop_simulations, 0);
    EXPECT_GT(c.envelope.distance_m, 0.0);
    break;
  }
  EXPECT_TRUE(loose) << "no sphere of the bin away from the loop whose box the links clear";

  bool off_bin = false;
  for (const Eigen::Vector3d& shift : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 0, -1),
                                       Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(-1, 0, 0)}) {
    const auto [shifted, envelope] = withBins(shift);
    for (const geometry::Sphere& sphere : envelope->bins[1].spheres) {
      CertifyScene scene = boxAt(X_WF * sphere.center);
      if (!clearOfLinks(scene)) continue;
      // Clear of the chosen bin's spheres, wherever the sweep takes them (along y).
      const Eigen::Vector3d p_W = X_WF * sphere.center;
      bool near_chosen = false;
      for (const geometry::Sphere& c : chosen) {
        const Eigen::Vector3d gap = X_WF * c.center - p_W;
        near_chosen = near_chosen || std::hypot(gap.x(), gap.z()) < c.radius + 0.05;
      }
      if (near_chosen) continue;
      off_bin = true;
      scene.cables = shifted;
      const Certificate c = certifier.certify(*testing::barLabCollision(), scene, trajectory);
      EXPECT_TRUE(c.collision_free) << c.violation;
      EXPECT_GT(c.cable.distance_m, 0.0);
      break;
    }
    if (off_bin) break;
  }
  EXPECT_TRUE(off_bin) << "no sphere of the other bin whose box the links clear";
}

TEST(CableCertification, AStillArmsCableIsCheckedAgainstTheOtherArmOnly) {
  // robot2 moves, robot1 stands still: robot1's hose is not measured against the scene (a box on
  // it is not reported), but robot2's links sweeping through it are.
  const auto robot = testing::barLab();
  const auto models = barLabLearnedModels();
  const int index = cableIndex("robot1_cable");
  const robot::Cable& hose = robot->cables()[static_cast<std::size_t>(index)];
  Eigen::VectorXd start = testing::reachingDown();
  Eigen::VectorXd goal = start;
  goal[9] = 8.5;  // bridge2 along x, robot1 still
  const TimedTrajectory trajectory =
      timeParameterize(*robot, straightLine(start, goal, 6, 5.0), 1.0);
  robot::KinematicsWorkspace ws(*robot);
  robot::forwardKinematics(*robot, ws, start);
  cable::MlpWorkspace mlp;
  const Eigen::Matrix3Xd curve = cable::predictedCurve(
      *models->curves[static_cast<std::size_t>(index)], hose, ws, start, 0, 21, mlp);
  CertifyScene scene = boxAt(curve.col(10));
  scene.cables = models;
  const MeshCertifier certifier(robot);
  const Certificate c = certifier.certify(*testing::barLabCollision(), scene, trajectory);
  EXPECT_NE(c.cable.other, "hose_catcher");
  EXPECT_EQ(c.violation.find("robot1_cable"), std::string::npos) << c.violation;
}

TEST(CableCertification, RefusesModelsOfAnotherRobotAndEnvelopesOfOtherCables) {
  const auto robot = testing::barLab();
  const MeshCertifier certifier(robot);
  CertifyScene scene;
  scene.cables = std::make_shared<const cable::CableModels>();  // no entry for bar_lab's cables
  try {
    certifier.certify(*testing::barLabCollision(), scene, sweep());
    FAIL() << "no error";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what())
                  .find("expected cable models for 4 cables of bar_lab, got 0 curves"),
              std::string::npos)
        << error.what();
  }
  auto renamed = std::make_shared<cable::CableModels>(*testEnvelopes());
  const std::size_t index = static_cast<std::size_t>(cableIndex("robot1_tool_loop"));
  auto hose = std::make_shared<cable::CableEnvelope>(*renamed->envelopes[index]);
  hose->cable = "hose";
  renamed->envelopes[index] = hose;
  scene.cables = renamed;
  try {
    certifier.certify(*testing::barLabCollision(), scene, sweep());
    FAIL() << "no error";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what())
                  .find("envelope 'hose' on link 'robot1_link_5' is not that of cable "
                        "'robot1_tool_loop'"),
              std::string::npos)
        << error.what();
  }
}

TEST(CableCertification, StopsAtItsDeadlineWithTheCables) {
  const auto robot = testing::barLab();
  const MeshCertifier certifier(robot);
  CertifyScene scene;
  scene.cables = testing::withTestEnvelopes(barLabLearnedModels());
  const Certificate whole = certifier.certify(*testing::barLabCollision(), scene, sweep());
  ASSERT_GT(whole.exact_queries, 32u);
  CertifyOptions late;
  late.termination = Termination::at(std::chrono::steady_clock::now());
  const Certificate c = certifier.certify(*testing::barLabCollision(), scene, sweep(), late);
  EXPECT_EQ(c.ended, Certificate::Ended::kAtDeadline);
  EXPECT_LE(c.exact_queries, 16u);
}

}  // namespace
}  // namespace cast::planning
