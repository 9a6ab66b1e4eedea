#include "cast/gp/measurement_factor.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <utility>

namespace cast::gp {

JointMeasurementFactor::JointMeasurementFactor(int key, int dof, std::vector<int> joints,
                                               Eigen::VectorXd z, bool velocities,
                                               std::shared_ptr<const graph::NoiseModel> noise)
    : graph::Factor({key}, std::move(noise)),
      dof_(dof),
      joints_(std::move(joints)),
      z_(std::move(z)),
      velocities_(velocities) {
  check();
}

JointMeasurementFactor::JointMeasurementFactor(int key_i, const GpInterpolation& interpolation,
                                               int dof, std::vector<int> joints, Eigen::VectorXd z,
                                               bool velocities,
                                               std::shared_ptr<const graph::NoiseModel> noise)
    : graph::Factor({key_i, key_i + 1}, std::move(noise)),
      dof_(dof),
      joints_(std::move(joints)),
      z_(std::move(z)),
      velocities_(velocities),
      interpolation_(interpolation) {
  check();
}

void JointMeasurementFactor::check() const {
  auto bad = [](const std::string& what) {
    throw std::invalid_argument("joint measurement: " + what);
  };
  if (joints_.empty()) bad("expected at least one joint");
  std::vector<int> sorted = joints_;
  std::sort(sorted.begin(), sorted.end());
  if (sorted.front() < 0 || sorted.back() >= dof_) {
    bad("joint indices must be in [0, " + std::to_string(dof_) + ")");
  }
  if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) bad("a repeated joint");
  const auto rows = static_cast<Eigen::Index>(joints_.size()) * (velocities_ ? 2 : 1);
  if (z_.size() != rows || dim() != rows) {
    bad("expected " + std::to_string(rows) + " measured values and noise rows, got " +
        std::to_string(z_.size()) + " and " + std::to_string(dim()));
  }
  if (!z_.allFinite()) bad("the measured values must be finite");
}

Eigen::VectorXd JointMeasurementFactor::error(const graph::Values& values,
                                              std::vector<Eigen::MatrixXd>* H,
                                              const graph::EvalContext&) const {
  const auto m = static_cast<Eigen::Index>(joints_.size());
  const Eigen::VectorXd& x_i = values[keys()[0]];
  Eigen::VectorXd e(dim());
  if (H != nullptr) {
    for (Eigen::MatrixXd& block : *H) block.setZero();
  }
  for (Eigen::Index r = 0; r < m; ++r) {
    const int j = joints_[static_cast<std::size_t>(r)];
    for (int part = 0; part < (velocities_ ? 2 : 1); ++part) {  // 0: position, 1: velocity
      const Eigen::Index row = r + part * m;
      if (!interpolation_) {
        e[row] = x_i[part * dof_ + j] - z_[row];
        if (H != nullptr) (*H)[0](row, part * dof_ + j) = 1.0;
        continue;
      }
      const Eigen::VectorXd& x_j = values[keys()[1]];
      const Eigen::Matrix2d& lambda = interpolation_->lambda;
      const Eigen::Matrix2d& psi = interpolation_->psi;
      e[row] = lambda(part, 0) * x_i[j] + lambda(part, 1) * x_i[dof_ + j] + psi(part, 0) * x_j[j] +
               psi(part, 1) * x_j[dof_ + j] - z_[row];
      if (H != nullptr) {
        (*H)[0](row, j) = lambda(part, 0);
        (*H)[0](row, dof_ + j) = lambda(part, 1);
        (*H)[1](row, j) = psi(part, 0);
        (*H)[1](row, dof_ + j) = psi(part, 1);
      }
    }
  }
  return e;
}

}  // namespace cast::gp
