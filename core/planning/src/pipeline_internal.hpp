#pragma once
// Private to cast_planning: the stages of a plan (plan_stages.cpp) that planMotion,
// scriptedMotion, the OMPL baseline and planRemainder are built from, and the checks and messages
// they share. Each stage returns its own result with a status: kSucceeded to go on, anything else
// ends the plan with that status and message.

#include "cast/planning/pipeline.hpp"

#include <chrono>
#include <string>
#include <vector>

namespace cast::planning::internal {

using Clock = std::chrono::steady_clock;

inline double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

/// @throws std::invalid_argument for a scene without a robot, a field or a certifier.
void checkScene(const MotionScene& scene);

/// What a stage says about the plan: kSucceeded to go on, or how the plan ends.
struct StageStatus {
  PlanStatus status = PlanStatus::kSucceeded;
  std::string message;
  bool ok() const { return status == PlanStatus::kSucceeded; }
};

/// The plan's stop condition: a deadline options.time_limit_s after `begin`, combined with
/// options.termination (the caller's cancel flags and outer deadline).
Termination planTermination(const PlanOptions& options, Clock::time_point begin);

/// The RRT seed's budget is the plan's time limit less what the later stages (optimization,
/// timing, certification) are kept: this share of the limit, at most kLaterStagesMax_s.
inline constexpr double kLaterStagesShare = 0.25;
inline constexpr double kLaterStagesMax_s = 2.0;

/// options.rrt with the plan's termination and, before the plan's deadline by the later stages'
/// share, the seed's own deadline.
RrtOptions seedOptions(const PlanOptions& options, const Termination& plan);

/// options.certify with the plan's termination.
CertifyOptions certifyOptions(const PlanOptions& options, const Termination& plan);

/// The start: within the joint limits and free on the sphere model (kStartStateInCollision).
StageStatus validateStart(const costs::RobotCollisionModel& robot,
                          const geometry::DistanceField& field, const Eigen::VectorXd& start);

/// The goal: within the joint limits, free on the sphere model and, with a certifier, free of arm
/// contacts on the meshes (kGoalInCollision).
StageStatus validateGoal(const costs::RobotCollisionModel& robot,
                         const geometry::DistanceField& field, const Eigen::VectorXd& goal,
                         const MeshCertifier* certifier);

/// The joints that move (the goal groups', sorted) and the rest, held.
struct JointSplit {
  std::vector<int> active, fixed;
};
/// @throws std::invalid_argument for an unknown group.
JointSplit splitJoints(const robot::RobotModel& model,
                       const std::map<std::string, GroupGoal>& goals);

/// The IK stage: configurations as given, tool frames by IK (collision-free), in the goals' order.
struct GoalStage {
  StageStatus status;  ///< kNoIkSolution
  Eigen::VectorXd goal;
  double ms = 0.0;
};
/// @throws std::invalid_argument for a configuration of the wrong size, a group without a tool
///   or bad joint bounds.
GoalStage solveGoal(const MotionScene& scene, const Eigen::VectorXd& start,
                    const std::map<std::string, GroupGoal>& goals, const IkOptions& ik);

/// The seed stage: RRT-Connect in the subspace of `active` under the plan's termination.
struct SeedStage {
  StageStatus status;  ///< kPreempted, kTimedOut or kPlanningFailed ("RRT-Connect: ...")
  RrtResult rrt;
  double ms = 0.0;
};
SeedStage seedPath(const MotionScene& scene, const Eigen::VectorXd& start,
                   const Eigen::VectorXd& goal, const std::vector<int>& active,
                   const PlanOptions& options, const Termination& plan);

/// The plan status of a seed that found no exact path.
PlanStatus seedFailureStatus(RrtStatus status);

/// The timing stage (timeParameterize), its refusals as a status.
struct TimingStage {
  enum class Status { kTimed, kTooManySamples, kInfeasible };
  Status status = Status::kTimed;
  std::string message;  ///< TimingFailed's (or TooManySamples') text
  TimedTrajectory trajectory;
};
TimingStage timeStates(const robot::RobotModel& model, const std::vector<Eigen::VectorXd>& states,
                       double dt, const TimingOptions& timing);

/// The timing stage of a plan: timeStates into `trajectory`, a trajectory too long to sample
/// ending the plan (kInvalidMotionPlan). @throws TimingFailed as timeParameterize for a path no
/// path speed can time (not a planning status).
StageStatus timePlan(const robot::RobotModel& model, const std::vector<Eigen::VectorXd>& states,
                     double dt, const TimingOptions& timing, TimedTrajectory& trajectory);

/// The certification stage.
struct CertifyStage {
  StageStatus status;  ///< failedCertificateStatus when the certificate does not pass
  Certificate certificate;
  double ms = 0.0;
};
CertifyStage certifyTrajectory(const MotionScene& scene, const TimedTrajectory& trajectory,
                               const CertifyOptions& options);

/// The status of a plan whose only candidate failed certification.
PlanStatus failedCertificateStatus(const Certificate& c);

/// The warning of a certified plan that misses the clearance target.
std::string clearanceWarning(const Certificate& c, double target);

}  // namespace cast::planning::internal
