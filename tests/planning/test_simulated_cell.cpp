// The simulated cell: it follows its command exactly without lag, sway and noise; the gantry's
// lag is first order with the given time constant; the encoder noise has the given sigma; the
// same seed gives the same readings.

#include "cast/planning/simulated_cell.hpp"

#include "support/collision_fixture.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace cast::planning {
namespace {

const robot::RobotModel& model() {
  return testing::barLabCollision()->robot();
}

TEST(SimulatedCell, WithoutLagSwayAndNoiseItReadsItsCommand) {
  CellOptions ideal;
  ideal.gantry_lag_s = ideal.vibration_rad = ideal.vibration_m = 0.0;
  ideal.noise_rad = ideal.noise_m = 0.0;
  const Eigen::VectorXd start = testing::reachingDown();
  SimulatedCell cell(model(), start, ideal);
  auto command = [&](double t) {
    Eigen::VectorXd q = start;
    q[0] += 0.1 * t;
    q[3] += 0.2 * t;
    return q;
  };
  for (const double t : {0.02, 0.5, 1.3}) EXPECT_EQ(cell.advance(t, command), command(t));
  EXPECT_THROW(cell.advance(1.0, command), std::invalid_argument);
}

TEST(SimulatedCell, TheGantryLagsFirstOrderAndTheArmDoesNot) {
  CellOptions lag;
  lag.vibration_rad = lag.vibration_m = lag.noise_rad = lag.noise_m = 0.0;
  const Eigen::VectorXd start = testing::reachingDown();
  SimulatedCell cell(model(), start, lag);
  auto step = [&](double) {
    Eigen::VectorXd q = start;
    q[0] += 1.0;  // bridge1_joint_EA_X, prismatic
    q[3] += 1.0;  // robot1_joint_1, revolute
    return q;
  };
  const Eigen::VectorXd at_tau = cell.advance(lag.gantry_lag_s, step);
  EXPECT_NEAR(at_tau[0] - start[0], 1.0 - std::exp(-1.0), 3e-3);
  EXPECT_DOUBLE_EQ(at_tau[3] - start[3], 1.0);
  const Eigen::VectorXd later = cell.advance(10 * lag.gantry_lag_s, step);
  EXPECT_NEAR(later[0] - start[0], 1.0, 1e-4);
}

TEST(SimulatedCell, AGantryReCommandedFromWhereItIsKeepsItsSpeed) {
  // A ramp at 0.5 m/s, commanded afresh every 0.1 s from where the carriage is (as each
  // re-planned remainder starts at the estimate): the feedforward keeps the speed (a pure lag
  // reset the lead every time and moved at 43 % of it).
  CellOptions lag;
  lag.vibration_rad = lag.vibration_m = lag.noise_rad = lag.noise_m = 0.0;
  const Eigen::VectorXd start = testing::reachingDown();
  SimulatedCell cell(model(), start, lag);
  const double speed = 0.5;
  double from_t = 0.0;
  Eigen::VectorXd from_q = start;
  for (int k = 1; k <= 20; ++k) {
    const double t = 0.1 * k;
    const Eigen::VectorXd q = cell.advance(t, [&](double time) {
      Eigen::VectorXd c = from_q;
      c[0] += speed * (time - from_t);
      return c;
    });
    from_t = t;
    from_q = q;
  }
  EXPECT_NEAR(cell.actual()[0] - start[0], speed * 2.0, 1e-9);
}

TEST(SimulatedCell, EncoderNoiseHasItsSigmaAndTheSeedFixesIt) {
  CellOptions noisy;
  noisy.gantry_lag_s = noisy.vibration_rad = noisy.vibration_m = 0.0;
  const Eigen::VectorXd start = testing::reachingDown();
  SimulatedCell a(model(), start, noisy);
  SimulatedCell b(model(), start, noisy);
  noisy.seed = 2;
  SimulatedCell c(model(), start, noisy);
  auto hold = [&](double) { return start; };
  double sum_rad = 0.0, sum_m = 0.0;
  const int n = 4000;
  bool differs = false;
  for (int i = 1; i <= n; ++i) {
    const Eigen::VectorXd ra = a.advance(0.02 * i, hold);
    EXPECT_EQ(ra, b.advance(0.02 * i, hold));
    differs = differs || ra != c.advance(0.02 * i, hold);
    sum_rad += std::pow(ra[3] - start[3], 2);
    sum_m += std::pow(ra[0] - start[0], 2);
  }
  EXPECT_TRUE(differs);
  EXPECT_NEAR(std::sqrt(sum_rad / n), noisy.noise_rad, 0.05 * noisy.noise_rad);
  EXPECT_NEAR(std::sqrt(sum_m / n), noisy.noise_m, 0.05 * noisy.noise_m);
}

TEST(SimulatedCell, TheSwayHasItsAmplitude) {
  CellOptions sway;
  sway.gantry_lag_s = sway.noise_rad = sway.noise_m = 0.0;
  const Eigen::VectorXd start = testing::reachingDown();
  SimulatedCell cell(model(), start, sway);
  auto hold = [&](double) { return start; };
  double most = 0.0;
  for (int i = 1; i <= 400; ++i) {
    most = std::max(most, std::abs(cell.advance(0.005 * i, hold)[4] - start[4]));
  }
  EXPECT_NEAR(most, sway.vibration_rad, 0.02 * sway.vibration_rad);
}

}  // namespace
}  // namespace cast::planning
