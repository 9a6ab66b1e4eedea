// The self-collision term: GPMP2's self-collision hinge (costs::SelfCollisionCost) over the
// allowed sphere pairs at every support state and interpolated point, its margin epsilon_self_m
// grown from a start or goal closer to itself than that.
#include "cast/costs/collision_costs.hpp"
#include "cast/planning/cost_terms.hpp"
#include "cast/planning/gpmp.hpp"

#include <algorithm>
#include <limits>

namespace cast::planning {
namespace {

// The smallest self clearance over the robot's sphere pairs at q (centre distance less both
// radii).
double endSelfClearance(const costs::RobotCollisionModel& robot, const Eigen::VectorXd& q) {
  robot::KinematicsWorkspace ws(robot.robot());
  robot::forwardKinematics(robot.robot(), ws, q);
  const auto spheres = robot.spheres().spheres();
  auto centre = [&](int k) {
    const auto& s = spheres[static_cast<std::size_t>(k)];
    return Eigen::Vector3d(ws.X_WL(s.link) * s.sphere.center);
  };
  double clearance = std::numeric_limits<double>::infinity();
  for (const auto& p : robot.pairs()) {
    for (int a = p.first_a; a < p.first_a + p.count_a; ++a) {
      for (int b = p.first_b; b < p.first_b + p.count_b; ++b) {
        clearance =
            std::min(clearance, (centre(a) - centre(b)).norm() - robot.radius(a) - robot.radius(b));
      }
    }
  }
  return clearance;
}

}  // namespace

std::unique_ptr<CostTermFactors> buildSelfCollisionTerm(const CostTermSetup& setup) {
  const GpmpProblem& problem = setup.problem;
  std::vector<double> margins =
      setup.margins(setup.options.epsilon_self_m, endSelfClearance(*problem.robot, problem.start),
                    endSelfClearance(*problem.robot, problem.goal));
  return ConfigurationCostFactors::atMargins(std::move(margins), setup.sigma, [&](double margin) {
    return std::make_shared<costs::SelfCollisionCost>(problem.robot, margin);
  });
}

}  // namespace cast::planning
