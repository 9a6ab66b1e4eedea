#include "cast/gp/measurement_factor.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <utility>

namespace cast::gp {

MeasuredJoints::MeasuredJoints(int dof_, std::vector<int> joints_, Eigen::VectorXd z_,
                               bool velocities_, int rows)
    : dof(dof_), joints(std::move(joints_)), z(std::move(z_)), velocities(velocities_) {
  auto bad = [](const std::string& what) {
    throw std::invalid_argument("joint measurement: " + what);
  };
  if (joints.empty()) bad("expected at least one joint");
  std::vector<int> sorted = joints;
  std::sort(sorted.begin(), sorted.end());
  if (sorted.front() < 0 || sorted.back() >= dof) {
    bad("joint indices must be in [0, " + std::to_string(dof) + ")");
  }
  if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) bad("a repeated joint");
  const auto expected = static_cast<Eigen::Index>(joints.size()) * (velocities ? 2 : 1);
  if (z.size() != expected || rows != expected) {
    bad("expected " + std::to_string(expected) + " measured values and noise rows, got " +
        std::to_string(z.size()) + " and " + std::to_string(rows));
  }
  if (!z.allFinite()) bad("the measured values must be finite");
}

JointMeasurementFactor::JointMeasurementFactor(int key, int dof, std::vector<int> joints,
                                               Eigen::VectorXd z, bool velocities,
                                               std::shared_ptr<const graph::NoiseModel> noise)
    : graph::UnaryFactor(key, std::move(noise)),
      measured_(dof, std::move(joints), std::move(z), velocities, this->dim()) {}

void JointMeasurementFactor::evaluateError(const graph::StateRef& x, Eigen::Ref<Eigen::VectorXd> e,
                                           graph::BlockRef* H_x, const graph::EvalContext&) const {
  const auto m = static_cast<Eigen::Index>(measured_.joints.size());
  if (H_x != nullptr) H_x->setZero();
  for (Eigen::Index r = 0; r < m; ++r) {
    const int j = measured_.joints[static_cast<std::size_t>(r)];
    for (int part = 0; part < (measured_.velocities ? 2 : 1); ++part) {  // 0: q, 1: qdot
      const Eigen::Index row = r + part * m;
      e[row] = x[part * measured_.dof + j] - measured_.z[row];
      if (H_x != nullptr) (*H_x)(row, part * measured_.dof + j) = 1.0;
    }
  }
}

InterpolatedJointMeasurementFactor::InterpolatedJointMeasurementFactor(
    int key_i, const GpInterpolation& interpolation, int dof, std::vector<int> joints,
    Eigen::VectorXd z, bool velocities, std::shared_ptr<const graph::NoiseModel> noise)
    : graph::BinaryFactor(key_i, key_i + 1, std::move(noise)),
      measured_(dof, std::move(joints), std::move(z), velocities, this->dim()),
      interpolation_(interpolation) {}

void InterpolatedJointMeasurementFactor::evaluateError(const graph::StateRef& x_i,
                                                       const graph::StateRef& x_j,
                                                       Eigen::Ref<Eigen::VectorXd> e,
                                                       graph::BlockRef* H_i, graph::BlockRef* H_j,
                                                       const graph::EvalContext&) const {
  const auto m = static_cast<Eigen::Index>(measured_.joints.size());
  const int dof = measured_.dof;
  const Eigen::Matrix2d& lambda = interpolation_.lambda;
  const Eigen::Matrix2d& psi = interpolation_.psi;
  if (H_i != nullptr) {
    H_i->setZero();
    H_j->setZero();
  }
  for (Eigen::Index r = 0; r < m; ++r) {
    const int j = measured_.joints[static_cast<std::size_t>(r)];
    for (int part = 0; part < (measured_.velocities ? 2 : 1); ++part) {  // 0: q, 1: qdot
      const Eigen::Index row = r + part * m;
      e[row] = lambda(part, 0) * x_i[j] + lambda(part, 1) * x_i[dof + j] + psi(part, 0) * x_j[j] +
               psi(part, 1) * x_j[dof + j] - measured_.z[row];
      if (H_i != nullptr) {
        (*H_i)(row, j) = lambda(part, 0);
        (*H_i)(row, dof + j) = lambda(part, 1);
        (*H_j)(row, j) = psi(part, 0);
        (*H_j)(row, dof + j) = psi(part, 1);
      }
    }
  }
}

}  // namespace cast::gp
