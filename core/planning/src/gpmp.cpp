#include "cast/planning/gpmp.hpp"

#include "cast/costs/collision_costs.hpp"
#include "cast/costs/cost_factors.hpp"
#include "cast/gp/gp_prior.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <thread>

namespace cast::planning {
namespace {

double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

int threadCount(int requested) {
  return requested > 0 ? requested
                       : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

void checkOptions(const GpmpProblem& problem, const GpmpOptions& o) {
  if (!problem.robot || !problem.field) {
    throw std::invalid_argument("GPMP: the problem needs a robot and a field");
  }
  const int dof = problem.robot->robot().dof();
  if (problem.start.size() != dof || problem.goal.size() != dof) {
    throw std::invalid_argument("GPMP: expected start and goal of " + std::to_string(dof) +
                                " joint values");
  }
  if (!problem.start.allFinite() || !problem.goal.allFinite()) {
    throw std::invalid_argument("GPMP: start and goal must be finite");
  }
  if (o.support_states < 2 || o.interpolation < 0) {
    throw std::invalid_argument("GPMP: need support_states >= 2 and interpolation >= 0");
  }
  for (double v : {o.duration_s, o.sigma_obstacle, o.sigma_self, o.qc, o.sigma_fixed,
                   o.sigma_limits, o.sigma_velocity, o.velocity_scale, o.interpolation_spacing_m,
                   o.margin_growth}) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument("GPMP: durations, densities and sigmas must be positive");
    }
  }
  for (int j : problem.fixed_joints) {
    if (j < 0 || j >= dof || problem.start[j] != problem.goal[j]) {
      throw std::invalid_argument("GPMP: a fixed joint must be in range and keep its value");
    }
  }
  if (!problem.initial.empty()) {
    if (static_cast<int>(problem.initial.size()) != o.support_states) {
      throw std::invalid_argument("GPMP: the initial trajectory needs support_states states");
    }
    for (const Eigen::VectorXd& x : problem.initial) {
      if (x.size() != 2 * dof || !x.allFinite()) {
        throw std::invalid_argument("GPMP: every initial state needs 2 x dof finite values");
      }
    }
  }
}

// The smallest obstacle clearance of the robot's obstacle spheres at q, as the obstacle cost
// measures it (field distance less its interpolation bound, less the radius).
double endClearance(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field,
                    const Eigen::VectorXd& q) {
  robot::KinematicsWorkspace ws(robot.robot());
  robot::forwardKinematics(robot.robot(), ws, q);
  double clearance = std::numeric_limits<double>::infinity();
  const auto spheres = robot.spheres().spheres();
  for (int k : robot.obstacleSpheres()) {
    const auto& s = spheres[static_cast<std::size_t>(k)];
    clearance = std::min(clearance, field.distance(ws.X_WL(s.link) * s.sphere.center) -
                                        field.interpolationBound() - s.sphere.radius);
  }
  return clearance;
}

// The smallest self clearance over the robot's sphere pairs at q (centre distance less both
// radii).
double endSelfClearance(const costs::RobotCollisionModel& robot, const Eigen::VectorXd& q) {
  robot::KinematicsWorkspace ws(robot.robot());
  robot::forwardKinematics(robot.robot(), ws, q);
  const auto spheres = robot.spheres().spheres();
  auto centre = [&](int k) {
    const auto& s = spheres[static_cast<std::size_t>(k)];
    return Eigen::Vector3d(ws.X_WL(s.link) * s.sphere.center);
  };
  double clearance = std::numeric_limits<double>::infinity();
  for (const auto& p : robot.pairs()) {
    for (int a = p.first_a; a < p.first_a + p.count_a; ++a) {
      for (int b = p.first_b; b < p.first_b + p.count_b; ++b) {
        clearance =
            std::min(clearance, (centre(a) - centre(b)).norm() - robot.radius(a) - robot.radius(b));
      }
    }
  }
  return clearance;
}

// Interpolated cost points per interval: enough that no robot point moves more than `spacing`
// between them along `states` (the largest motion bound of an interval), at most `most`.
int interpolationFor(const costs::RobotCollisionModel& robot,
                     const std::vector<Eigen::VectorXd>& states, double spacing, int most) {
  const int dof = robot.robot().dof();
  double motion = 0.0;
  for (std::size_t i = 0; i + 1 < states.size(); ++i) {
    const Eigen::VectorXd delta = states[i + 1].head(dof) - states[i].head(dof);
    for (const auto& link : robot.obstacleLinks()) {
      motion = std::max(motion, robot.motionBounds().link(link.link, delta));
    }
  }
  const double needed = std::ceil(motion / spacing) - 1.0;
  return static_cast<int>(std::clamp(needed, 0.0, static_cast<double>(most)));
}

}  // namespace

std::vector<Eigen::VectorXd> straightLine(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                                          int support_states, double duration_s) {
  const auto dof = start.size();
  const Eigen::VectorXd velocity = (goal - start) / duration_s;
  std::vector<Eigen::VectorXd> states;
  for (int i = 0; i < support_states; ++i) {
    const double s = static_cast<double>(i) / (support_states - 1);
    Eigen::VectorXd x(2 * dof);
    x.head(dof) = start + s * (goal - start);
    x.tail(dof) = velocity;
    states.push_back(x);
  }
  return states;
}

GpmpGraph buildGpmpGraph(const GpmpProblem& problem, const GpmpOptions& options) {
  checkOptions(problem, options);
  const robot::RobotModel& robot = problem.robot->robot();
  const int dof = robot.dof();
  const int n = options.support_states;
  const double dt = options.duration_s / (n - 1);
  const int threads = threadCount(options.threads);
  graph::Values initial = problem.initial.empty()
                              ? straightLine(problem.start, problem.goal, n, options.duration_s)
                              : problem.initial;
  const int interpolation = interpolationFor(*problem.robot, initial,
                                             options.interpolation_spacing_m, options.interpolation);

  auto pool = std::make_shared<costs::KinematicsPool>(problem.robot, threads);
  // The collision margins per support state: epsilon, except near a start or goal closer than
  // epsilon to an obstacle (or to itself), where the margin grows from that end's clearance by
  // margin_growth times the robot's motion from that end (the largest link motion bound summed
  // along the initial trajectory). A clearance can grow no faster than the robot moves, and a
  // detour that buys it lengthens the path: a short move between two close ends keeps a margin
  // close to theirs instead of swinging out and back. Quantized down to 5 mm (one cost per
  // distinct margin).
  std::vector<double> from_start(static_cast<std::size_t>(n), 0.0);
  for (int i = 1; i < n; ++i) {
    const Eigen::VectorXd delta = initial[i].head(dof) - initial[i - 1].head(dof);
    double motion = 0.0;
    for (const auto& link : problem.robot->obstacleLinks()) {
      motion = std::max(motion, problem.robot->motionBounds().link(link.link, delta));
    }
    from_start[static_cast<std::size_t>(i)] = from_start[static_cast<std::size_t>(i - 1)] + motion;
  }
  auto margins = [&](double eps, double c_start, double c_goal) {
    std::vector<double> out;
    for (int i = 0; i < n; ++i) {
      const double moved = from_start[static_cast<std::size_t>(i)];
      const double e = std::min({eps, c_start + options.margin_growth * moved,
                                 c_goal + options.margin_growth * (from_start.back() - moved)});
      out.push_back(std::min(eps, 0.005 * std::floor(std::max(e, 0.0) / 0.005)));
    }
    return out;
  };
  const std::vector<double> obstacle_margin = margins(
      options.epsilon_obstacle_m, endClearance(*problem.robot, *problem.field, problem.start),
      endClearance(*problem.robot, *problem.field, problem.goal));
  const std::vector<double> self_margin =
      margins(options.epsilon_self_m, endSelfClearance(*problem.robot, problem.start),
              endSelfClearance(*problem.robot, problem.goal));
  std::map<double, std::shared_ptr<costs::ObstacleCost>> obstacle_costs;
  std::map<double, std::shared_ptr<costs::SelfCollisionCost>> self_costs;
  std::vector<std::shared_ptr<costs::ObstacleCost>> obstacle_at;
  std::vector<std::shared_ptr<costs::SelfCollisionCost>> self_at;
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    auto& o = obstacle_costs[obstacle_margin[k]];
    if (!o) {
      o = std::make_shared<costs::ObstacleCost>(problem.robot, problem.field, pool,
                                                obstacle_margin[k]);
    }
    obstacle_at.push_back(o);
    auto& c = self_costs[self_margin[k]];
    if (!c) c = std::make_shared<costs::SelfCollisionCost>(problem.robot, pool, self_margin[k]);
    self_at.push_back(c);
  }
  // The interpolated costs of an interval use the smaller margin of its two states.
  auto lowerOf = [](const auto& at, int i) {
    const auto a = static_cast<std::size_t>(i);
    return at[a]->epsilon() <= at[a + 1]->epsilon() ? at[a] : at[a + 1];
  };
  const auto& obstacle = obstacle_at.front();
  const auto& self = self_at.front();
  auto limits = std::make_shared<costs::JointLimitCost>(robot, options.limit_margin);
  const bool has_obstacle = obstacle->dim() > 0;
  const auto obstacle_noise =
      has_obstacle ? graph::NoiseModel::isotropic(obstacle->dim(), options.sigma_obstacle)
                   : nullptr;
  const bool has_self = self->dim() > 0;
  const auto self_noise =
      has_self ? graph::NoiseModel::isotropic(self->dim(), options.sigma_self) : nullptr;
  const auto limit_noise = graph::NoiseModel::isotropic(dof, options.sigma_limits);
  const auto velocity_noise = graph::NoiseModel::isotropic(dof, options.sigma_velocity);
  const auto fixed_noise = graph::NoiseModel::isotropic(2 * dof, options.sigma_fixed);
  Eigen::VectorXd v_max(dof);
  for (int i = 0; i < dof; ++i) {
    v_max[i] = options.velocity_scale * robot.actuatedJoint(i).limits.velocity;
  }
  const Eigen::VectorXd qc = Eigen::VectorXd::Constant(dof, options.qc);

  GpmpGraph out;
  graph::FactorGraph& graph = out.graph;
  for (int i = 0; i < n; ++i) graph.addVariable(2 * dof);
  Eigen::VectorXd start_state = Eigen::VectorXd::Zero(2 * dof);
  start_state.head(dof) = problem.start;
  Eigen::VectorXd goal_state = Eigen::VectorXd::Zero(2 * dof);
  goal_state.head(dof) = problem.goal;
  auto add = [&](double CostTerms::*term, std::shared_ptr<const graph::Factor> factor) {
    graph.add(std::move(factor));
    out.term_of.push_back(term);
  };
  add(&CostTerms::ends, std::make_shared<gp::StatePriorFactor>(0, start_state, fixed_noise));
  add(&CostTerms::ends, std::make_shared<gp::StatePriorFactor>(n - 1, goal_state, fixed_noise));
  // Factors in time order: the solver sees a chain.
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (has_obstacle) {
      add(&CostTerms::obstacle,
          std::make_shared<costs::UnaryCostFactor>(obstacle_at[k], i, obstacle_noise));
    }
    if (has_self) {
      add(&CostTerms::self, std::make_shared<costs::UnaryCostFactor>(self_at[k], i, self_noise));
    }
    add(&CostTerms::limits, std::make_shared<costs::UnaryCostFactor>(limits, i, limit_noise));
    add(&CostTerms::limits, std::make_shared<costs::VelocityLimitFactor>(i, v_max, velocity_noise));
    if (i + 1 == n) break;
    add(&CostTerms::prior, std::make_shared<gp::GpPriorFactor>(i, i + 1, qc, dt));
    for (int j = 1; j <= interpolation; ++j) {
      const auto at = gp::GpInterpolation::at(dt * j / (interpolation + 1), dt);
      if (has_obstacle) {
        add(&CostTerms::obstacle, std::make_shared<costs::InterpolatedCostFactor>(
                                      lowerOf(obstacle_at, i), i, i + 1, at, obstacle_noise));
      }
      if (has_self) {
        add(&CostTerms::self, std::make_shared<costs::InterpolatedCostFactor>(
                                  lowerOf(self_at, i), i, i + 1, at, self_noise));
      }
    }
  }
  const Eigen::VectorXd lower = robot.lowerLimits();
  const Eigen::VectorXd upper = robot.upperLimits();
  out.project = [lower, upper, dof, fixed = problem.fixed_joints,
                 start = problem.start](graph::Values& values) {
    for (Eigen::VectorXd& x : values) {
      x.head(dof) = x.head(dof).cwiseMax(lower).cwiseMin(upper);
      for (int j : fixed) {
        x[j] = start[j];
        x[dof + j] = 0.0;
      }
    }
  };
  out.project(initial);
  out.initial = std::move(initial);
  out.dt = dt;
  out.interpolation = interpolation;
  out.obstacle_margins = obstacle_margin;
  out.threads = threads;
  return out;
}

CostTerms GpmpGraph::terms(const graph::FactorGraph& g, const graph::Values& values) const {
  CostTerms terms;
  for (std::size_t f = 0; f < g.factors().size(); ++f) {
    const double e = g.factors()[f]->weightedError(values, graph::EvalContext{});
    if (f < term_of.size()) {
      terms.*term_of[f] += e;
    } else {
      terms.measurements += e;
    }
  }
  return terms;
}

GpmpResult optimizeTrajectory(const GpmpProblem& problem, const GpmpOptions& options) {
  const auto setup_start = std::chrono::steady_clock::now();
  GpmpGraph built = buildGpmpGraph(problem, options);
  graph::OptimizerOptions optimizer = options.optimizer;
  optimizer.threads = built.threads;
  optimizer.project = built.project;

  GpmpResult result;
  result.obstacle_margins = built.obstacle_margins;
  result.initial_terms = built.terms(built.graph, built.initial);
  result.dt = built.dt;
  result.interpolation = built.interpolation;
  result.setup_ms = msSince(setup_start);
  const auto optimize_start = std::chrono::steady_clock::now();
  graph::OptimizerResult solved = graph::optimize(built.graph, std::move(built.initial), optimizer);
  result.optimize_ms = msSince(optimize_start);
  result.states = std::move(solved.values);
  result.status = solved.status;
  result.initial_error = solved.initial_error;
  result.final_error = solved.final_error;
  result.iterations = std::move(solved.iterations);
  result.final_terms = built.terms(built.graph, result.states);
  return result;
}

SphereClearance sphereClearance(const costs::RobotCollisionModel& robot,
                                const geometry::DistanceField& field,
                                const std::vector<Eigen::VectorXd>& states, double dt,
                                int samples) {
  SphereClearance out;
  out.obstacle_m = std::numeric_limits<double>::infinity();
  out.self_m = std::numeric_limits<double>::infinity();
  const int dof = robot.robot().dof();
  robot::KinematicsWorkspace ws(robot.robot());
  robot::PointKinematics points(robot.points());
  auto check = [&](const Eigen::VectorXd& q, double t) {
    robot::forwardKinematics(robot.robot(), ws, q);
    robot::computePointKinematics(robot.robot(), ws, robot.points(), points);
    for (int k : robot.obstacleSpheres()) {
      const double clearance = field.distance(points.p_WQ.col(k)) - robot.radius(k);
      if (clearance < out.obstacle_m) {
        out.obstacle_m = clearance;
        out.obstacle_time_s = t;
      }
    }
    for (const auto& p : robot.pairs()) {
      for (int s = p.first_a; s < p.first_a + p.count_a; ++s) {
        for (int u = p.first_b; u < p.first_b + p.count_b; ++u) {
          const double clearance =
              (points.p_WQ.col(s) - points.p_WQ.col(u)).norm() - robot.radius(s) - robot.radius(u);
          if (clearance < out.self_m) {
            out.self_m = clearance;
            out.self_time_s = t;
          }
        }
      }
    }
  };
  for (std::size_t i = 0; i < states.size(); ++i) {
    const double t0 = dt * static_cast<double>(i);
    check(states[i].head(dof), t0);
    if (i + 1 == states.size()) break;
    for (int k = 1; k <= samples; ++k) {
      const double tau = dt * k / (samples + 1);
      check(gp::GpInterpolation::at(tau, dt).configuration(states[i], states[i + 1]), t0 + tau);
    }
  }
  return out;
}

}  // namespace cast::planning
