#pragma once
// The planning pipeline for one motion: goal (tool frames by IK or configurations, per group) ->
// RRT-Connect seed -> GPMP optimization -> timing -> certification on the meshes. A trajectory
// that touches anything is never returned as succeeded: when certification fails the optimizer
// runs again with collision weights 4x stronger (sigma / 2), up to `attempts` times. A
// collision-free plan that misses the clearance target succeeds with a warning stating the
// clearance achieved.

#include "cast/planning/certification.hpp"
#include "cast/planning/gpmp.hpp"
#include "cast/planning/inverse_kinematics.hpp"
#include "cast/planning/rrt_seed.hpp"
#include "cast/planning/time_parameterization.hpp"

#include <Eigen/Geometry>

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace cast::planning {

enum class PlanStatus {
  kSucceeded,
  kPlanningFailed,         ///< MoveIt -1
  kInvalidMotionPlan,      ///< -2: certification failed after every attempt
  kStartStateInCollision,  ///< -10
  kGoalInCollision,        ///< -12
  kNoIkSolution,           ///< -31
};

const char* planStatusName(PlanStatus status);

struct GroupGoal {
  std::optional<Eigen::Isometry3d> tcp_frame;    ///< world TCP frame of the group's tool
  std::optional<Eigen::VectorXd> configuration;  ///< the group's joint values (its order)
};

struct PlanOptions {
  GpmpOptions gpmp;
  RrtOptions rrt;
  TimingOptions timing;
  IkOptions ik;
  CertifyOptions certify;
  double clearance_m = 0.10;  ///< the target (the seed paper's); missing it is a warning
  int attempts = 3;
};

struct PlanResult {
  PlanStatus status = PlanStatus::kPlanningFailed;
  std::string message;
  TimedTrajectory trajectory;
  Eigen::VectorXd goal;  ///< the goal configuration (after IK)
  SphereClearance sphere_clearance;
  Certificate certificate;
  int iterations = 0;
  std::vector<std::string> warnings;
  struct Timing {
    double ik_ms = 0.0, seed_ms = 0.0, optimize_ms = 0.0, certify_ms = 0.0, total_ms = 0.0;
  } timing;
};

/// Plans from `start` to the goals (groups left out stay where they are).
/// @throws std::invalid_argument for an unknown group or wrong sizes.
PlanResult planMotion(const GpmpProblem& scene, const MeshCertifier& certifier,
                      const Eigen::VectorXd& start, const std::map<std::string, GroupGoal>& goals,
                      const PlanOptions& options = {});

}  // namespace cast::planning
