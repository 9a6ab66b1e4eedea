#include "pipeline_internal.hpp"

#include "cast/robot/kinematics.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>

namespace cast::planning::internal {
namespace {

// Links declared to meet only each other (bridges on one rail) cannot pass each other: a goal
// they would have to pass through each other to reach is no goal. Checked on the straight joint
// motion from the start, their spheres only.
bool keepsRailOrder(const costs::RobotCollisionModel& robot, const Eigen::VectorXd& start,
                    const Eigen::VectorXd& goal) {
  const robot::RobotModel& model = robot.robot();
  std::vector<const costs::RobotCollisionModel::LinkPair*> rails;
  for (const auto& pair : robot.pairs()) {
    if (!model.links()[pair.link_a].only_meets.empty() &&
        !model.links()[pair.link_b].only_meets.empty()) {
      rails.push_back(&pair);
    }
  }
  if (rails.empty()) return true;
  robot::KinematicsWorkspace ws(model);
  const auto spheres = robot.spheres().spheres();
  constexpr int kSteps = 32;
  for (int s = 0; s <= kSteps; ++s) {
    robot::forwardKinematics(model, ws, start + (goal - start) * (static_cast<double>(s) / kSteps));
    for (const auto* p : rails) {
      for (int a = p->first_a; a < p->first_a + p->count_a; ++a) {
        const auto& sa = spheres[static_cast<std::size_t>(a)];
        const Eigen::Vector3d ca = ws.X_WL(sa.link) * sa.sphere.center;
        for (int b = p->first_b; b < p->first_b + p->count_b; ++b) {
          const auto& sb = spheres[static_cast<std::size_t>(b)];
          if ((ca - ws.X_WL(sb.link) * sb.sphere.center).norm() <
              sa.sphere.radius + sb.sphere.radius) {
            return false;
          }
        }
      }
    }
  }
  return true;
}

// The goals given as configurations, written into `goal`.
void applyConfigurations(const robot::RobotModel& model,
                         const std::map<std::string, GroupGoal>& goals, Eigen::VectorXd& goal) {
  for (const auto& [name, target] : goals) {
    const robot::Group* group = model.findGroup(name);
    if (!target.configuration) continue;
    if (target.configuration->size() != static_cast<Eigen::Index>(group->q_indices.size())) {
      throw std::invalid_argument("plan: goal of group '" + name + "' needs " +
                                  std::to_string(group->q_indices.size()) + " joint values");
    }
    for (std::size_t i = 0; i < group->q_indices.size(); ++i) {
      goal[group->q_indices[i]] = (*target.configuration)[static_cast<Eigen::Index>(i)];
    }
  }
}

// options.ik narrowed to a goal's joint bounds.
IkOptions boundedIk(const robot::RobotModel& model, const std::string& name,
                    const GroupGoal& target, const IkOptions& ik) {
  IkOptions bounded = ik;
  if (target.joint_bounds.empty()) return bounded;
  bounded.lower = model.lowerLimits();
  bounded.upper = model.upperLimits();
  for (const auto& [joint, range] : target.joint_bounds) {
    if (joint < 0 || joint >= model.dof() || !(range.first <= range.second)) {
      throw std::invalid_argument("plan: bad joint bounds for group '" + name + "'");
    }
    bounded.lower[joint] = std::max(bounded.lower[joint], range.first);
    bounded.upper[joint] = std::min(bounded.upper[joint], range.second);
  }
  return bounded;
}

// Tool frames by one IK from `goal`, over the joints of their groups (one group, or groups that
// share joints and so must be solved together): the new goal, or why there is none.
StageStatus solveToolGoals(const MotionScene& scene, const Eigen::VectorXd& start,
                           const std::vector<std::string>& names,
                           const std::map<std::string, GroupGoal>& goals, const IkOptions& ik,
                           Eigen::VectorXd& goal) {
  const costs::RobotCollisionModel& robot = *scene.robot;
  const geometry::DistanceField& field = *scene.field;
  const robot::RobotModel& model = robot.robot();
  std::vector<ToolTarget> targets;
  IkOptions bounded = ik;
  std::string joined;
  for (const std::string& name : names) {
    const robot::Tool* tool = model.findToolOfGroup(name);
    if (tool == nullptr) throw std::invalid_argument("plan: group '" + name + "' has no tool");
    const GroupGoal& target = goals.at(name);
    targets.push_back({tool, *target.tcp_frame});
    const IkOptions own = boundedIk(model, name, target, ik);
    if (own.lower.size() != 0) {
      if (bounded.lower.size() == 0) {
        bounded.lower = own.lower;
        bounded.upper = own.upper;
      } else {
        bounded.lower = bounded.lower.cwiseMax(own.lower);
        bounded.upper = bounded.upper.cwiseMin(own.upper);
      }
    }
    if (!joined.empty()) joined += " and ";
    joined += name;
  }
  const auto valid = [&](const Eigen::VectorXd& q) {
    return sphereStateValid(robot, field, q) && keepsRailOrder(robot, start, q) &&
           scene.certifier->armContact(q).empty();
  };
  const bool ways = std::any_of(names.begin(), names.end(), [&](const std::string& name) {
    return static_cast<bool>(goals.at(name).leaves_way);
  });
  // An answer that leaves the moves after it their way; if none does, the nearest valid one
  // (the move that cannot be made then fails as itself).
  IkResult solved = solveIk(model, targets, goal, bounded, [&](const Eigen::VectorXd& q) {
    return valid(q) && std::all_of(names.begin(), names.end(), [&](const std::string& name) {
             const GroupGoal& target = goals.at(name);
             return !target.leaves_way || target.leaves_way(q);
           });
  });
  if (!solved.success && ways) solved = solveIk(model, targets, goal, bounded, valid);
  if (solved.success) {
    goal = solved.q;
    return {};
  }
  std::ostringstream text;
  text << "no collision-free IK solution for " << joined
       << (names.size() > 1 ? " together (they share joints; worst residual " : " (best residual ")
       << solved.position_error_m << " m, " << solved.angle_error_rad << " rad)";
  const bool reached = solved.position_error_m <= bounded.position_tolerance_m &&
                       solved.angle_error_rad <= bounded.angle_tolerance_rad;
  if (reached)
    text << "; the closest solution collides: " << sphereConflict(robot, field, solved.q);
  return {PlanStatus::kNoIkSolution, text.str()};
}

}  // namespace

void checkScene(const MotionScene& scene) {
  if (!scene.robot || !scene.field || !scene.certifier) {
    throw std::invalid_argument("plan: the motion scene needs a robot, a field and a certifier");
  }
}

Termination planTermination(const PlanOptions& options, Clock::time_point begin) {
  const Clock::time_point deadline =
      begin + std::chrono::duration_cast<Clock::duration>(
                  std::chrono::duration<double>(std::clamp(options.time_limit_s, 0.0, 1e9)));
  return Termination::at(deadline) || options.termination;
}

RrtOptions seedOptions(const PlanOptions& options, const Termination& plan) {
  RrtOptions rrt = options.rrt;
  rrt.termination |= plan;
  if (plan.deadline()) {
    const double reserve_s = std::min(kLaterStagesShare * options.time_limit_s, kLaterStagesMax_s);
    rrt.termination |=
        Termination::at(*plan.deadline() - std::chrono::duration_cast<Clock::duration>(
                                               std::chrono::duration<double>(reserve_s)));
  }
  return rrt;
}

CertifyOptions certifyOptions(const PlanOptions& options, const Termination& plan) {
  CertifyOptions certify = options.certify;
  certify.termination |= plan;
  return certify;
}

StageStatus validateStart(const costs::RobotCollisionModel& robot,
                          const geometry::DistanceField& field, const Eigen::VectorXd& start) {
  if (!robot.robot().withinLimits(start)) {
    return {PlanStatus::kStartStateInCollision, "the start is outside the joint limits"};
  }
  if (!sphereStateValid(robot, field, start)) {
    return {PlanStatus::kStartStateInCollision,
            "the start configuration is in collision: " + sphereConflict(robot, field, start)};
  }
  return {};
}

StageStatus validateGoal(const costs::RobotCollisionModel& robot,
                         const geometry::DistanceField& field, const Eigen::VectorXd& goal,
                         const MeshCertifier* certifier) {
  if (!robot.robot().withinLimits(goal)) {
    return {PlanStatus::kGoalInCollision, "the goal is outside the joint limits"};
  }
  if (!sphereStateValid(robot, field, goal)) {
    return {PlanStatus::kGoalInCollision,
            "the goal configuration is in collision: " + sphereConflict(robot, field, goal)};
  }
  if (certifier != nullptr) {
    if (const std::string contact = certifier->armContact(goal); !contact.empty()) {
      return {PlanStatus::kGoalInCollision, "the goal configuration is in collision: " + contact};
    }
  }
  return {};
}

JointSplit splitJoints(const robot::RobotModel& model,
                       const std::map<std::string, GroupGoal>& goals) {
  JointSplit split;
  for (const auto& [name, target] : goals) {
    const robot::Group* group = model.findGroup(name);
    if (group == nullptr) throw std::invalid_argument("plan: unknown group '" + name + "'");
    split.active.insert(split.active.end(), group->q_indices.begin(), group->q_indices.end());
  }
  std::sort(split.active.begin(), split.active.end());
  split.active.erase(std::unique(split.active.begin(), split.active.end()), split.active.end());
  for (int j = 0; j < model.dof(); ++j) {
    if (!std::binary_search(split.active.begin(), split.active.end(), j)) split.fixed.push_back(j);
  }
  return split;
}

GoalStage solveGoal(const MotionScene& scene, const Eigen::VectorXd& start,
                    const std::map<std::string, GroupGoal>& goals, const IkOptions& ik) {
  const auto ik_start = Clock::now();
  GoalStage stage;
  stage.goal = start;
  const robot::RobotModel& model = scene.robot->robot();
  applyConfigurations(model, goals, stage.goal);
  // Tool frames of groups that share joints are solved together; the others one by one.
  std::vector<std::vector<std::string>> together;
  for (const auto& [name, target] : goals) {
    if (!target.tcp_frame) continue;
    const std::vector<int>& joints = model.findGroup(name)->q_indices;
    std::vector<std::string> merged = {name};
    for (auto it = together.begin(); it != together.end();) {
      const bool shares = std::any_of(it->begin(), it->end(), [&](const std::string& other) {
        const std::vector<int>& theirs = model.findGroup(other)->q_indices;
        return std::any_of(joints.begin(), joints.end(), [&](int q) {
          return std::find(theirs.begin(), theirs.end(), q) != theirs.end();
        });
      });
      if (shares) {
        merged.insert(merged.end(), it->begin(), it->end());
        it = together.erase(it);
      } else {
        ++it;
      }
    }
    together.push_back(std::move(merged));
  }
  for (const std::vector<std::string>& names : together) {
    stage.status = solveToolGoals(scene, start, names, goals, ik, stage.goal);
    if (!stage.status.ok()) break;
  }
  stage.ms = msSince(ik_start);
  return stage;
}

PlanStatus seedFailureStatus(RrtStatus status) {
  switch (status) {
    case RrtStatus::kCancelled: return PlanStatus::kPreempted;
    case RrtStatus::kTimeout: return PlanStatus::kTimedOut;
    default: return PlanStatus::kPlanningFailed;
  }
}

SeedStage seedPath(const MotionScene& scene, const Eigen::VectorXd& start,
                   const Eigen::VectorXd& goal, const std::vector<int>& active,
                   const PlanOptions& options, const Termination& plan) {
  SeedStage stage;
  if (plan.cancelled()) {
    stage.status = {PlanStatus::kPreempted, "cancelled before the RRT seed"};
    return stage;
  }
  const auto seed_start = Clock::now();
  stage.rrt =
      rrtConnect(*scene.robot, *scene.field, start, goal, seedOptions(options, plan), active);
  stage.ms = msSince(seed_start);
  if (stage.rrt.status == RrtStatus::kCancelled) {
    stage.status = {PlanStatus::kPreempted, "cancelled during the RRT seed"};
  } else if (!stage.rrt.solved()) {
    stage.status = {seedFailureStatus(stage.rrt.status), "RRT-Connect: " + stage.rrt.message};
  }
  return stage;
}

TimingStage timeStates(const robot::RobotModel& model, const std::vector<Eigen::VectorXd>& states,
                       double dt, const TimingOptions& timing) {
  TimingStage stage;
  try {
    stage.trajectory = timeParameterize(model, states, dt, timing);
  } catch (const TooManySamples& e) {
    stage.status = TimingStage::Status::kTooManySamples;
    stage.message = e.what();
  } catch (const TimingFailed& e) {
    stage.status = TimingStage::Status::kInfeasible;
    stage.message = e.what();
  }
  return stage;
}

StageStatus timePlan(const robot::RobotModel& model, const std::vector<Eigen::VectorXd>& states,
                     double dt, const TimingOptions& timing, TimedTrajectory& trajectory) {
  TimingStage timed = timeStates(model, states, dt, timing);
  switch (timed.status) {
    case TimingStage::Status::kTimed: trajectory = std::move(timed.trajectory); return {};
    case TimingStage::Status::kTooManySamples:
      return {PlanStatus::kInvalidMotionPlan, std::move(timed.message)};
    case TimingStage::Status::kInfeasible: break;
  }
  throw TimingFailed(timed.message);
}

CertifyStage certifyTrajectory(const MotionScene& scene, const TimedTrajectory& trajectory,
                               const CertifyOptions& options) {
  CertifyStage stage;
  const auto certify_start = Clock::now();
  stage.certificate = scene.certifier->certify(*scene.robot, scene.certify, trajectory, options);
  stage.ms = msSince(certify_start);
  if (!stage.certificate.passed()) {
    stage.status = {failedCertificateStatus(stage.certificate), stage.certificate.violation};
  }
  return stage;
}

PlanStatus failedCertificateStatus(const Certificate& c) {
  switch (c.ended) {
    case Certificate::Ended::kCancelled: return PlanStatus::kPreempted;
    case Certificate::Ended::kAtDeadline: return PlanStatus::kTimedOut;
    case Certificate::Ended::kComplete: break;
  }
  return PlanStatus::kInvalidMotionPlan;
}

std::string clearanceWarning(const Certificate& c, double target) {
  std::ostringstream text;
  text << "obstacle clearance " << c.obstacle.distance_m << " m is below the target " << target
       << " m (at t = " << c.obstacle.time_s << " s, " << c.obstacle.link << " to '"
       << c.obstacle.other << "')";
  return text.str();
}

}  // namespace cast::planning::internal
