#include "cast/planning/time_parameterization.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cast::planning {

void hermite(const Eigen::VectorXd& x_i, const Eigen::VectorXd& x_j, double dt, double tau,
             Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd) {
  const auto d = x_i.size() / 2;
  const double s = tau / dt;
  const double s2 = s * s;
  const double s3 = s2 * s;
  const auto p0 = x_i.head(d), v0 = x_i.tail(d), p1 = x_j.head(d), v1 = x_j.tail(d);
  if (q != nullptr) {
    *q = (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * dt * v0 + (-2 * s3 + 3 * s2) * p1 +
         (s3 - s2) * dt * v1;
  }
  if (qd != nullptr) {
    *qd = ((6 * s2 - 6 * s) * p0 + (-6 * s2 + 6 * s) * p1) / dt + (3 * s2 - 4 * s + 1) * v0 +
          (3 * s2 - 2 * s) * v1;
  }
  if (qdd != nullptr) {
    *qdd = ((12 * s - 6) * p0 + (-12 * s + 6) * p1) / (dt * dt) +
           ((6 * s - 4) * v0 + (6 * s - 2) * v1) / dt;
  }
}

std::vector<Eigen::VectorXd> velocitiesFromPositions(std::vector<Eigen::VectorXd> states,
                                                     double dt) {
  if (!(dt > 0.0)) throw std::invalid_argument("velocitiesFromPositions: dt must be positive");
  for (const Eigen::VectorXd& x : states) {
    if (x.size() % 2 != 0 || x.size() != states.front().size()) {
      throw std::invalid_argument("velocitiesFromPositions: states must be [q; qdot] of one size");
    }
  }
  for (std::size_t k = 1; k + 1 < states.size(); ++k) {
    const auto dof = states[k].size() / 2;
    states[k].tail(dof) = (states[k + 1].head(dof) - states[k - 1].head(dof)) / (2.0 * dt);
  }
  return states;
}

namespace {

// Whether joint i's cubic on [0, dt] leaves [lower, upper] (its extremes: the ends and the roots
// of the quadratic velocity).
bool leavesLimits(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double dt, int i,
                  double lower, double upper) {
  const int dof = static_cast<int>(a.size() / 2);
  // q(s) = h00 q0 + h10 dt v0 + h01 q1 + h11 dt v1, s in [0, 1]; q'(s) is quadratic in s.
  const double q0 = a[i], v0 = a[dof + i] * dt, q1 = b[i], v1 = b[dof + i] * dt;
  const double c2 = 6 * q0 + 3 * v0 - 6 * q1 + 3 * v1;  // q'(s) = c2 s^2 + c1 s + c0
  const double c1 = -6 * q0 - 4 * v0 + 6 * q1 - 2 * v1;
  const double c0 = v0;
  auto q = [&](double s) {
    const double s2 = s * s, s3 = s2 * s;
    return (2 * s3 - 3 * s2 + 1) * q0 + (s3 - 2 * s2 + s) * v0 + (-2 * s3 + 3 * s2) * q1 +
           (s3 - s2) * v1;
  };
  std::vector<double> roots;
  if (std::abs(c2) > 1e-15) {
    const double disc = c1 * c1 - 4 * c2 * c0;
    if (disc >= 0) {
      roots.push_back((-c1 + std::sqrt(disc)) / (2 * c2));
      roots.push_back((-c1 - std::sqrt(disc)) / (2 * c2));
    }
  } else if (std::abs(c1) > 1e-15) {
    roots.push_back(-c0 / c1);
  }
  for (double s : roots) {
    if (s > 0.0 && s < 1.0 && (q(s) < lower || q(s) > upper)) return true;
  }
  return false;
}

}  // namespace

std::vector<Eigen::VectorXd> keepWithinLimits(const robot::RobotModel& model,
                                              std::vector<Eigen::VectorXd> states, double dt) {
  const int dof = model.dof();
  for (int pass = 0; pass < 4 * static_cast<int>(states.size()); ++pass) {
    bool changed = false;
    for (std::size_t k = 0; k + 1 < states.size(); ++k) {
      for (int i = 0; i < dof; ++i) {
        const robot::JointLimits& limits = model.actuatedJoint(i).limits;
        Eigen::VectorXd& a = states[k];
        Eigen::VectorXd& b = states[k + 1];
        if (!leavesLimits(a, b, dt, i, limits.lower, limits.upper)) continue;
        // Monotone (Fritsch-Carlson): velocities along the secant and at most 3x its slope keep
        // the cubic between its end values, which are within the limits.
        const double slope = (b[i] - a[i]) / dt;
        for (double* v : {&a[dof + i], &b[dof + i]}) {
          *v = (slope == 0.0 || *v * slope <= 0.0)
                   ? 0.0
                   : std::copysign(std::min(std::abs(*v), 3 * std::abs(slope)), slope);
        }
        changed = true;
      }
    }
    if (!changed) break;
  }
  return states;
}

TimedTrajectory timeParameterize(const robot::RobotModel& model,
                                 const std::vector<Eigen::VectorXd>& input, double dt,
                                 const TimingOptions& options) {
  const int dof = model.dof();
  if (input.size() < 2) throw std::invalid_argument("timing: need at least 2 support states");
  for (const Eigen::VectorXd& x : input) {
    if (x.size() != 2 * dof || !x.allFinite()) {
      throw std::invalid_argument("timing: every state needs 2 x dof finite values");
    }
  }
  if (!(dt > 0.0) || !(options.speed_scale > 0.0) || options.speed_scale > 1.0 ||
      !(options.rate_hz > 0.0)) {
    throw std::invalid_argument("timing: need dt > 0, 0 < speed_scale <= 1 and rate_hz > 0");
  }
  const std::vector<Eigen::VectorXd> states = keepWithinLimits(model, input, dt);
  Eigen::VectorXd v_max(dof), a_max(dof);
  for (int i = 0; i < dof; ++i) {
    v_max[i] = options.speed_scale * model.actuatedJoint(i).limits.velocity;
    a_max[i] = options.speed_scale * model.actuatedJoint(i).limits.acceleration;
  }

  // Peak velocity and acceleration ratios of the path in its own time.
  double velocity_ratio = 0.0;
  double acceleration_ratio = 0.0;
  Eigen::VectorXd qd, qdd0, qdd1;
  for (std::size_t k = 0; k + 1 < states.size(); ++k) {
    hermite(states[k], states[k + 1], dt, 0.0, nullptr, nullptr, &qdd0);
    hermite(states[k], states[k + 1], dt, dt, nullptr, nullptr, &qdd1);
    acceleration_ratio =
        std::max({acceleration_ratio, (qdd0.cwiseAbs().cwiseQuotient(a_max)).maxCoeff(),
                  (qdd1.cwiseAbs().cwiseQuotient(a_max)).maxCoeff()});
    for (int i = 0; i < dof; ++i) {
      // Velocity extremes: the interval ends and where the (linear) acceleration crosses zero.
      std::vector<double> taus = {0.0, dt};
      if (qdd0[i] != qdd1[i]) {
        const double root = dt * qdd0[i] / (qdd0[i] - qdd1[i]);
        if (root > 0.0 && root < dt) taus.push_back(root);
      }
      for (double tau : taus) {
        hermite(states[k], states[k + 1], dt, tau, nullptr, &qd, nullptr);
        velocity_ratio = std::max(velocity_ratio, std::abs(qd[i]) / v_max[i]);
      }
    }
  }
  // Time scale c >= both ratios' needs: velocity scales by 1/c, acceleration by 1/c^2.
  double c = std::max(velocity_ratio, std::sqrt(acceleration_ratio));
  if (!(c > 0.0)) c = 1.0;  // a motionless path keeps its time
  const double total = dt * static_cast<double>(states.size() - 1);

  TimedTrajectory out;
  out.duration_s = c * total;
  out.velocity_usage = velocity_ratio / c;
  out.acceleration_usage = acceleration_ratio / (c * c);
  const double step = 1.0 / options.rate_hz;
  auto sample = [&](double t) {
    const double t_path = std::min(t / c, total);
    const auto k = std::min(static_cast<std::size_t>(t_path / dt), states.size() - 2);
    const double tau = std::clamp(t_path - dt * static_cast<double>(k), 0.0, dt);
    TimedSample s;
    s.t = t;
    hermite(states[k], states[k + 1], dt, tau, &s.q, &s.qd, &s.qdd);
    s.qd /= c;
    s.qdd /= c * c;
    return s;
  };
  for (long n = 0;; ++n) {
    const double t = static_cast<double>(n) * step;
    if (t >= out.duration_s - 1e-9) break;
    out.samples.push_back(sample(t));
  }
  TimedSample last = sample(out.duration_s);
  last.q = states.back().head(dof);  // exactly the goal
  out.samples.push_back(std::move(last));
  return out;
}

}  // namespace cast::planning
