#include "cast/planning/gpmp.hpp"

#include "cast/costs/collision_costs.hpp"
#include "cast/costs/cost_factors.hpp"
#include "cast/gp/gp_prior.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>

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
  const std::pair<const char*, double> positive[] = {
      {"duration_s", o.duration_s},
      {"qc", o.qc},
      {"sigma_fixed", o.sigma_fixed},
      {"velocity_scale", o.velocity_scale},
      {"interpolation_spacing_m", o.interpolation_spacing_m},
      {"margin_growth", o.margin_growth}};
  for (const auto& [name, value] : positive) {
    if (!(value > 0.0) || !std::isfinite(value)) {
      throw std::invalid_argument(std::string("GPMP: ") + name +
                                  " must be positive and finite, got " + std::to_string(value));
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

// Per interval of `states`: the largest link motion bound (robot::MotionBounds), m.
std::vector<double> intervalMotions(const costs::RobotCollisionModel& robot,
                                    const std::vector<Eigen::VectorXd>& states) {
  const int dof = robot.robot().dof();
  std::vector<double> motions;
  for (std::size_t i = 0; i + 1 < states.size(); ++i) {
    const Eigen::VectorXd delta = states[i + 1].head(dof) - states[i].head(dof);
    double motion = 0.0;
    for (const auto& link : robot.obstacleLinks()) {
      motion = std::max(motion, robot.motionBounds().link(link.link, delta));
    }
    motions.push_back(motion);
  }
  return motions;
}

// Interpolated cost points per interval: enough that no robot point moves more than `spacing`
// between them (the largest of the intervals' motions), at most `most`.
int interpolationFor(const std::vector<double>& motions, double spacing, int most) {
  const double motion = motions.empty() ? 0.0 : *std::max_element(motions.begin(), motions.end());
  const double needed = std::ceil(motion / spacing) - 1.0;
  return static_cast<int>(std::clamp(needed, 0.0, static_cast<double>(most)));
}

// Per support state: the motion from the start, the intervals' motions summed.
std::vector<double> motionFromStart(const std::vector<double>& motions) {
  std::vector<double> from_start(motions.size() + 1, 0.0);
  for (std::size_t i = 0; i < motions.size(); ++i) from_start[i + 1] = from_start[i] + motions[i];
  return from_start;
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

namespace {

// Each listed term's factors for this problem (null where it has none), in costTerms() order.
std::vector<std::unique_ptr<CostTermFactors>> buildTerms(const GpmpProblem& problem,
                                                         const GpmpOptions& options,
                                                         const graph::Values& initial,
                                                         const std::vector<double>& from_start) {
  const std::vector<CostTerm>& list = costTerms();
  std::vector<std::unique_ptr<CostTermFactors>> terms;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const CostTermSetup setup{problem, options, initial, from_start, options.sigmas.values()[k]};
    terms.push_back(list[k].build(setup));
  }
  return terms;
}

// Appends factors to a graph with the name of their term.
class ChainBuilder {
 public:
  explicit ChainBuilder(GpmpGraph& out) : out_(out) {}
  FactorList& factors() { return factors_; }
  void add(std::string_view term) {
    for (auto& factor : factors_) {
      out_.graph.add(std::move(factor));
      out_.term_of.push_back(term);
    }
    factors_.clear();
  }

 private:
  GpmpGraph& out_;
  FactorList factors_;
};

// The factors in time order (the solver sees a chain): the end priors, then per support state the
// terms' factors there, the GP prior to the next state and the terms' interpolated factors.
void addChain(const GpmpProblem& problem, const GpmpOptions& options, int interpolation,
              const std::vector<std::unique_ptr<CostTermFactors>>& terms, GpmpGraph& out) {
  const int dof = problem.robot->robot().dof();
  const int n = options.support_states;
  const std::vector<CostTerm>& list = costTerms();
  ChainBuilder chain(out);
  const auto fixed_noise = graph::NoiseModel::isotropic(2 * dof, options.sigma_fixed);
  const std::pair<int, const Eigen::VectorXd*> ends[] = {{0, &problem.start},
                                                         {n - 1, &problem.goal}};
  for (const auto& [key, q] : ends) {
    Eigen::VectorXd state = Eigen::VectorXd::Zero(2 * dof);
    state.head(dof) = *q;
    chain.factors().push_back(std::make_shared<gp::StatePriorFactor>(key, state, fixed_noise));
    chain.add("ends");
  }
  const Eigen::VectorXd qc = Eigen::VectorXd::Constant(dof, options.qc);
  for (int i = 0; i < n; ++i) {
    for (std::size_t k = 0; k < terms.size(); ++k) {
      if (!terms[k]) continue;
      terms[k]->atState(i, chain.factors());
      chain.add(list[k].name);
    }
    if (i + 1 == n) break;
    chain.factors().push_back(std::make_shared<gp::GpPriorFactor>(i, i + 1, qc, out.dt));
    chain.add("prior");
    for (int j = 1; j <= interpolation; ++j) {
      const auto at = gp::GpInterpolation::at(out.dt * j / (interpolation + 1), out.dt);
      for (std::size_t k = 0; k < terms.size(); ++k) {
        if (!terms[k]) continue;
        terms[k]->atInterpolated(i, at, chain.factors());
        chain.add(list[k].name);
      }
    }
  }
}

// Into the joint limits, with the fixed joints at their start values and at rest.
std::function<void(graph::Values&)> limitProjection(const GpmpProblem& problem) {
  const robot::RobotModel& robot = problem.robot->robot();
  return [lower = robot.lowerLimits(), upper = robot.upperLimits(), dof = robot.dof(),
          fixed = problem.fixed_joints, start = problem.start](graph::Values& values) {
    for (Eigen::VectorXd& x : values) {
      x.head(dof) = x.head(dof).cwiseMax(lower).cwiseMin(upper);
      for (int j : fixed) {
        x[j] = start[j];
        x[dof + j] = 0.0;
      }
    }
  };
}

}  // namespace

GpmpGraph buildGpmpGraph(const GpmpProblem& problem, const GpmpOptions& options) {
  checkOptions(problem, options);
  const int n = options.support_states;
  graph::Values initial = problem.initial.empty()
                              ? straightLine(problem.start, problem.goal, n, options.duration_s)
                              : problem.initial;
  const std::vector<double> motions = intervalMotions(*problem.robot, initial);
  const std::vector<std::unique_ptr<CostTermFactors>> terms =
      buildTerms(problem, options, initial, motionFromStart(motions));

  GpmpGraph out;
  out.dt = options.duration_s / (n - 1);
  out.interpolation =
      interpolationFor(motions, options.interpolation_spacing_m, options.interpolation);
  out.threads = threadCount(options.threads);
  out.graph.setWorkspaceFactory(
      costs::workspaceFactory(problem.robot, options.cable ? problem.cables : nullptr));
  for (int i = 0; i < n; ++i) out.graph.addVariable(2 * problem.robot->robot().dof());
  addChain(problem, options, out.interpolation, terms, out);
  const std::vector<CostTerm>& list = costTerms();
  for (std::size_t k = 0; k < terms.size(); ++k) {
    if (terms[k] && list[k].name == "obstacle") out.obstacle_margins = terms[k]->margins();
  }
  out.project = limitProjection(problem);
  out.project(initial);
  out.initial = std::move(initial);
  return out;
}

CostReport GpmpGraph::terms(const graph::FactorGraph& g, const graph::Values& values) const {
  CostReport report;
  const std::unique_ptr<graph::Workspace> workspace = g.makeWorkspace();
  const graph::EvalContext ctx{workspace.get()};
  Eigen::VectorXd scratch(g.largestFactorDim());
  for (std::size_t f = 0; f < g.factors().size(); ++f) {
    const double e = g.factors()[f]->weightedError(values, ctx, scratch);
    report.add(f < term_of.size() ? term_of[f] : "measurements", e);
  }
  return report;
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
