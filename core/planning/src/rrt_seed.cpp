#include "cast/planning/rrt_seed.hpp"

#include "ompl_subspace.hpp"

#include <ompl/geometric/PathSimplifier.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>

namespace cast::planning {
namespace ob = ompl::base;
namespace og = ompl::geometric;

bool sphereStateValid(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field,
                      const Eigen::VectorXd& q) {
  // One workspace per thread, remade for another robot.
  thread_local std::unique_ptr<robot::KinematicsWorkspace> ws;
  thread_local const robot::RobotModel* ws_model = nullptr;
  thread_local std::size_t ws_links = 0;
  if (!ws || ws_model != &robot.robot() || ws_links != robot.robot().links().size()) {
    ws = std::make_unique<robot::KinematicsWorkspace>(robot.robot());
    ws_model = &robot.robot();
    ws_links = robot.robot().links().size();
  }
  robot::forwardKinematics(robot.robot(), *ws, q);
  const auto spheres = robot.spheres().spheres();
  auto centre = [&](int k) {
    const auto& s = spheres[static_cast<std::size_t>(k)];
    return Eigen::Vector3d(ws->X_WL(s.link) * s.sphere.center);
  };
  for (int k : robot.obstacleSpheres()) {
    if (field.distance(centre(k)) - field.interpolationBound() < robot.radius(k)) return false;
  }
  for (const auto& p : robot.pairs()) {
    const Eigen::Vector3d ba = ws->X_WL(p.link_a) * robot.boundCenter(p.link_a);
    const Eigen::Vector3d bb = ws->X_WL(p.link_b) * robot.boundCenter(p.link_b);
    if ((ba - bb).norm() >= robot.boundRadius(p.link_a) + robot.boundRadius(p.link_b)) continue;
    for (int s = p.first_a; s < p.first_a + p.count_a; ++s) {
      const Eigen::Vector3d cs = centre(s);
      for (int t = p.first_b; t < p.first_b + p.count_b; ++t) {
        if ((cs - centre(t)).norm() < robot.radius(s) + robot.radius(t)) return false;
      }
    }
  }
  return true;
}

std::string sphereConflict(const costs::RobotCollisionModel& robot,
                           const geometry::DistanceField& field, const Eigen::VectorXd& q) {
  robot::KinematicsWorkspace ws(robot.robot());
  robot::forwardKinematics(robot.robot(), ws, q);
  const auto spheres = robot.spheres().spheres();
  const auto links = robot.robot().links();
  auto centre = [&](int k) {
    const auto& s = spheres[static_cast<std::size_t>(k)];
    return Eigen::Vector3d(ws.X_WL(s.link) * s.sphere.center);
  };
  double deepest = 0.0;
  std::string text;
  for (int k : robot.obstacleSpheres()) {
    const double depth = robot.radius(k) - (field.distance(centre(k)) - field.interpolationBound());
    if (depth > deepest) {
      deepest = depth;
      text = links[spheres[static_cast<std::size_t>(k)].link].name + " reaches " +
             std::to_string(depth) + " m into the scene";
    }
  }
  for (const auto& p : robot.pairs()) {
    for (int s = p.first_a; s < p.first_a + p.count_a; ++s) {
      for (int t = p.first_b; t < p.first_b + p.count_b; ++t) {
        const double depth = robot.radius(s) + robot.radius(t) - (centre(s) - centre(t)).norm();
        if (depth > deepest) {
          deepest = depth;
          text = links[p.link_a].name + " overlaps " + links[p.link_b].name + " by " +
                 std::to_string(depth) + " m";
        }
      }
    }
  }
  return text;
}

RrtResult rrtConnect(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field,
                     const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                     const RrtOptions& options, std::vector<int> joints) {
  const auto begin = std::chrono::steady_clock::now();
  internal::SubspaceRrtConnect rrt(robot, field, start, goal, options, std::move(joints));
  RrtResult result;
  const ob::PlannerStatus status = rrt.solve(options.time_limit_s, options.cancel);
  result.status = status.asString();
  result.success = status == ob::PlannerStatus::EXACT_SOLUTION;
  if (result.success) {
    og::PathGeometric& path = rrt.solutionPath();
    // Light simplification: OMPL's vertex reduction and random shortcuts (checked with the same
    // dense motion validator), then the deterministic pass below.
    internal::SeededPathSimplifier simplifier(rrt.spaceInformation(), options.seed);
    simplifier.reduceVertices(path);
    simplifier.shortcutPath(path);
    const std::vector<Eigen::VectorXd> raw = rrt.fullPath(path);
    // Light, deterministic shortcutting: from each kept waypoint jump to the farthest one that
    // can be reached directly.
    std::size_t i = 0;
    result.path.push_back(raw.front());
    while (i + 1 < raw.size()) {
      std::size_t j = raw.size() - 1;
      while (j > i + 1 && !internal::motionValid(robot, field, raw[i], raw[j], rrt.fullReach(),
                                                 options.max_step_m)) {
        --j;
      }
      result.path.push_back(raw[j]);
      i = j;
    }
  }
  result.planning_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin).count();
  return result;
}

double pathLength(const std::vector<Eigen::VectorXd>& path) {
  double length = 0.0;
  for (std::size_t i = 1; i < path.size(); ++i) length += (path[i] - path[i - 1]).norm();
  return length;
}

std::vector<Eigen::VectorXd> resamplePath(const std::vector<Eigen::VectorXd>& path,
                                          int support_states, double duration_s) {
  if (path.size() < 2 || support_states < 2 || !(duration_s > 0.0)) {
    throw std::invalid_argument("resamplePath: need 2 waypoints, 2 states and a duration");
  }
  const auto dof = path.front().size();
  std::vector<double> arc{0.0};
  for (std::size_t i = 1; i < path.size(); ++i)
    arc.push_back(arc.back() + (path[i] - path[i - 1]).norm());
  const double length = arc.back();
  std::vector<Eigen::VectorXd> states;
  for (int n = 0; n < support_states; ++n) {
    const double s = length * n / (support_states - 1);
    std::size_t i = 1;
    while (i + 1 < path.size() && arc[i] < s) ++i;
    const double segment = arc[i] - arc[i - 1];
    const double f = segment > 0.0 ? std::clamp((s - arc[i - 1]) / segment, 0.0, 1.0) : 0.0;
    Eigen::VectorXd x(2 * dof);
    x.head(dof) = path[i - 1] + f * (path[i] - path[i - 1]);
    const bool end = n == 0 || n == support_states - 1;
    x.tail(dof) = end || segment <= 0.0
                      ? Eigen::VectorXd::Zero(dof)
                      : Eigen::VectorXd((path[i] - path[i - 1]) / segment * (length / duration_s));
    states.push_back(x);
  }
  return states;
}

}  // namespace cast::planning
