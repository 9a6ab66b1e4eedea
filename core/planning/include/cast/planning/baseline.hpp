#pragma once
// The OMPL baseline the pipeline is benchmarked against (scripts/bench pipeline): the same
// RRT-Connect (OMPL 1.5, Kuffner & LaValle 2000) in the same subspace with the same validity and
// dense motion checks as the pipeline's seed, but OMPL's path smoothing in place of GPMP, then
// the pipeline's timing and certification. It answers "what does the optimizer buy over a
// standard sampling-based planner with post-processing?"; it is not meant for production plans.

#include "cast/planning/pipeline.hpp"

#include <Eigen/Core>

#include <vector>

namespace cast::planning {

/// Plans from `start` to the goal configuration `goal` in the subspace of `joints` (stacked
/// indices; empty: all joints; the other joints keep their start values):
///  1. RRT-Connect as rrtConnect does (options.rrt, with the seed's termination as planMotion
///     gives it: the plan's deadline less the later stages' share, and options.termination);
///     only an exact solution counts;
///  2. og::PathSimplifier(si): reduceVertices(path), shortcutPath(path), smoothBSpline(path), all
///     with OMPL's defaults (vertex reduction: the direct start-goal motion first, then as many
///     random vertex pairs as the path has states, range ratio 0.33; shortcuts: as many attempts
///     and empty attempts as the path has states, range ratio 0.33, snap to vertex 0.005;
///     smoothing: up to 5 rounds of subdivision and averaging, minimum change machine epsilon);
///     every motion they keep is valid under the seed's dense motion validator. The first two are
///     the seed's own simplification (rrtConnect then shortcuts deterministically and GPMP
///     optimizes); no other simplifier pass;
///  3. resamplePath into options.gpmp.support_states states over options.gpmp.duration_s, knot
///     velocities by velocitiesFromPositions (as planMotion times the optimizer's states), then
///     timeParameterize with options.timing;
///  4. scene.certifier->certify with options.certify.
/// Status: kSucceeded only when certified (with planMotion's warning when the obstacle clearance
/// misses options.clearance_m); kStartStateInCollision / kGoalInCollision for an end outside the
/// limits or in sphere collision; kPlanningFailed, or kTimedOut once the time limit has passed,
/// without an exact solution; kInvalidMotionPlan when certification fails (the certificate is
/// kept, the trajectory is not). Timing: seed_ms = RRT-Connect (setup and solve), optimize_ms =
/// shortcutting and smoothing, certify_ms, total_ms; ik_ms = 0. Iterations = 0.
/// @throws std::invalid_argument for an incomplete scene, a start or goal of the wrong size, a
///   joint index out of range, or a joint outside `joints` whose goal differs from its start.
PlanResult planOmplBaseline(const MotionScene& scene, const Eigen::VectorXd& start,
                            const Eigen::VectorXd& goal, const PlanOptions& options = {},
                            std::vector<int> joints = {});

}  // namespace cast::planning
