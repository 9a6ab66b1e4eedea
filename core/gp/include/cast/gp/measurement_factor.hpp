#pragma once
// A measurement of some joints of a trajectory at any time (STEAP's measurement factor, but not
// only at support states): z holds the measured joints' positions and, optionally, their
// velocities, e = S x(tau) - z, with S selecting those entries of the state. At a support state
// x(tau) is that state (JointMeasurementFactor, unary); between states i and i+1 it is the GP
// interpolation Lambda x_i + Psi x_{i+1} (InterpolatedJointMeasurementFactor on both, H_i =
// S Lambda, H_{i+1} = S Psi).

#include "cast/gp/gp_prior.hpp"

#include "cast/graph/factor.hpp"

#include <Eigen/Core>

#include <memory>
#include <vector>

namespace cast::gp {

/// What a measurement measures: z = [q of `joints`; their qdot if `velocities`] of a state of
/// `dof` joints.
struct MeasuredJoints {
  /// @throws std::invalid_argument for no joints, a joint outside [0, dof), a repeated joint, a
  /// z of a size other than `rows` (joints, or twice that with velocities), or a non-finite z.
  MeasuredJoints(int dof, std::vector<int> joints, Eigen::VectorXd z, bool velocities, int rows);

  int dof;
  std::vector<int> joints;
  Eigen::VectorXd z;
  bool velocities;
};

class JointMeasurementFactor final : public graph::UnaryFactor {
 public:
  /// At support state `key`. @throws std::invalid_argument as MeasuredJoints.
  JointMeasurementFactor(int key, int dof, std::vector<int> joints, Eigen::VectorXd z,
                         bool velocities, std::shared_ptr<const graph::NoiseModel> noise);
  bool linear() const override { return true; }

 private:
  void evaluateError(const graph::StateRef& x, Eigen::Ref<Eigen::VectorXd> e, graph::BlockRef* H_x,
                     const graph::EvalContext& ctx) const override;

  MeasuredJoints measured_;
};

class InterpolatedJointMeasurementFactor final : public graph::BinaryFactor {
 public:
  /// Between support states key_i and key_i + 1 at `interpolation` (GpInterpolation::at).
  /// @throws std::invalid_argument as MeasuredJoints.
  InterpolatedJointMeasurementFactor(int key_i, const GpInterpolation& interpolation, int dof,
                                     std::vector<int> joints, Eigen::VectorXd z, bool velocities,
                                     std::shared_ptr<const graph::NoiseModel> noise);
  bool linear() const override { return true; }

 private:
  void evaluateError(const graph::StateRef& x_i, const graph::StateRef& x_j,
                     Eigen::Ref<Eigen::VectorXd> e, graph::BlockRef* H_i, graph::BlockRef* H_j,
                     const graph::EvalContext& ctx) const override;

  MeasuredJoints measured_;
  GpInterpolation interpolation_;
};

}  // namespace cast::gp
