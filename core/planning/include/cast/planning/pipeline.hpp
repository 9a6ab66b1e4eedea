#pragma once
// The planning pipeline for one motion: goal (tool frames by IK or configurations, per group) ->
// RRT-Connect seed -> GPMP optimization -> timing -> certification on the meshes and limits.
// Groups left out of the goal stay where they are: the seed and the optimizer move only the
// goal's groups. A trajectory that touches anything or breaks a limit is never returned as
// succeeded: when certification fails the optimizer runs again from the seed with collision
// weights 4x stronger (sigma / 2), up to `attempts` times, and when every attempt fails, once
// more from another RRT seed (derived from the RRT's) whose path also keeps each arm's own links
// apart on their meshes (MeshCertifier::armContact); when the optimizer bends that one back into
// a contact too, the seed itself is timed and certified (succeeded with a warning saying so). A
// certified plan that misses the clearance target succeeds with a warning stating the clearance
// achieved.
//
// Scripted moves (a short single-joint move, such as a nail gun's final approach) are timed and
// certified the same way but neither seeded nor optimized.

#include "cast/common/termination.hpp"
#include "cast/planning/certification.hpp"
#include "cast/planning/gpmp.hpp"
#include "cast/planning/inverse_kinematics.hpp"
#include "cast/planning/rrt_seed.hpp"
#include "cast/planning/time_parameterization.hpp"

#include <Eigen/Geometry>

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace cast::planning {

enum class PlanStatus {
  kSucceeded,
  kPlanningFailed,         ///< MoveIt -1
  kInvalidMotionPlan,      ///< -2: certification failed after every attempt
  kTimedOut,               ///< -6: the time limit passed before a certified trajectory
  kPreempted,              ///< -7: a cancel (PlanOptions::termination) before a certified one
  kStartStateInCollision,  ///< -10
  kGoalInCollision,        ///< -12
  kNoIkSolution,           ///< -31
};

const char* planStatusName(PlanStatus status);

struct GroupGoal {
  std::optional<Eigen::Isometry3d> tcp_frame;    ///< world TCP frame of the group's tool
  std::optional<Eigen::VectorXd> configuration;  ///< the group's joint values (its order)
  /// For a tcp_frame: stacked joint -> [lower, upper] the IK answer must keep (room for the
  /// scripted moves that follow the motion).
  std::map<int, std::pair<double, double>> joint_bounds;
  /// For a tcp_frame: a further test of an IK answer (an assembly's: the scripted moves that
  /// follow the motion certify from it), preferred: when no answer passes it, the nearest valid
  /// one is taken. Empty: none.
  std::function<bool(const Eigen::VectorXd&)> leaves_way;

  static GroupGoal toFrame(const Eigen::Isometry3d& X_WT) {
    GroupGoal goal;
    goal.tcp_frame = X_WT;
    return goal;
  }
  static GroupGoal toConfiguration(const Eigen::VectorXd& q) {
    GroupGoal goal;
    goal.configuration = q;
    return goal;
  }
};

struct PlanOptions {
  PlanOptions() {
    // Certification is the judge of a trajectory: the optimizer stops once it improves slowly.
    gpmp.optimizer.termination = Termination::afterIterations(30);
    gpmp.optimizer.relative_decrease = 1e-4;
  }
  GpmpOptions gpmp;
  RrtOptions rrt;
  TimingOptions timing;
  IkOptions ik;
  CertifyOptions certify;
  double clearance_m = 0.10;  ///< the target (the seed paper's); missing it is a warning
  /// The request asked for the cable term explicitly ("cable": true): planning a scene without
  /// cable models is then refused (planMotion throws std::invalid_argument starting "cable: ")
  /// rather than planned without the term.
  bool require_cable = false;
  /// Optimizations per plan: the first, then each with every cost term's sigma times its
  /// attempt_scale (cost_terms.hpp: the collision terms' halved, 4x their weight), while
  /// the result collides, breaks a limit, or misses the clearance target somewhere other than at
  /// its start or goal (where stronger weights cannot help).
  int attempts = 3;
  /// The user's budget for the whole plan: planMotion turns it into a deadline at its start, which
  /// bounds the seed, the optimizer, the attempts and certification.
  double time_limit_s = 30.0;
  /// The caller's stop conditions, combined with the time limit's deadline: cancel flags (once one
  /// is set the plan stops with kPreempted; checked between stages, by the RRT, the optimizer and
  /// the certifier) and an outer deadline (a request's; kTimedOut). Its iteration cap is not used.
  Termination termination;
  /// Called as the plan enters a stage ("ik", "seed", "optimize", "certify") with the fraction of
  /// the plan's work done so far (0..1, non-decreasing).
  std::function<void(const std::string& stage, double fraction)> progress;
};

struct PlanResult {
  PlanStatus status = PlanStatus::kPlanningFailed;
  std::string message;
  TimedTrajectory trajectory;
  Eigen::VectorXd goal;  ///< the goal configuration (after IK)
  SphereClearance sphere_clearance;
  Certificate certificate;
  int iterations = 0;
  /// Joint-space length (Euclidean norm over the stacked joints, m and rad alike) of the seed
  /// path the optimizer starts from (after its shortcutting); 0 without a seed.
  double seed_length = 0.0;
  /// The optimizer's cost terms before and after the optimization that gave the trajectory.
  CostReport initial_costs, final_costs;
  std::vector<std::string> warnings;
  /// What execution rebuilds the optimizer's graph from (TrajectoryEstimator): the support states
  /// the trajectory was timed from (positions optimized, velocities from the positions, ends
  /// exact), the attempt's cost-term sigmas, and the joints held at their start. Empty for
  /// scripted moves.
  struct Optimized {
    std::vector<Eigen::VectorXd> states;
    TermSigmas sigmas;
    std::vector<int> fixed_joints;
  } optimized;
  struct Timing {
    double ik_ms = 0.0, seed_ms = 0.0, optimize_ms = 0.0, certify_ms = 0.0, total_ms = 0.0;
    double search_ms = 0.0;  ///< of seed_ms, the search itself (RRT-Connect, or the direct motion)
  } timing;
};

/// What one motion is planned in.
struct MotionScene {
  /// The motion's collision model: spheres (with those of carried objects), self pairs, and the
  /// links that move (robot::RobotCollisionModel's moving_links).
  std::shared_ptr<const costs::RobotCollisionModel> robot;
  std::shared_ptr<const geometry::DistanceField> field;  ///< the static scene
  std::shared_ptr<const MeshCertifier> certifier;
  CertifyScene certify;
  /// The learned models of the robot's cables (cable_models.hpp; the server's
  /// RobotCatalog::cableModels, WorkspaceOptions::cables), or null when it has none: the
  /// optimizer's cable term keeps them clear (GpmpOptions::cable).
  std::shared_ptr<const cable::CableModels> cables;
};

/// Plans from `start` to the goals (groups left out stay where they are).
/// @throws std::invalid_argument for an unknown group, wrong sizes, an incomplete scene, or
///   options.require_cable with options.gpmp.cable and a scene without cable models.
PlanResult planMotion(const MotionScene& scene, const Eigen::VectorXd& start,
                      const std::map<std::string, GroupGoal>& goals,
                      const PlanOptions& options = {});

/// Moves stacked joint `joint` by `delta` from `start` (rest to rest, a cubic), timed and
/// certified; the sphere clearance is reported but not enforced (the meshes are the truth for
/// moves this close to the work). Status kSucceeded, kStartStateInCollision (outside the limits),
/// kGoalInCollision (the end outside the limits) or kInvalidMotionPlan.
/// @throws std::invalid_argument for a joint index out of range or an incomplete scene.
PlanResult scriptedMotion(const MotionScene& scene, const Eigen::VectorXd& start, int joint,
                          double delta, const PlanOptions& options = {});

}  // namespace cast::planning
