#include "cast/planning/simulated_cell.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace cast::planning {
namespace {

constexpr double kStep_s = 1e-3;

// SplitMix64: a fixed sequence for a seed on every machine.
std::uint64_t next(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

double uniform(std::uint64_t& state) {  // in (0, 1)
  return (static_cast<double>(next(state) >> 11) + 0.5) * 0x1.0p-53;
}

}  // namespace

SimulatedCell::SimulatedCell(const robot::RobotModel& model, const Eigen::VectorXd& start,
                             const CellOptions& options)
    : options_(options), lagged_(start), actual_(start), state_(options.seed) {
  const int dof = model.dof();
  if (start.size() != dof || !start.allFinite()) {
    throw std::invalid_argument("simulated cell: expected a finite start of " +
                                std::to_string(dof) + " joint values");
  }
  for (const double v : {options.gantry_lag_s, options.vibration_hz, options.vibration_rad,
                         options.vibration_m, options.noise_rad, options.noise_m}) {
    if (!(v >= 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument("simulated cell: options must be finite and >= 0");
    }
  }
  phase_.resize(dof);
  vibration_.resize(dof);
  noise_.resize(dof);
  for (int j = 0; j < dof; ++j) {
    const bool prismatic = model.actuatedJoint(j).type == robot::JointType::kPrismatic;
    prismatic_.push_back(prismatic);
    phase_[j] = 2.0 * std::numbers::pi * uniform(state_);
    vibration_[j] = prismatic ? options.vibration_m : options.vibration_rad;
    noise_[j] = prismatic ? options.noise_m : options.noise_rad;
  }
}

double SimulatedCell::gaussian() {  // Box-Muller
  const double u = uniform(state_);
  const double v = uniform(state_);
  return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * std::numbers::pi * v);
}

Eigen::VectorXd SimulatedCell::advance(double t,
                                       const std::function<Eigen::VectorXd(double)>& command) {
  if (!(t >= t_)) throw std::invalid_argument("simulated cell: time must not go back");
  Eigen::VectorXd target = command(t);
  while (t_ < t) {
    const double h = std::min(kStep_s, t - t_);
    const Eigen::VectorXd before = command(t_);  // the feedforward: the same command's slope
    t_ += h;
    target = command(t_);
    for (Eigen::Index j = 0; j < lagged_.size(); ++j) {
      if (!prismatic_[static_cast<std::size_t>(j)]) continue;
      lagged_[j] = options_.gantry_lag_s > 0.0
                       ? lagged_[j] + (target[j] - before[j]) +
                             (before[j] - lagged_[j]) * (h / options_.gantry_lag_s)
                       : target[j];
    }
  }
  const double sway = 2.0 * std::numbers::pi * options_.vibration_hz * t_;
  Eigen::VectorXd measured(actual_.size());
  for (Eigen::Index j = 0; j < actual_.size(); ++j) {
    const double base = prismatic_[static_cast<std::size_t>(j)] ? lagged_[j] : target[j];
    actual_[j] = base + vibration_[j] * std::sin(sway + phase_[j]);
    measured[j] = actual_[j] + noise_[j] * gaussian();
  }
  return measured;
}

}  // namespace cast::planning
