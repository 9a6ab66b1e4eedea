#pragma once
// A simulated heavy cell for executions (only the robot hardware is simulated): it follows the
// commanded joint trajectory the way a gantry cell with heavy arms does, and reports its joints
// as their encoders would.
//   - Gantry servos: every prismatic axis follows its command through a position loop (time
//     constant gantry_lag_s, 0.08 s) with partial velocity feedforward,
//       x' = k cmd' + (cmd - x) / gantry_lag_s,   k = 1 - following_error_s / gantry_lag_s,
//     so at a steady speed v the carriage lags its command by following_error_s * v (0.02 s:
//     2 cm at 1 m/s, a heavy X carriage at speed), and more where the command accelerates. With
//     following_error_s 0 the feedforward is complete (k = 1) and only accelerations lag. A
//     remainder that starts where the carriage is takes its position error away, so the lag
//     builds up again after every re-plan (docs/execution.md, "A lagging cell").
//   - Bumps: at random times (a Poisson process, bumps_per_s) one gantry axis, chosen at random,
//     is pushed bump_m one way or the other (away from its end of travel, the joint limit, when
//     that is nearer); its servo pulls it back.
//   - Vibration: a low-frequency sway on every joint (the structure's first mode, 2.5 Hz),
//     amplitude vibration_rad on revolute joints and vibration_m on prismatic ones, its phase
//     per joint from the seed.
//   - Encoder noise: Gaussian, sigma noise_rad / noise_m, below the estimator's default sigmas
//     (api/execution_json.hpp).
//   - Dropped readings: each reading is lost on its way with probability drop_fraction
//     (delivered()).
// Every random draw comes from one seeded generator of our own (the same numbers on every
// machine). The state advances in 1 ms steps between reports; reports at 4-50 Hz are the use.

#include "cast/robot/robot_model.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <functional>

namespace cast::planning {

struct CellOptions {
  double gantry_lag_s = 0.08;
  double following_error_s = 0.02;  ///< steady lag per speed, s (<= gantry_lag_s)
  double bumps_per_s = 0.1;
  double bump_m = 0.03;
  double drop_fraction = 0.02;
  double vibration_hz = 2.5;
  double vibration_rad = 2e-4;
  double vibration_m = 2e-4;
  double noise_rad = 5e-5;
  double noise_m = 1e-4;
  std::uint64_t seed = 1;

  /// No lag, bumps, drops, sway or noise: the cell reads its command.
  static CellOptions ideal();
};

class SimulatedCell {
 public:
  /// Starts at rest at `start` (its command there too).
  /// @throws std::invalid_argument for a start of the wrong size, a negative or non-finite
  ///   option, a following error above the loop's time constant or a drop fraction of 1 or more.
  SimulatedCell(const robot::RobotModel& model, const Eigen::VectorXd& start,
                const CellOptions& options = {});

  /// Advances to time t (>= the last one) following `command(time)` (the commanded
  /// configuration at execution time `time`), and returns what the encoders read at t.
  Eigen::VectorXd advance(double t, const std::function<Eigen::VectorXd(double)>& command);
  /// Whether the last reading reaches the planner (false with probability drop_fraction).
  bool delivered();
  /// Bumps one gantry axis by `m` now (as a random bump does); its servo pulls it back.
  /// @throws std::invalid_argument for a joint that is not prismatic.
  void push(int joint, double m);
  /// The true configuration at the last time (without noise).
  const Eigen::VectorXd& actual() const { return actual_; }
  /// The true velocity at the last time (over the last step, sway included).
  const Eigen::VectorXd& velocity() const { return velocity_; }
  /// Bumps so far.
  int bumps() const { return bumps_; }

 private:
  double uniform();
  double gaussian();
  void scheduleBump();

  CellOptions options_;
  Eigen::VectorXd servo_;  // the prismatic axes' positions before sway (others unused)
  Eigen::VectorXd actual_;
  Eigen::VectorXd velocity_;
  Eigen::VectorXd phase_;
  Eigen::VectorXd vibration_, noise_;  // per joint amplitude and sigma
  std::vector<int> prismatic_;         // their indices
  Eigen::VectorXd lower_, upper_;      // the joint limits
  double t_ = 0.0;
  double next_bump_t_;
  int bumps_ = 0;
  std::uint64_t state_;
};

}  // namespace cast::planning
