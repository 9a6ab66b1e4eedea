#include "cast/planning/replanning.hpp"

#include "cast/gp/gp_prior.hpp"
#include "cast/robot/kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace cast::planning {
namespace {

// The state of the estimator's GP trajectory at GP time s.
Eigen::VectorXd stateAt(const TrajectoryEstimator& estimator, double s) {
  const auto& states = estimator.states();
  const double dt = estimator.dt();
  const int last = static_cast<int>(states.size()) - 1;
  const int i = std::clamp(static_cast<int>(std::floor(s / dt)), 0, last - 1);
  const double tau = std::clamp(s - i * dt, 0.0, dt);
  return gp::GpInterpolation::at(tau, dt).state(states[i], states[i + 1]);
}

class ConservativeCheck {
 public:
  ConservativeCheck(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field)
      : robot_(robot),
        field_(field),
        ws_(robot.robot()),
        centres_(robot.spheres().spheres().size()),
        bounds_(robot.robot().links().size()) {}

  // The clearances at q must exceed what the robot can move by `travel` (per joint, >= 0).
  // Returns an empty string when they do, else what failed. A link (a pair) whose bounding
  // sphere clears the margin needs none of its spheres.
  std::string at(const Eigen::VectorXd& q, const Eigen::VectorXd& travel, Remainder& out) {
    robot::forwardKinematics(robot_.robot(), ws_, q);
    const auto spheres = robot_.spheres().spheres();
    for (std::size_t k = 0; k < spheres.size(); ++k) {
      centres_[k] = ws_.X_WL(spheres[k].link) * spheres[k].sphere.center;
    }
    const auto links = robot_.robot().links();
    for (std::size_t l = 0; l < links.size(); ++l) {
      bounds_[l] = ws_.X_WL(static_cast<int>(l)) * robot_.boundCenter(static_cast<int>(l));
    }
    const double bound = field_.interpolationBound();
    const robot::MotionBounds& motion = robot_.motionBounds();
    for (const auto& link : robot_.obstacleLinks()) {
      const double margin = motion.link(link.link, travel);
      const auto l = static_cast<std::size_t>(link.link);
      const double coarse = field_.distance(bounds_[l]) - bound - robot_.boundRadius(link.link);
      if (coarse > margin && coarse >= out.obstacle_m) continue;
      for (int sphere = link.first; sphere < link.first + link.count; ++sphere) {
        const double clearance = field_.distance(centres_[static_cast<std::size_t>(sphere)]) -
                                 bound - robot_.radius(sphere);
        out.obstacle_m = std::min(out.obstacle_m, clearance);
        if (clearance <= margin) {
          std::ostringstream text;
          text << links[l].name << " comes within " << clearance
               << " m of the scene, less than the " << margin
               << " m it can move before the next sample";
          return text.str();
        }
      }
    }
    for (const auto& pair : robot_.pairs()) {
      const double margin = motion.pair(pair.link_a, pair.link_b, travel);
      const auto la = static_cast<std::size_t>(pair.link_a);
      const auto lb = static_cast<std::size_t>(pair.link_b);
      const double coarse = (bounds_[la] - bounds_[lb]).norm() - robot_.boundRadius(pair.link_a) -
                            robot_.boundRadius(pair.link_b);
      if (coarse > margin && coarse >= out.self_m) continue;
      for (int a = pair.first_a; a < pair.first_a + pair.count_a; ++a) {
        for (int b = pair.first_b; b < pair.first_b + pair.count_b; ++b) {
          const double gap =
              (centres_[static_cast<std::size_t>(a)] - centres_[static_cast<std::size_t>(b)])
                  .norm() -
              robot_.radius(a) - robot_.radius(b);
          out.self_m = std::min(out.self_m, gap);
          if (gap <= margin) {
            std::ostringstream text;
            text << links[la].name << " and " << links[lb].name << " come within " << gap
                 << " m, less than the " << margin << " m they can close before the next sample";
            return text.str();
          }
        }
      }
    }
    return {};
  }

 private:
  const costs::RobotCollisionModel& robot_;
  const geometry::DistanceField& field_;
  robot::KinematicsWorkspace ws_;
  std::vector<Eigen::Vector3d> centres_;  // per sphere, at the sample
  std::vector<Eigen::Vector3d> bounds_;   // per link: its bounding sphere's centre
};

}  // namespace

Remainder planRemainder(const costs::RobotCollisionModel& robot,
                        const geometry::DistanceField& field, const TrajectoryEstimator& estimator,
                        double start_gp_s, double start_path_speed, const TimingOptions& timing) {
  const double duration = estimator.duration();
  if (!std::isfinite(start_gp_s) || start_gp_s < 0.0 || start_gp_s >= duration) {
    throw std::invalid_argument("remainder: the start must be within the motion's [0, " +
                                std::to_string(duration) + ") s");
  }
  // The rest on a uniform GP grid about as fine as the plan's.
  const int intervals =
      std::max(2, static_cast<int>(std::ceil((duration - start_gp_s) / estimator.dt() - 1e-9)));
  const double dt = (duration - start_gp_s) / intervals;
  std::vector<Eigen::VectorXd> states;
  for (int i = 0; i <= intervals; ++i) states.push_back(stateAt(estimator, start_gp_s + i * dt));
  estimator.project(states);
  // Timed as the plan was (planMotion): interior knot velocities from the positions, the goal at
  // rest. The estimator's own velocity states are loosely tied to its positions, and its goal
  // rests only nearly: timed with them, remainders came out up to 1.7x slower than the plan.
  states = velocitiesFromPositions(std::move(states), dt);
  const Eigen::Index n_joints = states.front().size() / 2;
  states.back().tail(n_joints).setZero();
  // The first knot's too, across the start on the estimate: with the estimator's velocity there
  // the first interval bent, and every re-plan braked in it (a 0.7 s motion took 59 s).
  const double back = std::max(0.0, start_gp_s - dt);
  states.front().tail(n_joints) =
      (states[1].head(n_joints) - stateAt(estimator, back).head(n_joints)) /
      (start_gp_s + dt - back);
  TimingOptions options = timing;
  options.start_path_speed = start_path_speed;

  Remainder out;
  out.start_gp_s = start_gp_s;
  out.obstacle_m = std::numeric_limits<double>::infinity();
  out.self_m = std::numeric_limits<double>::infinity();
  try {
    out.trajectory = timeParameterize(robot.robot(), states, dt, options);
  } catch (const TimingFailed& e) {
    out.violation = std::string("the rest cannot be timed: ") + e.what();
    return out;
  }
  for (TimedSample& sample : out.trajectory.samples) sample.s = start_gp_s + sample.s;

  const robot::RobotModel& model = robot.robot();
  const int dof = model.dof();
  Eigen::VectorXd a_max(dof);
  for (int j = 0; j < dof; ++j) {
    a_max[j] = options.speed_scale * model.actuatedJoint(j).limits.acceleration;
  }
  const double slack = 1.0 + 1e-6;
  if (out.trajectory.velocity_usage > slack || out.trajectory.acceleration_usage > slack) {
    out.violation = "the timing exceeds the velocity or acceleration limits";
    return out;
  }
  const Eigen::VectorXd lower = model.lowerLimits();
  const Eigen::VectorXd upper = model.upperLimits();
  ConservativeCheck check(robot, field);
  const auto& samples = out.trajectory.samples;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const TimedSample& sample = samples[i];
    if ((sample.q.array() < lower.array() - 1e-9).any() ||
        (sample.q.array() > upper.array() + 1e-9).any()) {
      out.violation = "outside the joint limits at " + std::to_string(sample.t) + " s";
      return out;
    }
    const double h = i + 1 < samples.size() ? samples[i + 1].t - sample.t : 0.0;
    const Eigen::VectorXd travel = h * sample.qd.cwiseAbs() + 0.5 * h * h * a_max;
    std::string failed = check.at(sample.q, travel, out);
    if (!failed.empty()) {
      out.violation = failed + " at " + std::to_string(sample.t) + " s";
      return out;
    }
  }
  out.checked = true;
  return out;
}

}  // namespace cast::planning
