// Kinematics benchmarks (Release): FK of all bar_lab links; FK plus Jacobians of 200 points on
// both arms. Each has an in-process baseline so figures can be read as ratios:
//   - FK: the textbook evaluation with 4 x 4 homogeneous matrices per joint;
//   - points: 200 separate dense pointJacobian() calls instead of one batched pass.

#include "cast/robot/builtin_robots.hpp"
#include "cast/robot/kinematics.hpp"

#include <benchmark/benchmark.h>

#include <random>

namespace {

using cast::robot::RobotModel;

const RobotModel& barLab() {
  static const auto model = cast::robot::loadBuiltinRobot("bar_lab");
  return *model;
}

Eigen::VectorXd sampleConfiguration(const RobotModel& model, unsigned seed) {
  std::mt19937 rng(seed);
  Eigen::VectorXd q(model.dof());
  for (int i = 0; i < model.dof(); ++i) {
    const auto& limits = model.actuatedJoint(i).limits;
    q[i] = std::uniform_real_distribution<double>(limits.lower, limits.upper)(rng);
  }
  return q;
}

std::vector<cast::robot::LinkPoint> armPoints(const RobotModel& model, int count) {
  std::vector<int> arm_links;
  for (int l = 0; l < static_cast<int>(model.links().size()); ++l) {
    if (!model.supportingJoints(l).empty()) arm_links.push_back(l);
  }
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> coordinate(-0.3, 0.3);
  std::vector<cast::robot::LinkPoint> points;
  for (int k = 0; k < count; ++k) {
    points.push_back({arm_links[static_cast<std::size_t>(k) % arm_links.size()],
                      Eigen::Vector3d(coordinate(rng), coordinate(rng), coordinate(rng))});
  }
  return points;
}

void BM_ForwardKinematicsAllLinks(benchmark::State& state) {
  const RobotModel& model = barLab();
  cast::robot::KinematicsWorkspace ws(model);
  const Eigen::VectorXd q = sampleConfiguration(model, 1);
  for (auto _ : state) {
    cast::robot::forwardKinematics(model, ws, q);
    benchmark::DoNotOptimize(ws.X_WL(static_cast<int>(model.links().size()) - 1));
  }
}
BENCHMARK(BM_ForwardKinematicsAllLinks);

void BM_Baseline_ForwardKinematicsHomogeneous4x4(benchmark::State& state) {
  const RobotModel& model = barLab();
  const Eigen::VectorXd q = sampleConfiguration(model, 1);
  std::vector<Eigen::Matrix4d> T(model.links().size(), Eigen::Matrix4d::Identity());
  for (auto _ : state) {
    for (std::size_t l = 1; l < model.links().size(); ++l) {
      const auto& joint = model.joints()[model.links()[l].parent_joint];
      Eigen::Matrix4d motion = Eigen::Matrix4d::Identity();
      if (joint.type == cast::robot::JointType::kPrismatic) {
        motion.block<3, 1>(0, 3) = q[joint.q_index] * joint.axis_J;
      } else if (joint.actuated()) {
        motion.block<3, 3>(0, 0) =
            Eigen::AngleAxisd(q[joint.q_index], joint.axis_J).toRotationMatrix();
      }
      T[l] = T[joint.parent_link] * joint.X_PJ.matrix() * motion;
    }
    benchmark::DoNotOptimize(T.back());
  }
}
BENCHMARK(BM_Baseline_ForwardKinematicsHomogeneous4x4);

void BM_FkAndJacobians200Points(benchmark::State& state) {
  const RobotModel& model = barLab();
  cast::robot::KinematicsWorkspace ws(model);
  const cast::robot::PointSet set(model, armPoints(model, 200));
  cast::robot::PointKinematics kin(set);
  const Eigen::VectorXd q = sampleConfiguration(model, 2);
  for (auto _ : state) {
    cast::robot::forwardKinematics(model, ws, q);
    cast::robot::computePointKinematics(model, ws, set, kin);
    benchmark::DoNotOptimize(kin.J_WQ_compact.data());
  }
  state.counters["points"] = 200;
}
BENCHMARK(BM_FkAndJacobians200Points);

void BM_Baseline_FkAndDenseJacobians200SeparateCalls(benchmark::State& state) {
  const RobotModel& model = barLab();
  cast::robot::KinematicsWorkspace ws(model);
  const auto points = armPoints(model, 200);
  std::vector<Eigen::Matrix3Xd> J(points.size(), Eigen::Matrix3Xd(3, model.dof()));
  const Eigen::VectorXd q = sampleConfiguration(model, 2);
  for (auto _ : state) {
    cast::robot::forwardKinematics(model, ws, q);
    for (std::size_t k = 0; k < points.size(); ++k) {
      cast::robot::pointJacobian(model, ws, points[k].link, points[k].p_LQ, J[k]);
    }
    benchmark::DoNotOptimize(J.back().data());
  }
}
BENCHMARK(BM_Baseline_FkAndDenseJacobians200SeparateCalls);

}  // namespace

BENCHMARK_MAIN();
