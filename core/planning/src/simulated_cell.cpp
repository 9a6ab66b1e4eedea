#include "cast/planning/simulated_cell.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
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

}  // namespace

CellOptions CellOptions::ideal() {
  CellOptions out;
  out.gantry_lag_s = out.following_error_s = out.bumps_per_s = out.drop_fraction = 0.0;
  out.vibration_rad = out.vibration_m = out.noise_rad = out.noise_m = 0.0;
  return out;
}

SimulatedCell::SimulatedCell(const robot::RobotModel& model, const Eigen::VectorXd& start,
                             const CellOptions& options)
    : options_(options),
      servo_(start),
      actual_(start),
      velocity_(Eigen::VectorXd::Zero(start.size())),
      lower_(model.lowerLimits()),
      upper_(model.upperLimits()),
      state_(options.seed) {
  const int dof = model.dof();
  if (start.size() != dof || !start.allFinite()) {
    throw std::invalid_argument("simulated cell: expected a finite start of " +
                                std::to_string(dof) + " joint values");
  }
  for (const double v : {options.gantry_lag_s, options.following_error_s, options.bumps_per_s,
                         options.bump_m, options.drop_fraction, options.vibration_hz,
                         options.vibration_rad, options.vibration_m, options.noise_rad,
                         options.noise_m}) {
    if (!(v >= 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument("simulated cell: options must be finite and >= 0");
    }
  }
  if (options.following_error_s > options.gantry_lag_s) {
    throw std::invalid_argument(
        "simulated cell: the following error (" + std::to_string(options.following_error_s) +
        " s) cannot exceed the position loop's time constant (" +
        std::to_string(options.gantry_lag_s) + " s): the feedforward would be negative");
  }
  if (!(options.drop_fraction < 1.0)) {
    throw std::invalid_argument("simulated cell: the drop fraction must be below 1");
  }
  phase_.resize(dof);
  vibration_.resize(dof);
  noise_.resize(dof);
  for (int j = 0; j < dof; ++j) {
    const bool prismatic = model.actuatedJoint(j).type == robot::JointType::kPrismatic;
    if (prismatic) prismatic_.push_back(j);
    phase_[j] = 2.0 * std::numbers::pi * uniform();
    vibration_[j] = prismatic ? options.vibration_m : options.vibration_rad;
    noise_[j] = prismatic ? options.noise_m : options.noise_rad;
  }
  next_bump_t_ = std::numeric_limits<double>::infinity();
  scheduleBump();
}

double SimulatedCell::uniform() {  // in (0, 1)
  return (static_cast<double>(next(state_) >> 11) + 0.5) * 0x1.0p-53;
}

double SimulatedCell::gaussian() {  // Box-Muller
  const double u = uniform();
  const double v = uniform();
  return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * std::numbers::pi * v);
}

void SimulatedCell::scheduleBump() {
  if (options_.bumps_per_s > 0.0 && options_.bump_m > 0.0 && !prismatic_.empty()) {
    const double after = -std::log(uniform()) / options_.bumps_per_s;
    next_bump_t_ = (std::isfinite(next_bump_t_) ? next_bump_t_ : t_) + after;
  }
}

void SimulatedCell::push(int joint, double m) {
  if (std::find(prismatic_.begin(), prismatic_.end(), joint) == prismatic_.end()) {
    throw std::invalid_argument("simulated cell: joint " + std::to_string(joint) +
                                " is not a gantry axis");
  }
  servo_[joint] += m;
  ++bumps_;
}

bool SimulatedCell::delivered() {
  return options_.drop_fraction == 0.0 || uniform() >= options_.drop_fraction;
}

Eigen::VectorXd SimulatedCell::advance(double t,
                                       const std::function<Eigen::VectorXd(double)>& command) {
  if (!(t >= t_)) throw std::invalid_argument("simulated cell: time must not go back");
  const double lag = options_.gantry_lag_s;
  const double feedforward = lag > 0.0 ? 1.0 - options_.following_error_s / lag : 1.0;
  Eigen::VectorXd target = command(t);
  Eigen::VectorXd last_step_from = servo_;
  double last_h = 0.0;
  while (t_ < t) {
    const double h = std::min(kStep_s, t - t_);
    const Eigen::VectorXd before = command(t_);  // the feedforward: the same command's slope
    last_step_from = servo_;
    for (Eigen::Index j = 0; j < servo_.size(); ++j) {
      if (std::find(prismatic_.begin(), prismatic_.end(), j) == prismatic_.end()) {
        last_step_from[j] = before[j];
      }
    }
    last_h = h;
    t_ += h;
    target = command(t_);
    for (const int j : prismatic_) {
      servo_[j] = lag > 0.0 ? servo_[j] + feedforward * (target[j] - before[j]) +
                                  (before[j] - servo_[j]) * (h / lag)
                            : target[j];
    }
    while (t_ >= next_bump_t_) {
      const auto pick = static_cast<std::size_t>(uniform() * static_cast<double>(prismatic_.size()));
      const int j = prismatic_[std::min(pick, prismatic_.size() - 1)];
      double push = uniform() < 0.5 ? -options_.bump_m : options_.bump_m;
      if (servo_[j] + push > upper_[j] || servo_[j] + push < lower_[j]) push = -push;
      servo_[j] += push;
      ++bumps_;
      scheduleBump();
    }
  }
  const double sway = 2.0 * std::numbers::pi * options_.vibration_hz * t_;
  Eigen::VectorXd measured(actual_.size());
  std::size_t p = 0;
  for (Eigen::Index j = 0; j < actual_.size(); ++j) {
    const bool prismatic = p < prismatic_.size() && prismatic_[p] == j;
    if (prismatic) ++p;
    const double base = prismatic ? servo_[j] : target[j];
    if (last_h > 0.0) {
      velocity_[j] = (base - last_step_from[j]) / last_h + 2.0 * std::numbers::pi *
                                                              options_.vibration_hz *
                                                              vibration_[j] * std::cos(sway + phase_[j]);
    }
    actual_[j] = base + vibration_[j] * std::sin(sway + phase_[j]);
    measured[j] = actual_[j] + noise_[j] * gaussian();
  }
  return measured;
}

}  // namespace cast::planning
