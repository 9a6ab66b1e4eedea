#include "cast/planning/replanning.hpp"

#include "cast/gp/gp_prior.hpp"
#include "cast/robot/kinematics.hpp"
#include "pipeline_internal.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace cast::planning {
namespace {

// The sphere-level check of a remainder, by conservative advancement: the clearances at a
// sample (per obstacle link and per self-collision pair) also cover the samples after it for as
// long as what the robot can move since it stays below them, so only the sample where that runs
// out is checked next.
class ConservativeCheck {
 public:
  ConservativeCheck(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field)
      : robot_(robot),
        field_(field),
        ws_(robot.robot()),
        centres_(robot.spheres().spheres().size()),
        bounds_(robot.robot().links().size()),
        link_clearance_(robot.obstacleLinks().size()),
        pair_clearance_(robot.pairs().size()) {}

  // The clearances at q, which must exceed what the robot can move by `travel` (per joint,
  // >= 0). Returns an empty string when they do, else what failed. A link (a pair) whose bounding
  // sphere clears the margin and is no nearer than the least clearance so far needs none of its
  // spheres: its bounding sphere's clearance is the lower bound kept.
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
    std::string failed = obstacleClearances(travel, out);
    return failed.empty() ? pairGaps(travel, out) : failed;
  }

  // Whether the clearances of the last at() exceed what the robot can move by `travel`.
  bool covers(const Eigen::VectorXd& travel) const {
    const robot::MotionBounds& motion = robot_.motionBounds();
    const auto& obstacle_links = robot_.obstacleLinks();
    for (std::size_t index = 0; index < obstacle_links.size(); ++index) {
      if (!(motion.link(obstacle_links[index].link, travel) < link_clearance_[index])) {
        return false;
      }
    }
    const auto& pairs = robot_.pairs();
    for (std::size_t index = 0; index < pairs.size(); ++index) {
      if (!(motion.pair(pairs[index].link_a, pairs[index].link_b, travel) <
            pair_clearance_[index])) {
        return false;
      }
    }
    return true;
  }

 private:
  // The obstacle-facing links' clearances at the last sample's kinematics.
  std::string obstacleClearances(const Eigen::VectorXd& travel, Remainder& out) {
    const auto links = robot_.robot().links();
    const double bound = field_.interpolationBound();
    const robot::MotionBounds& motion = robot_.motionBounds();
    const auto& obstacle_links = robot_.obstacleLinks();
    for (std::size_t index = 0; index < obstacle_links.size(); ++index) {
      const auto& link = obstacle_links[index];
      const double margin = motion.link(link.link, travel);
      const auto l = static_cast<std::size_t>(link.link);
      double& clearance = link_clearance_[index];
      clearance = field_.distance(bounds_[l]) - bound - robot_.boundRadius(link.link);
      if (clearance > margin && clearance >= out.obstacle_m) continue;
      clearance = std::numeric_limits<double>::infinity();
      for (int sphere = link.first; sphere < link.first + link.count; ++sphere) {
        clearance =
            std::min(clearance, field_.distance(centres_[static_cast<std::size_t>(sphere)]) -
                                    bound - robot_.radius(sphere));
      }
      out.obstacle_m = std::min(out.obstacle_m, clearance);
      if (clearance <= margin) {
        std::ostringstream text;
        text << links[l].name << " comes within " << clearance << " m of the scene, less than the "
             << margin << " m it can move before the next sample";
        return text.str();
      }
    }
    return {};
  }

  // The self-collision pairs' gaps at the last sample's kinematics.
  std::string pairGaps(const Eigen::VectorXd& travel, Remainder& out) {
    const auto links = robot_.robot().links();
    const robot::MotionBounds& motion = robot_.motionBounds();
    const auto& pairs = robot_.pairs();
    for (std::size_t index = 0; index < pairs.size(); ++index) {
      const auto& pair = pairs[index];
      const double margin = motion.pair(pair.link_a, pair.link_b, travel);
      const auto la = static_cast<std::size_t>(pair.link_a);
      const auto lb = static_cast<std::size_t>(pair.link_b);
      double& gap = pair_clearance_[index];
      gap = (bounds_[la] - bounds_[lb]).norm() - robot_.boundRadius(pair.link_a) -
            robot_.boundRadius(pair.link_b);
      if (gap > margin && gap >= out.self_m) continue;
      gap = std::numeric_limits<double>::infinity();
      for (int a = pair.first_a; a < pair.first_a + pair.count_a; ++a) {
        for (int b = pair.first_b; b < pair.first_b + pair.count_b; ++b) {
          gap = std::min(
              gap, (centres_[static_cast<std::size_t>(a)] - centres_[static_cast<std::size_t>(b)])
                           .norm() -
                       robot_.radius(a) - robot_.radius(b));
        }
      }
      out.self_m = std::min(out.self_m, gap);
      if (gap <= margin) {
        std::ostringstream text;
        text << links[la].name << " and " << links[lb].name << " come within " << gap
             << " m, less than the " << margin << " m they can close before the next sample";
        return text.str();
      }
    }
    return {};
  }

  const costs::RobotCollisionModel& robot_;
  const geometry::DistanceField& field_;
  robot::KinematicsWorkspace ws_;
  std::vector<Eigen::Vector3d> centres_;  // per sphere, at the sample
  std::vector<Eigen::Vector3d> bounds_;   // per link: its bounding sphere's centre
  std::vector<double> link_clearance_;    // per obstacle link, at the sample (a lower bound)
  std::vector<double> pair_clearance_;    // per self-collision pair, at the sample
};

// How long (execution time at the start's speed) a remainder takes to go from where the robot is
// back onto the estimator's trajectory.
constexpr double kRejoin_s = 0.5;

// The rest of the estimator's trajectory from GP time s0, on a uniform GP grid about as fine as
// the plan's, with the knot velocities it is timed with.
struct RemainderPath {
  std::vector<Eigen::VectorXd> states;
  double dt = 0.0;
};

RemainderPath remainderPath(const robot::RobotModel& model, const TrajectoryEstimator& estimator,
                            double start_gp_s, double start_path_speed,
                            const RemainderStart& start) {
  const double duration = estimator.duration();
  const int intervals =
      std::max(2, static_cast<int>(std::ceil((duration - start_gp_s) / estimator.dt() - 1e-9)));
  RemainderPath path;
  const double dt = path.dt = (duration - start_gp_s) / intervals;
  std::vector<Eigen::VectorXd>& states = path.states;
  for (int i = 0; i <= intervals; ++i) states.push_back(estimator.stateAt(start_gp_s + i * dt));
  const std::vector<Eigen::VectorXd> estimated = states;
  estimator.project(states);
  // A held joint is not at its start value when the robot was bumped: it starts where the
  // estimate has it and follows the estimate back to its place (the plan prior and the goal's
  // pull it there), at the goal exactly; within the limits. (Projected to its start value, the
  // remainder's first sample would command a bumped carriage back in no time.)
  const Eigen::VectorXd lower = model.lowerLimits(), upper = model.upperLimits();
  for (const int j : estimator.heldJoints()) {
    for (std::size_t i = 0; i + 1 < states.size(); ++i) {
      states[i][j] = std::clamp(estimated[i][j], lower[j], upper[j]);
    }
  }
  const Eigen::Index n_joints = states.front().size() / 2;
  if (start.q.size() > 0) {
    // From where the robot is back onto the estimate, smoothly (1 - 3x^2 + 2x^3 of the way
    // along), over kRejoin_s at the start's path speed (at least one knot interval, never the
    // last knot): a bumped carriage is brought back over half a second, not in the 0.1 s that
    // one knot interval can be at speed.
    const Eigen::VectorXd off =
        start.q.cwiseMax(lower).cwiseMin(upper) - states.front().head(n_joints);
    const double span = std::max(dt, kRejoin_s * start_path_speed);
    for (std::size_t i = 0; i + 1 < states.size(); ++i) {
      const double x = static_cast<double>(i) * dt / span;
      if (x >= 1.0) break;
      states[i].head(n_joints) = (states[i].head(n_joints) + (1.0 - x * x * (3.0 - 2.0 * x)) * off)
                                     .cwiseMax(lower)
                                     .cwiseMin(upper);
    }
  }
  // Timed as the plan was (planMotion): interior knot velocities from the positions, the goal at
  // rest. The estimator's own velocity states are loosely tied to its positions, and its goal
  // rests only nearly: timed with them, remainders came out up to 1.7x slower than the plan.
  states = velocitiesFromPositions(std::move(states), dt);
  states.back().tail(n_joints).setZero();
  // The first knot's tangent: the one that times to the robot's velocity where it is (the
  // remainder it was executing, at its point); without one (from rest, or none given), the chord
  // across the start on the estimate. The estimator's own velocity state there bent the first
  // interval and made every re-plan brake (a 0.7 s motion took 59 s); the chord alone, in a bend
  // or while accelerating, started every re-plan up to half as fast as the robot moved.
  const double back = std::max(0.0, start_gp_s - dt);
  states.front().tail(n_joints) =
      start.qd.size() > 0 && start_path_speed > 1e-9
          ? Eigen::VectorXd(start.qd / start_path_speed)
          : Eigen::VectorXd((states[1].head(n_joints) - estimator.stateAt(back).head(n_joints)) /
                            (start_gp_s + dt - back));
  // The path the timing follows (timeParameterize keeps it within the position limits the same
  // way; again it changes nothing): the refinement below evaluates it between samples.
  states = keepWithinLimits(model, std::move(states), dt);
  return path;
}

// The limits check of a timed remainder: velocity and acceleration usage at most 1, every sample
// within the position limits. Empty when it passes, else what failed.
std::string limitViolation(const robot::RobotModel& model, const TimedTrajectory& trajectory) {
  const double slack = 1.0 + 1e-6;
  if (trajectory.velocity_usage > slack || trajectory.acceleration_usage > slack) {
    return "the timing exceeds the velocity or acceleration limits";
  }
  const Eigen::VectorXd lower = model.lowerLimits();
  const Eigen::VectorXd upper = model.upperLimits();
  for (const TimedSample& sample : trajectory.samples) {
    if ((sample.q.array() < lower.array() - 1e-9).any() ||
        (sample.q.array() > upper.array() + 1e-9).any()) {
      return "outside the joint limits at " + std::to_string(sample.t) + " s";
    }
  }
  return {};
}

// Between samples, along the path itself (local GP time from s0): its configuration, and per
// joint a bound on its path length from a to b (a <= b): on each cubic piece
// (b - a) |q'(a)| + (b - a)^2 max(|q''(a)|, |q''(b)|) / 2, q'' being linear there.
class PathBetweenSamples {
 public:
  explicit PathBetweenSamples(const RemainderPath& path)
      : states_(path.states), dt_(path.dt), pieces_(path.states.size() - 1) {}

  Eigen::VectorXd configuration(double s) const {
    const std::size_t k = piece(s);
    Eigen::VectorXd q;
    hermite(states_[k], states_[k + 1], dt_, std::clamp(s - dt_ * static_cast<double>(k), 0.0, dt_),
            &q, nullptr, nullptr);
    return q;
  }

  Eigen::VectorXd travel(double a, double b) const {
    Eigen::VectorXd total = Eigen::VectorXd::Zero(states_.front().size() / 2);
    Eigen::VectorXd d1, d2_a, d2_b;
    // Piece by piece, k stepped explicitly: re-deriving it from a knot can give the piece that
    // ends there again (dt (k + 1) rounds above dt k + dt), and no progress.
    for (std::size_t k = piece(a); a < b && k < pieces_; ++k) {
      const double from = dt_ * static_cast<double>(k);
      const double end = k + 1 == pieces_ ? b : std::min(b, from + dt_);
      if (end <= a) continue;
      hermite(states_[k], states_[k + 1], dt_, std::clamp(a - from, 0.0, dt_), nullptr, &d1, &d2_a);
      hermite(states_[k], states_[k + 1], dt_, std::clamp(end - from, 0.0, dt_), nullptr, nullptr,
              &d2_b);
      const double h = end - a;
      total += h * d1.cwiseAbs() + 0.5 * h * h * d2_a.cwiseAbs().cwiseMax(d2_b.cwiseAbs());
      a = end;
    }
    return total;
  }

 private:
  std::size_t piece(double s) const {
    auto k = static_cast<std::size_t>(std::max(0.0, s) / dt_);
    if (dt_ * static_cast<double>(k + 1) <= s) ++k;
    return std::min(k, pieces_ - 1);
  }

  const std::vector<Eigen::VectorXd>& states_;
  const double dt_;
  const std::size_t pieces_;
};

// The sphere-level check of the timed remainder (see replanning.hpp): empty when every sample
// and every interval is proven, else what failed and when. Fills out.obstacle_m and out.self_m.
std::string clearanceViolation(const costs::RobotCollisionModel& robot,
                               const geometry::DistanceField& field, const RemainderPath& path,
                               const TimingOptions& options, Remainder& out) {
  const robot::RobotModel& model = robot.robot();
  Eigen::VectorXd a_max(model.dof());
  for (int j = 0; j < model.dof(); ++j) {
    a_max[j] = options.speed_scale * model.actuatedJoint(j).limits.acceleration;
  }
  const auto& samples = out.trajectory.samples;
  // What each joint can move from sample i to the next: h |qd_i| + h^2 a_max / 2 bounds its
  // path length over the interval.
  auto travel = [&](std::size_t i) -> Eigen::VectorXd {
    const double h = i + 1 < samples.size() ? samples[i + 1].t - samples[i].t : 0.0;
    return h * samples[i].qd.cwiseAbs() + 0.5 * h * h * a_max;
  };
  const PathBetweenSamples between(path);
  ConservativeCheck check(robot, field);
  // Near contact a sample's clearances may not cover the time-based travel to the next sample,
  // a loose bound: the interval is then proven along the path in halves, down to 64 pieces, each
  // start clearing the path length of its piece.
  std::function<std::string(double, double, int)> prove = [&](double a, double b, int depth) {
    std::string failed = check.at(between.configuration(a), between.travel(a, b), out);
    if (failed.empty() || depth == 0) return failed;
    const double middle = 0.5 * (a + b);
    failed = prove(a, middle, depth - 1);
    return failed.empty() ? prove(middle, b, depth - 1) : failed;
  };
  for (std::size_t i = 0; i < samples.size();) {
    Eigen::VectorXd moved = travel(i);
    std::string failed = check.at(samples[i].q, moved, out);
    if (!failed.empty() && i + 1 < samples.size()) {
      failed = prove(samples[i].s - out.start_gp_s, samples[i + 1].s - out.start_gp_s, 6);
      if (failed.empty()) {  // proven in pieces: no advancement from it
        ++i;
        continue;
      }
    }
    if (!failed.empty()) return failed + " at " + std::to_string(samples[i].t) + " s";
    // The clearances at i cover every interval up to `next` whose travel, summed from i, they
    // still exceed; the last sample is always checked.
    std::size_t next = i + 1;
    while (next + 1 < samples.size()) {
      const Eigen::VectorXd further = moved + travel(next);
      if (!check.covers(further)) break;
      moved = further;
      ++next;
    }
    i = next;
  }
  return {};
}

}  // namespace

Remainder planRemainder(const costs::RobotCollisionModel& robot,
                        const geometry::DistanceField& field, const TrajectoryEstimator& estimator,
                        double start_gp_s, double start_path_speed, const TimingOptions& timing,
                        const RemainderStart& start) {
  const double duration = estimator.duration();
  if (!std::isfinite(start_gp_s) || start_gp_s < 0.0 || start_gp_s >= duration) {
    throw std::invalid_argument("remainder: the start must be within the motion's [0, " +
                                std::to_string(duration) + ") s");
  }
  for (const Eigen::VectorXd* v : {&start.q, &start.qd}) {
    if (v->size() > 0 && (v->size() != robot.robot().dof() || !v->allFinite())) {
      throw std::invalid_argument("remainder: the start needs one finite value per joint");
    }
  }
  const RemainderPath path =
      remainderPath(robot.robot(), estimator, start_gp_s, start_path_speed, start);
  TimingOptions options = timing;
  options.start_path_speed = start_path_speed;

  Remainder out;
  out.start_gp_s = start_gp_s;
  out.obstacle_m = std::numeric_limits<double>::infinity();
  out.self_m = std::numeric_limits<double>::infinity();
  internal::TimingStage timed = internal::timeStates(robot.robot(), path.states, path.dt, options);
  if (timed.status != internal::TimingStage::Status::kTimed) {
    out.violation = "the rest cannot be timed: " + timed.message;
    return out;
  }
  out.trajectory = std::move(timed.trajectory);
  for (TimedSample& sample : out.trajectory.samples) sample.s = start_gp_s + sample.s;
  out.violation = limitViolation(robot.robot(), out.trajectory);
  if (out.violation.empty()) out.violation = clearanceViolation(robot, field, path, options, out);
  out.checked = out.violation.empty();
  return out;
}

}  // namespace cast::planning
