#include "cast/planning/rrt_seed.hpp"

#include "ompl_subspace.hpp"

#include <ompl/geometric/PathSimplifier.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <sstream>
#include <stdexcept>

namespace cast::planning {
namespace og = ompl::geometric;

const char* rrtStatusName(RrtStatus status) {
  switch (status) {
    case RrtStatus::kExactSolution: return "exact_solution";
    case RrtStatus::kTimeout: return "timeout";
    case RrtStatus::kCancelled: return "cancelled";
    case RrtStatus::kInvalidStart: return "invalid_start";
    case RrtStatus::kInvalidGoal: return "invalid_goal";
    case RrtStatus::kFailed: return "failed";
  }
  return "unknown";
}

RrtResult rrtConnect(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field,
                     const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                     const RrtOptions& options, std::vector<int> joints) {
  const auto begin = std::chrono::steady_clock::now();
  internal::SubspaceRrtConnect rrt(robot, field, start, goal, options, std::move(joints));
  RrtResult result;
  auto elapsedMs = [&] {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin)
        .count();
  };
  if (rrt.checker().motionValid(start, goal)) {  // nothing in the way: no search
    result.status = RrtStatus::kExactSolution;
    result.path = {start, goal};
    result.states = 2;
    result.state_checks = rrt.checker().stateChecks();
    result.planning_ms = result.search_ms = elapsedMs();
    return result;
  }
  result.status = rrt.solve(options.termination);
  result.search_ms = elapsedMs();
  result.states = rrt.treeStates();
  if (result.solved()) {
    og::PathGeometric& path = rrt.solutionPath();
    // Light simplification: OMPL's vertex reduction and random shortcuts (checked with the same
    // motion validator), then the deterministic pass below.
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
      while (j > i + 1 && !rrt.checker().motionValid(raw[i], raw[j])) --j;
      result.path.push_back(raw[j]);
      i = j;
    }
  }
  result.planning_ms = elapsedMs();
  result.state_checks = rrt.checker().stateChecks();
  if (!result.solved()) {
    std::ostringstream text;
    text.precision(3);
    text << "no path found in " << result.planning_ms / 1000.0 << " s (" << result.states
         << " states explored";
    if (rrt.approximate()) text << ", only an approximate one";
    text << ")";
    const std::string blocking = rrt.checker().blockingSummary();
    if (!blocking.empty()) text << "; most often blocked: " << blocking;
    result.message = text.str();
  }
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
