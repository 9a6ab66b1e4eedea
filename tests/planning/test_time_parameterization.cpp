// Timing planned paths: the Hermite path is the GP mean, samples start at the start and end at
// the goal with strictly increasing times, the limits hold with one of them reached, the timing
// is time-optimal where that is known in closed form, and the samples stay on the path.

#include "cast/gp/gp_prior.hpp"
#include "cast/planning/gpmp.hpp"
#include "cast/planning/time_parameterization.hpp"
#include "support/bar_lab.hpp"
#include "support/finite_difference.hpp"

#include <gtest/gtest.h>

#include <random>

namespace cast::planning {
namespace {

std::vector<Eigen::VectorXd> wigglyStates(int n, std::mt19937& rng) {
  const auto model = testing::barLab();
  std::vector<Eigen::VectorXd> states;
  std::normal_distribution<double> velocity(0.0, 0.3);
  for (int i = 0; i < n; ++i) {
    Eigen::VectorXd x(36);
    x.head(18) = testing::randomConfiguration(*model, rng);
    for (int j = 18; j < 36; ++j) x[j] = (i == 0 || i == n - 1) ? 0.0 : velocity(rng);
    states.push_back(x);
  }
  return states;
}

TEST(TimeParameterization, HermiteIsTheGpMeanAndItsDerivatives) {
  std::mt19937 rng(12);
  const auto states = wigglyStates(2, rng);
  const double dt = 0.7;
  for (double tau : {0.0, 0.1, 0.35, 0.6, 0.7}) {
    Eigen::VectorXd q, qd, qdd;
    hermite(states[0], states[1], dt, tau, &q, &qd, &qdd);
    const Eigen::VectorXd gp = gp::GpInterpolation::at(tau, dt).state(states[0], states[1]);
    EXPECT_LT((q - gp.head(18)).cwiseAbs().maxCoeff(), 1e-9) << tau;
    EXPECT_LT((qd - gp.tail(18)).cwiseAbs().maxCoeff(), 1e-9) << tau;
    if (tau > 0.0 && tau < dt) {  // qd and qdd are the derivatives of q and qd
      auto position = [&](const Eigen::VectorXd& t) {
        Eigen::VectorXd out;
        hermite(states[0], states[1], dt, t[0], &out, nullptr, nullptr);
        return out;
      };
      auto speed = [&](const Eigen::VectorXd& t) {
        Eigen::VectorXd out;
        hermite(states[0], states[1], dt, t[0], nullptr, &out, nullptr);
        return out;
      };
      const Eigen::VectorXd t = Eigen::VectorXd::Constant(1, tau);
      EXPECT_LT((testing::centralDifferences(position, t).col(0) - qd).cwiseAbs().maxCoeff(), 1e-6);
      EXPECT_LT((testing::centralDifferences(speed, t).col(0) - qdd).cwiseAbs().maxCoeff(), 1e-6);
    }
  }
}

TEST(TimeParameterization, SamplesStayWithinLimitsFromStartToGoal) {
  const auto model = testing::barLab();
  std::mt19937 rng(13);
  for (int trial = 0; trial < 5; ++trial) {
    const auto states = wigglyStates(8, rng);
    TimingOptions options;
    const TimedTrajectory timed = timeParameterize(*model, states, 0.5, options);
    ASSERT_GE(timed.samples.size(), 2u);
    EXPECT_EQ(timed.samples.front().t, 0.0);
    EXPECT_LT((timed.samples.front().q - states.front().head(18)).norm(), 1e-12);
    EXPECT_LT((timed.samples.back().q - states.back().head(18)).norm(), 1e-6);
    EXPECT_NEAR(timed.samples.back().t, timed.duration_s, 1e-12);
    double velocity = 0.0;
    double acceleration = 0.0;
    for (std::size_t k = 0; k < timed.samples.size(); ++k) {
      const TimedSample& s = timed.samples[k];
      if (k > 0) {
        ASSERT_GT(s.t, timed.samples[k - 1].t);
        if (k + 1 < timed.samples.size()) {
          EXPECT_NEAR(s.t - timed.samples[k - 1].t, 0.02, 1e-9);
        }
      }
      for (int i = 0; i < 18; ++i) {
        const auto& limits = model->actuatedJoint(i).limits;
        velocity = std::max(velocity, std::abs(s.qd[i]) / (0.25 * limits.velocity));
        acceleration = std::max(acceleration, std::abs(s.qdd[i]) / (0.25 * limits.acceleration));
      }
    }
    EXPECT_LE(velocity, 1.0 + 1e-9);
    EXPECT_LE(acceleration, 1.0 + 1e-9);
    // Time-optimal: the binding limit is reached (up to the grid's margin).
    EXPECT_LE(std::max(timed.velocity_usage, timed.acceleration_usage), 1.0 + 1e-9);
    EXPECT_GT(std::max(velocity, acceleration), 0.98);
  }
}

TEST(TimeParameterization, AStraightLineIsTimeOptimalFromRestToRest) {
  const auto model = testing::barLab();
  Eigen::VectorXd start = Eigen::VectorXd::Zero(18);
  Eigen::VectorXd goal = start;
  goal[0] = 2.0;  // bridge1 moves 2 m
  TimingOptions options;
  options.speed_scale = 0.5;
  // Accelerate at 0.5 m/s^2 to 0.5 m/s, cruise, brake: 2 / 0.5 + 0.5 / 0.5 = 5 s, whatever the
  // path's own timing (a constant-velocity line, or a cubic through two states at rest).
  std::vector<Eigen::VectorXd> at_rest(2, Eigen::VectorXd::Zero(36));
  at_rest[1].head(18) = goal;
  for (const auto& states : {straightLine(start, goal, 11, 10.0), at_rest}) {
    const double dt = 10.0 / (static_cast<double>(states.size()) - 1);
    const TimedTrajectory timed = timeParameterize(*model, states, dt, options);
    EXPECT_GE(timed.duration_s, 5.0 - 1e-9);
    EXPECT_LE(timed.duration_s, 5.0 * 1.015) << states.size() << " states";
    EXPECT_LE(timed.velocity_usage, 1.0 + 1e-9);
    EXPECT_LE(timed.acceleration_usage, 1.0 + 1e-9);
    EXPECT_EQ(timed.samples.front().qd.norm(), 0.0);
    EXPECT_EQ(timed.samples.back().qd.norm(), 0.0);
    double cruise = 0.0;
    for (const TimedSample& s : timed.samples) cruise = std::max(cruise, s.qd[0]);
    EXPECT_GT(cruise, 0.49);
    EXPECT_LE(cruise, 0.5 + 1e-9);
  }
  const auto states = straightLine(start, goal, 11, 10.0);
  EXPECT_THROW(timeParameterize(*model, {states[0]}, 1.0), std::invalid_argument);
  options.speed_scale = 1.5;
  EXPECT_THROW(timeParameterize(*model, states, 1.0, options), std::invalid_argument);
}

TEST(TimeParameterization, AnEndThatRestsOnlyNearlyIsTimedAsAtRest) {
  // An estimate's goal rests to 1e-9 (an execution's remainder): timed as if it moved there, its
  // end had to be reached at zero path speed, and a remainder crawled for 2.9e7 s.
  const auto model = testing::barLab();
  std::vector<Eigen::VectorXd> states(2, Eigen::VectorXd::Zero(36));
  states[1][0] = 2.0;
  TimingOptions options;
  options.speed_scale = 0.5;
  const TimedTrajectory exact = timeParameterize(*model, states, 10.0, options);
  for (const double nearly : {1e-9, -1e-9}) {
    std::vector<Eigen::VectorXd> estimate = states;
    estimate[1][18] = nearly;
    estimate[0][18 + 4] = nearly;
    const TimedTrajectory timed = timeParameterize(*model, estimate, 10.0, options);
    EXPECT_NEAR(timed.duration_s, exact.duration_s, 1e-6 * exact.duration_s) << nearly;
    EXPECT_LE(timed.samples.back().qd.cwiseAbs().maxCoeff(), 1e-6);
  }
}

TEST(TimeParameterization, TooManySamplesAreRefusedBeforeSampling) {
  const auto model = testing::barLab();
  Eigen::VectorXd goal = Eigen::VectorXd::Zero(18);
  goal[0] = 2.0;  // 5 s at half speed
  TimingOptions options;
  options.speed_scale = 0.5;
  options.rate_hz = 1000.0;
  options.max_samples = 1000;
  try {
    timeParameterize(*model, straightLine(Eigen::VectorXd::Zero(18), goal, 11, 10.0), 1.0, options);
    FAIL() << "5 s at 1000 Hz fit into 1000 samples";
  } catch (const TooManySamples& e) {
    EXPECT_NE(std::string(e.what()).find("samples at 1000 Hz, more than 1000: lower rate_hz or "
                                         "raise speed_scale"),
              std::string::npos)
        << e.what();
  }
  options.max_samples = 6000;
  EXPECT_LE(timeParameterize(*model, straightLine(Eigen::VectorXd::Zero(18), goal, 11, 10.0), 1.0,
                             options)
                .samples.size(),
            6000u);
}

// Under way (a remainder: moving at the start, at a given path speed), samples between grid
// points can bind the limits harder than the grid: the stretch rounds must still end within
// every limit.
TEST(TimeParameterization, UnderWayTheStretchEndsWithinTheLimits) {
  const auto model = testing::barLab();
  std::mt19937 rng(31);
  std::normal_distribution<double> velocity(0.0, 0.3);
  std::uniform_real_distribution<double> speed(0.05, 1.0);
  for (int trial = 0; trial < 40; ++trial) {
    auto states = wigglyStates(40, rng);
    for (int j = 18; j < 36; ++j) states.front()[j] = velocity(rng);
    TimingOptions options;
    options.start_path_speed = speed(rng);
    const TimedTrajectory timed = timeParameterize(*model, states, 0.5, options);
    EXPECT_LE(timed.velocity_usage, 1.0) << trial;
    EXPECT_LE(timed.acceleration_usage, 1.0) << trial;
  }
}

TEST(TimeParameterization, TheTimedPathIsTheGivenPath) {
  // Time-optimal timing changes only how fast the path is followed: every sample is the Hermite
  // path of the states (kept within the position limits, as the timing keeps them) at its own
  // path parameter, and the path parameter only moves forward.
  const auto model = testing::barLab();
  std::mt19937 rng(21);
  const double dt = 0.5;
  const auto states = velocitiesFromPositions(wigglyStates(6, rng), dt);
  const auto path = keepWithinLimits(*model, states, dt);
  const TimedTrajectory timed = timeParameterize(*model, states, dt);
  double last_s = 0.0;
  for (const TimedSample& sample : timed.samples) {
    EXPECT_GE(sample.s, last_s);
    last_s = sample.s;
    const auto k = std::min(static_cast<std::size_t>(sample.s / dt), path.size() - 2);
    Eigen::VectorXd p;
    hermite(path[k], path[k + 1], dt, sample.s - dt * static_cast<double>(k), &p, nullptr, nullptr);
    EXPECT_LT((p - sample.q).norm(), 1e-9) << "t = " << sample.t;
  }
  EXPECT_NEAR(last_s, dt * static_cast<double>(states.size() - 1), 1e-9);
}

TEST(TimeParameterization, ThePathStaysWithinThePositionLimits) {
  // A joint sits at its upper limit at the middle state while the velocities carry it beyond:
  // the raw cubic overshoots, the timed path does not.
  const auto model = testing::barLab();
  const double upper = model->actuatedJoint(2).limits.upper;  // robot1_joint_EA_Z
  std::vector<Eigen::VectorXd> states(3, Eigen::VectorXd::Zero(36));
  for (auto& x : states) x.head(18) = Eigen::VectorXd::Constant(18, 0.0);
  states[0][2] = upper - 0.2;
  states[1][2] = upper;
  states[2][2] = upper - 0.2;
  states[1][18 + 2] = 0.3;  // still rising at the limit
  Eigen::VectorXd q;
  hermite(states[1], states[2], 1.0, 0.1, &q, nullptr, nullptr);
  ASSERT_GT(q[2], upper) << "the raw cubic must overshoot for this test to mean anything";
  const TimedTrajectory timed = timeParameterize(*model, states, 1.0);
  for (const TimedSample& s : timed.samples) {
    EXPECT_LE(s.q[2], upper + 1e-12) << "t = " << s.t;
    EXPECT_GE(s.q[2], model->actuatedJoint(2).limits.lower);
  }
  const auto limited = keepWithinLimits(*model, states, 1.0);
  EXPECT_EQ(limited[1][18 + 2], 0.0);  // the velocity at the limit is made monotone: zero here
}

TEST(TimeParameterization, KnotVelocitiesFromPositionsAreCentralDifferences) {
  std::mt19937 rng(5);
  const std::vector<Eigen::VectorXd> states = wigglyStates(5, rng);
  const double dt = 0.4;
  const std::vector<Eigen::VectorXd> out = velocitiesFromPositions(states, dt);
  ASSERT_EQ(out.size(), states.size());
  EXPECT_EQ(out.front(), states.front());  // the ends keep their velocities
  EXPECT_EQ(out.back(), states.back());
  for (std::size_t k = 1; k + 1 < out.size(); ++k) {
    EXPECT_EQ(out[k].head(18), states[k].head(18));
    const Eigen::VectorXd expected = (states[k + 1].head(18) - states[k - 1].head(18)) / (2 * dt);
    EXPECT_LT((out[k].tail(18) - expected).cwiseAbs().maxCoeff(), 1e-12) << k;
  }
  EXPECT_THROW(velocitiesFromPositions(states, 0.0), std::invalid_argument);
  EXPECT_THROW(velocitiesFromPositions({Eigen::VectorXd::Zero(36), Eigen::VectorXd::Zero(35)}, dt),
               std::invalid_argument);
}

}  // namespace
}  // namespace cast::planning
