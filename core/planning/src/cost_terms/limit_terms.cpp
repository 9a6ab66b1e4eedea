// The limit terms: joint position hinges (costs::JointLimitCost, limit_margin inside the limits)
// and joint velocity hinges (costs::VelocityLimitFactor, at velocity_scale of the limits), both at
// the support states only (the optimizer also projects every iterate into the position limits).
#include "cast/costs/collision_costs.hpp"
#include "cast/costs/cost_factors.hpp"
#include "cast/planning/cost_terms.hpp"
#include "cast/planning/gpmp.hpp"

namespace cast::planning {
namespace {

class VelocityLimitFactors final : public CostTermFactors {
 public:
  VelocityLimitFactors(Eigen::VectorXd v_max, double sigma)
      : v_max_(std::move(v_max)),
        noise_(graph::NoiseModel::isotropic(static_cast<int>(v_max_.size()), sigma)) {}
  void atState(int i, FactorList& out) const override {
    out.push_back(std::make_shared<costs::VelocityLimitFactor>(i, v_max_, noise_));
  }

 private:
  Eigen::VectorXd v_max_;
  std::shared_ptr<const graph::NoiseModel> noise_;
};

}  // namespace

std::unique_ptr<CostTermFactors> buildJointLimitTerm(const CostTermSetup& setup) {
  auto cost = std::make_shared<costs::JointLimitCost>(setup.problem.robot->robot(),
                                                      setup.options.limit_margin);
  return std::make_unique<ConfigurationCostFactors>(ConfigurationCostFactors::Costs{cost},
                                                    setup.sigma, false);
}

std::unique_ptr<CostTermFactors> buildVelocityLimitTerm(const CostTermSetup& setup) {
  const robot::RobotModel& robot = setup.problem.robot->robot();
  Eigen::VectorXd v_max(robot.dof());
  for (int i = 0; i < robot.dof(); ++i) {
    v_max[i] = setup.options.velocity_scale * robot.actuatedJoint(i).limits.velocity;
  }
  return std::make_unique<VelocityLimitFactors>(std::move(v_max), setup.sigma);
}

}  // namespace cast::planning
