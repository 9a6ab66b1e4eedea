#pragma once
// A simulated heavy cell for executions (only the robot hardware is simulated): it follows the
// commanded joint trajectory the way a gantry cell with heavy arms does, and reports its joints
// as their encoders would.
//   - Gantry lag: every prismatic axis follows its command through a first-order position loop
//     with velocity feedforward, x' = command' + (command - x) / gantry_lag_s (a heavy
//     carriage's servo, 0.08 s by default): it lags where the command accelerates or jumps. The
//     feedforward is how industrial drives run; without it, every re-planned remainder (which
//     starts where the robot is) reset the servo's lead, and a gantry re-planned at 10 Hz moved
//     at under half its commanded speed.
//   - Vibration: a low-frequency sway on every joint (the structure's first mode, 2.5 Hz),
//     amplitude vibration_rad on revolute joints and vibration_m on prismatic ones, its phase
//     per joint from the seed.
//   - Encoder noise: Gaussian, sigma noise_rad / noise_m, below the estimator's default sigmas
//     (api/execution_json.hpp), from a seeded generator of our own (the same numbers on every
//     machine).
// The state advances in 1 ms steps between reports; reports at 10-50 Hz are the use.

#include "cast/robot/robot_model.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <functional>

namespace cast::planning {

struct CellOptions {
  double gantry_lag_s = 0.08;
  double vibration_hz = 2.5;
  double vibration_rad = 2e-4;
  double vibration_m = 2e-4;
  double noise_rad = 5e-5;
  double noise_m = 1e-4;
  std::uint64_t seed = 1;
};

class SimulatedCell {
 public:
  /// Starts at rest at `start` (its command there too).
  /// @throws std::invalid_argument for a start of the wrong size or a negative option.
  SimulatedCell(const robot::RobotModel& model, const Eigen::VectorXd& start,
                const CellOptions& options = {});

  /// Advances to time t (>= the last one) following `command(time)` (the commanded
  /// configuration at execution time `time`), and returns what the encoders read at t.
  Eigen::VectorXd advance(double t, const std::function<Eigen::VectorXd(double)>& command);
  /// The true configuration at the last time (without noise).
  const Eigen::VectorXd& actual() const { return actual_; }

 private:
  double gaussian();

  CellOptions options_;
  Eigen::VectorXd lagged_;  // the prismatic axes' lagged positions (others unused)
  Eigen::VectorXd actual_;
  Eigen::VectorXd phase_;
  Eigen::VectorXd vibration_, noise_;  // per joint amplitude and sigma
  std::vector<bool> prismatic_;
  double t_ = 0.0;
  std::uint64_t state_;
};

}  // namespace cast::planning
