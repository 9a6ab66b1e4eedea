// The simulated cell: it follows its command exactly without lag, sway and noise; the gantry's
// servo is first order with the given time constant and lags a steady speed by the following
// error; bumps push one gantry axis by their size and its servo pulls it back; readings are
// dropped at the given fraction; the encoder noise has the given sigma; the same seed gives the
// same readings.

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
  const CellOptions ideal = CellOptions::ideal();
  const Eigen::VectorXd start = testing::reachingDown();
  SimulatedCell cell(model(), start, ideal);
  auto command = [&](double t) {
    Eigen::VectorXd q = start;
    q[0] += 0.1 * t;
    q[3] += 0.2 * t;
    return q;
  };
  for (const double t : {0.02, 0.5, 1.3}) {
    EXPECT_EQ(cell.advance(t, command), command(t));
    EXPECT_TRUE(cell.delivered());
  }
  EXPECT_THROW(cell.advance(1.0, command), std::invalid_argument);
  EXPECT_EQ(cell.bumps(), 0);
}

// The servo without sway, noise, bumps or drops.
CellOptions servoOnly(double following_error_s) {
  CellOptions out = CellOptions::ideal();
  out.gantry_lag_s = 0.08;
  out.following_error_s = following_error_s;
  return out;
}

TEST(SimulatedCell, TheGantryLagsFirstOrderAndTheArmDoesNot) {
  const CellOptions lag = servoOnly(0.02);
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
  const CellOptions lag = servoOnly(0.0);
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

TEST(SimulatedCell, AtASteadySpeedTheGantryLagsByItsFollowingError) {
  // 2 cm at 1 m/s by default; at 0.5 m/s, after ten time constants, 1 cm behind its command.
  const CellOptions lag = servoOnly(CellOptions{}.following_error_s);
  EXPECT_DOUBLE_EQ(lag.following_error_s, 0.02);
  const Eigen::VectorXd start = testing::reachingDown();
  SimulatedCell cell(model(), start, lag);
  auto ramp = [&](double t) {
    Eigen::VectorXd q = start;
    q[0] += 0.5 * t;
    q[3] += 0.5 * t;  // the arm follows exactly
    return q;
  };
  const Eigen::VectorXd at = cell.advance(1.0, ramp);
  EXPECT_NEAR(ramp(1.0)[0] - at[0], 0.5 * 0.02, 1e-5);
  EXPECT_DOUBLE_EQ(at[3], ramp(1.0)[3]);
  // Re-commanded from where it is every 0.25 s, its position error is taken away each time:
  // it falls behind the ramp by about one following error per re-command.
  SimulatedCell again(model(), start, lag);
  double from_t = 0.0;
  Eigen::VectorXd from_q = start;
  for (int k = 1; k <= 8; ++k) {
    const double t = 0.25 * k;
    from_q = again.advance(t, [&](double time) {
      Eigen::VectorXd c = from_q;
      c[0] += 0.5 * (time - from_t);
      return c;
    });
    from_t = t;
  }
  const double behind = 0.5 * 2.0 - (again.actual()[0] - start[0]);
  EXPECT_GT(behind, 8 * 0.5 * 0.02 * 0.9);
  EXPECT_LT(behind, 8 * 0.5 * 0.02 * 1.1);
}

TEST(SimulatedCell, ABumpPushesOneGantryAxisAndItsServoPullsItBack) {
  CellOptions bumpy = servoOnly(0.0);
  bumpy.bumps_per_s = 2.0;
  bumpy.bump_m = 0.03;
  const Eigen::VectorXd start = testing::reachingDown();
  SimulatedCell cell(model(), start, bumpy);
  SimulatedCell same(model(), start, bumpy);
  auto hold = [&](double) { return start; };
  std::vector<Eigen::VectorXd> readings = {start};  // one per ms
  std::vector<std::pair<int, int>> bumps;              // (ms, axis)
  for (int i = 1; i <= 5000; ++i) {
    const double t = 0.001 * i;
    const int before = cell.bumps();
    readings.push_back(cell.advance(t, hold));
    EXPECT_EQ(readings.back(), same.advance(t, hold));
    if (cell.bumps() == before) continue;
    // One prismatic axis pushed 3 cm in the step (the servo moves it 0.4 mm per ms at most).
    const Eigen::VectorXd step = readings[i] - readings[i - 1];
    int moved = 0;
    for (Eigen::Index j = 0; j < step.size(); ++j) {
      if (std::abs(step[j]) < 1e-3) continue;
      ++moved;
      EXPECT_EQ(model().actuatedJoint(static_cast<int>(j)).type, robot::JointType::kPrismatic);
      EXPECT_NEAR(std::abs(step[j]), 0.03, 4e-4);
      bumps.emplace_back(i, static_cast<int>(j));
    }
    EXPECT_EQ(moved, 1);
  }
  EXPECT_GE(bumps.size(), 3u);  // about 10 expected
  EXPECT_EQ(static_cast<int>(bumps.size()), cell.bumps());
  // Five time constants after a bump (with no other on its axis since), the servo has pulled
  // the axis back.
  const int settle = static_cast<int>(5 * bumpy.gantry_lag_s / 0.001);
  int recovered = 0;
  for (std::size_t k = 0; k < bumps.size(); ++k) {
    const auto [at, axis] = bumps[k];
    const bool quiet = k + 1 == bumps.size() || bumps[k + 1].first > at + settle;
    if (!quiet || at + settle >= static_cast<int>(readings.size())) continue;
    const double before = readings[static_cast<std::size_t>(at - 1)][axis] - start[axis];
    const double after = readings[static_cast<std::size_t>(at + settle)][axis] - start[axis];
    EXPECT_LT(std::abs(after), std::abs(before) + 0.03 * std::exp(-5.0) + 1e-5);
    ++recovered;
  }
  EXPECT_GE(recovered, 1);
}

TEST(SimulatedCell, ReadingsAreDroppedAtTheirFraction) {
  CellOptions lossy = CellOptions::ideal();
  lossy.drop_fraction = 0.1;
  const Eigen::VectorXd start = testing::reachingDown();
  SimulatedCell cell(model(), start, lossy);
  int lost = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) lost += cell.delivered() ? 0 : 1;
  EXPECT_NEAR(lost / static_cast<double>(n), 0.1, 0.01);
  lossy.drop_fraction = 1.0;
  EXPECT_THROW(SimulatedCell(model(), start, lossy), std::invalid_argument);
  lossy.drop_fraction = 0.0;
  lossy.following_error_s = 0.1;  // more than the loop's time constant
  lossy.gantry_lag_s = 0.08;
  EXPECT_THROW(SimulatedCell(model(), start, lossy), std::invalid_argument);
}

TEST(SimulatedCell, EncoderNoiseHasItsSigmaAndTheSeedFixesIt) {
  CellOptions noisy = CellOptions::ideal();
  noisy.noise_rad = CellOptions{}.noise_rad;
  noisy.noise_m = CellOptions{}.noise_m;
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
  CellOptions sway = CellOptions::ideal();
  sway.vibration_rad = CellOptions{}.vibration_rad;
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
