#pragma once
// Private to cast_planning: the checks and messages that planMotion, scriptedMotion and the OMPL
// baseline share.

#include "cast/planning/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <sstream>
#include <stdexcept>
#include <string>

namespace cast::planning::internal {

/// @throws std::invalid_argument for a scene without a robot, a field or a certifier.
inline void checkScene(const MotionScene& scene) {
  if (!scene.robot || !scene.field || !scene.certifier) {
    throw std::invalid_argument("plan: the motion scene needs a robot, a field and a certifier");
  }
}

/// When a plan that began at `begin` must end: its options.time_limit_s later.
inline std::chrono::steady_clock::time_point planDeadline(
    const PlanOptions& options, std::chrono::steady_clock::time_point begin) {
  return begin + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                     std::chrono::duration<double>(std::max(options.time_limit_s, 0.0)));
}

/// The RRT seed's budget is the plan's time limit less what the later stages (optimization,
/// timing, certification) are kept: this share of the limit, at most kLaterStagesMax_s.
inline constexpr double kLaterStagesShare = 0.25;
inline constexpr double kLaterStagesMax_s = 2.0;

/// options.rrt with the seed's budget (until `deadline`, less the later stages' share) and the
/// plan's cancel flag.
RrtOptions seedOptions(const PlanOptions& options, std::chrono::steady_clock::time_point deadline);

/// options.certify with the plan's deadline and cancel flag.
inline CertifyOptions certifyOptions(const PlanOptions& options,
                                     std::chrono::steady_clock::time_point deadline) {
  CertifyOptions certify = options.certify;
  certify.termination = {deadline, options.cancel};
  return certify;
}

/// The status of a plan whose only candidate failed certification.
inline PlanStatus failedCertificateStatus(const Certificate& c) {
  switch (c.ended) {
    case Certificate::Ended::kCancelled: return PlanStatus::kPreempted;
    case Certificate::Ended::kAtDeadline: return PlanStatus::kTimedOut;
    case Certificate::Ended::kComplete: break;
  }
  return PlanStatus::kInvalidMotionPlan;
}

/// The warning of a certified plan that misses the clearance target.
inline std::string clearanceWarning(const Certificate& c, double target) {
  std::ostringstream text;
  text << "obstacle clearance " << c.obstacle.distance_m << " m is below the target " << target
       << " m (at t = " << c.obstacle.time_s << " s, " << c.obstacle.link << " to '"
       << c.obstacle.other << "')";
  return text.str();
}

}  // namespace cast::planning::internal
