// The planner over many random problems on bar_lab: success rates above a threshold, and every
// trajectory it returns re-validated here, independently of its certifier, by a dense check of
// every link mesh against the scene, the floor and the other arm.

#include "cast/planning/pipeline.hpp"
#include "cast/robot/robot_spheres.hpp"
#include "support/meshes.hpp"
#include "support/workspace_fixture.hpp"

#include <gtest/gtest.h>

#include <random>

namespace cast::planning {
namespace {

const geometry::TriangleMesh& crate() {
  static const geometry::TriangleMesh mesh = testing::placedBox({0.4, 0.4, 0.3}, {5.97, 2.0, 1.45});
  return mesh;
}

Workspace& crateWorkspace() {
  static Workspace workspace = testing::barLabWorkspace({{"crate", crate()}});
  return workspace;
}

// Every link mesh of the robot, in its link frame, with its name.
struct LinkMesh {
  int link;
  std::string name;
  std::unique_ptr<geometry::MeshBvh> mesh;
};

const std::vector<LinkMesh>& linkMeshes() {
  static const std::vector<LinkMesh> meshes = [] {
    const auto& model = *testing::barLab();
    std::vector<LinkMesh> out;
    for (int l = 0; l < static_cast<int>(model.links().size()); ++l) {
      if (model.links()[l].collision_meshes.empty() || model.supportingJoints(l).empty()) continue;
      out.push_back({l, model.links()[l].name,
                     std::make_unique<geometry::MeshBvh>(robot::linkCollisionMesh(model, l),
                                                         model.links()[l].name)});
    }
    return out;
  }();
  return meshes;
}

// The first contact along the trajectory ("" if none): joints interpolated between samples so
// that no joint moves more than 0.003 (rad or m) per check.
std::string independentContact(const TimedTrajectory& trajectory) {
  const auto& model = *testing::barLab();
  const geometry::MeshBvh box(crate(), "crate");
  robot::KinematicsWorkspace ws(model);
  geometry::DistanceOptions contact_only;  // all that matters here is whether they touch
  contact_only.distance_bound = 0.01;
  auto check = [&](const Eigen::VectorXd& q) -> std::string {
    robot::forwardKinematics(model, ws, q);
    for (const LinkMesh& a : linkMeshes()) {
      const Eigen::Isometry3d& X = ws.X_WL(a.link);
      if (geometry::planeDistance(*a.mesh, X, geometry::Plane::floor()).in_collision()) {
        return a.name + " / floor";
      }
      if (geometry::meshDistance(*a.mesh, X, box, Eigen::Isometry3d::Identity(), contact_only)
              .in_collision) {
        return a.name + " / crate";
      }
      if (a.name.rfind("robot1_", 0) != 0) continue;
      for (const LinkMesh& b : linkMeshes()) {
        if (b.name.rfind("robot2_", 0) != 0) continue;
        if (geometry::meshDistance(*a.mesh, X, *b.mesh, ws.X_WL(b.link), contact_only)
                .in_collision) {
          return a.name + " / " + b.name;
        }
      }
    }
    return "";
  };
  const auto& samples = trajectory.samples;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const Eigen::VectorXd delta = k == 0 ? Eigen::VectorXd::Zero(model.dof())
                                         : Eigen::VectorXd(samples[k].q - samples[k - 1].q);
    const int steps = std::max(1, static_cast<int>(std::ceil(delta.cwiseAbs().maxCoeff() / 0.003)));
    for (int s = 1; s <= steps; ++s) {
      const Eigen::VectorXd q = samples[k].q - delta * (1.0 - static_cast<double>(s) / steps);
      const std::string contact = check(q);
      if (!contact.empty()) return "t = " + std::to_string(samples[k].t) + ": " + contact;
    }
  }
  return "";
}

// A random collision-free configuration of `group` near the work area.
Eigen::VectorXd randomGoal(const MotionScene& scene, const Eigen::VectorXd& start,
                           const std::string& group, std::mt19937& rng) {
  const auto& model = scene.robot->robot();
  const robot::Group& g = *model.findGroup(group);
  std::uniform_real_distribution<double> x(3.0, 8.0), y(1.0, 4.0), z(0.4, 1.5), turn(-0.6, 0.6);
  for (int attempt = 0; attempt < 200; ++attempt) {
    Eigen::VectorXd q = start;
    q[g.q_indices[0]] = x(rng);
    q[g.q_indices[1]] = y(rng);
    q[g.q_indices[2]] = z(rng);
    for (std::size_t j = 3; j < 9; ++j) q[g.q_indices[j]] += turn(rng);
    if (model.withinLimits(q) && sphereStateValid(*scene.robot, *scene.field, q)) {
      Eigen::VectorXd out(9);
      for (std::size_t j = 0; j < 9; ++j) out[static_cast<Eigen::Index>(j)] = q[g.q_indices[j]];
      return out;
    }
  }
  ADD_FAILURE() << "no random goal found";
  return start.head(9);
}

TEST(PlannerStatistics, RandomTransitsOfOneArmAroundACrate) {
  const MotionScene scene = crateWorkspace().motionScene({}, {"robot1"}, {});
  Eigen::VectorXd start = testing::reachingDown();
  start[0] = 3.5;
  int succeeded = 0;
  const int trials = 8;
  for (int trial = 0; trial < trials; ++trial) {
    std::mt19937 rng(100 + trial);
    const Eigen::VectorXd goal = randomGoal(scene, start, "robot1", rng);
    PlanOptions options;
    options.ik.random_seed = static_cast<unsigned>(trial);
    const PlanResult result =
        planMotion(scene, start, {{"robot1", GroupGoal::toConfiguration(goal)}}, options);
    if (result.status != PlanStatus::kSucceeded) continue;
    ++succeeded;
    EXPECT_EQ(independentContact(result.trajectory), "") << "trial " << trial;
    EXPECT_LT((result.trajectory.samples.back().q.head(9) - goal).cwiseAbs().maxCoeff(), 1e-6);
  }
  EXPECT_GE(succeeded, trials - 1) << succeeded << " of " << trials;
}

TEST(PlannerStatistics, RandomTransitsOfBothArms) {
  const MotionScene scene = crateWorkspace().motionScene({}, {"robot1", "robot2"}, {});
  Eigen::VectorXd start = testing::reachingDown();
  start[0] = 3.5;
  start[10] = 3.0;  // robot2 away from the fence
  int succeeded = 0;
  const int trials = 4;
  for (int trial = 0; trial < trials; ++trial) {
    std::mt19937 rng(200 + trial);
    const Eigen::VectorXd goal1 = randomGoal(scene, start, "robot1", rng);
    Eigen::VectorXd with1 = start;
    with1.head(9) = goal1;
    Eigen::VectorXd goal2 = randomGoal(scene, with1, "robot2", rng);
    goal2[0] = std::max(goal2[0], goal1[0] + 1.5);  // the bridges cannot pass each other
    const PlanResult result = planMotion(scene, start,
                                         {{"robot1", GroupGoal::toConfiguration(goal1)},
                                          {"robot2", GroupGoal::toConfiguration(goal2)}});
    if (result.status == PlanStatus::kGoalInCollision) continue;  // the pair of goals clashed
    if (result.status != PlanStatus::kSucceeded) {
      ADD_FAILURE() << "trial " << trial << ": " << planStatusName(result.status) << " "
                    << result.message;
      continue;
    }
    ++succeeded;
    EXPECT_EQ(independentContact(result.trajectory), "") << "trial " << trial;
  }
  EXPECT_GE(succeeded, trials / 2) << succeeded << " of " << trials;
}

}  // namespace
}  // namespace cast::planning
