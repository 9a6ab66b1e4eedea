// The obstacle term: GPMP2's obstacle hinge (costs::ObstacleCost) at every support state and
// interpolated point, its margin epsilon_obstacle_m grown from a close start or goal.
#include "cast/costs/collision_costs.hpp"
#include "cast/planning/cost_terms.hpp"
#include "cast/planning/gpmp.hpp"

#include <algorithm>
#include <limits>

namespace cast::planning {
namespace {

// The smallest obstacle clearance of the robot's obstacle spheres at q, as the obstacle cost
// measures it (field distance less its interpolation bound, less the radius).
double endClearance(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field,
                    const Eigen::VectorXd& q) {
  robot::KinematicsWorkspace ws(robot.robot());
  robot::forwardKinematics(robot.robot(), ws, q);
  double clearance = std::numeric_limits<double>::infinity();
  const auto spheres = robot.spheres().spheres();
  for (int k : robot.obstacleSpheres()) {
    const auto& s = spheres[static_cast<std::size_t>(k)];
    clearance = std::min(clearance, field.distance(ws.X_WL(s.link) * s.sphere.center) -
                                        field.interpolationBound() - s.sphere.radius);
  }
  return clearance;
}

}  // namespace

std::unique_ptr<CostTermFactors> buildObstacleTerm(const CostTermSetup& setup) {
  const GpmpProblem& problem = setup.problem;
  std::vector<double> margins = setup.margins(
      setup.options.epsilon_obstacle_m, endClearance(*problem.robot, *problem.field, problem.start),
      endClearance(*problem.robot, *problem.field, problem.goal));
  return ConfigurationCostFactors::atMargins(std::move(margins), setup.sigma, [&](double margin) {
    return std::make_shared<costs::ObstacleCost>(problem.robot, problem.field, margin);
  });
}

}  // namespace cast::planning
