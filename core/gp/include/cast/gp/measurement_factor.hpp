#pragma once
// A measurement of some joints of a trajectory at any time (STEAP's measurement factor, but not
// only at support states): z holds the measured joints' positions and, optionally, their
// velocities, e = S x(tau) - z, with S selecting those entries of the state. At a support state
// x(tau) is that state (a unary factor); between states i and i+1 it is the GP interpolation
// Lambda x_i + Psi x_{i+1}, so the factor touches both (H_i = S Lambda, H_{i+1} = S Psi).

#include "cast/gp/gp_prior.hpp"

#include "cast/graph/factor.hpp"

#include <Eigen/Core>

#include <memory>
#include <optional>
#include <vector>

namespace cast::gp {

class JointMeasurementFactor final : public graph::Factor {
 public:
  /// At support state `key`: z = [q of `joints`; their qdot if `velocities`].
  /// @throws std::invalid_argument for no joints, a joint outside [0, dof), a repeated joint, a
  /// z of a size other than the noise model's (joints, or twice that with velocities), or a
  /// non-finite z.
  JointMeasurementFactor(int key, int dof, std::vector<int> joints, Eigen::VectorXd z,
                         bool velocities, std::shared_ptr<const graph::NoiseModel> noise);
  /// Between support states key_i and key_i + 1 at `interpolation` (GpInterpolation::at).
  JointMeasurementFactor(int key_i, const GpInterpolation& interpolation, int dof,
                         std::vector<int> joints, Eigen::VectorXd z, bool velocities,
                         std::shared_ptr<const graph::NoiseModel> noise);

  Eigen::VectorXd error(const graph::Values& values, std::vector<Eigen::MatrixXd>* H,
                        const graph::EvalContext& ctx) const override;
  bool linear() const override { return true; }

 private:
  void check() const;

  int dof_;
  std::vector<int> joints_;
  Eigen::VectorXd z_;
  bool velocities_;
  std::optional<GpInterpolation> interpolation_;  // none: at a support state
};

}  // namespace cast::gp
