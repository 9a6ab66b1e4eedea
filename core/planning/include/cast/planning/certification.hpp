#pragma once
// Certifying a timed trajectory on the exact meshes (FCL) and the joint limits, independently of
// the optimizer's spheres and field, over dense configurations: between consecutive samples the
// joints are interpolated in sub-steps so that no point of the robot (or of an object it carries)
// moves more than `max_step_m`. Checked:
//  - obstacle clearance: every moving body (link collision mesh or carried object) against every
//    scene obstacle and the floor. Links that do not move in the trajectory are not checked
//    against the static scene: their distances to it cannot change;
//  - self clearance: the motion's self-collision link pairs (across the arms, bridge against
//    bridge, the reachable pairs of one arm, carried objects against the other links) and every
//    pair of non-adjacent links of one arm (more than one actuated joint apart, at least one of
//    them moved by a revolute joint, their meshes apart at the reference pose: the optimizer
//    leaves out pairs that its spheres see touching there, such as a tool and its forearm, but
//    their meshes must not touch) on all their bodies, unless both links stand still;
//  - cable clearance: at every dense configuration, every branch of each learned cable
//    (robot::Cable::Model::kCurve with a model in CertifyScene::cables) as a tube of radius the
//    hose radius plus its model's validated test_p99_m, and every enveloped cable (with an
//    envelope in CertifyScene::cables) as the spheres of its bin (cable::CableEnvelope::
//    spheresFor: the sector of its last input joint and gravity (0, 0, -1) seen from its frame
//    link), against
//    the scene, the floor (both only when the cable's arm moves) and the links and carried
//    objects of the other arms and the gantry links of both (the bridges, carts and bases),
//    when the cable or that link moves; never against its own arm's links turned by its
//    revolute joints (the brackets hold the hose off them). The tube is covered by balls along
//    the curve (see "The cable tube" below). The tool loops: where a bin touches, the bin is
//    not the last word: the loop is relaxed at that configuration (cable::envelopeRestShapes,
//    from the starts the envelope was built from, among the robot's spheres at and below its
//    frame link, carried objects included), and each rest shape's particles, as balls of the
//    hose radius plus the envelope's margin (which covers the shapes between configurations as
//    between the envelope's samples; more than half the particle spacing), are checked instead;
//    a contact of those fails. The bins are a superset of the sampled rest shapes and the
//    simulation is the shapes themselves, so this only removes the bins' looseness;
//  - limits: every sample's positions, velocities and accelerations within the robot's limits.
// Names in `allow_contact` (scene objects or carried objects the motion is meant to touch, such
// as the member a nail gun drives into) are left out of every check. Reports the minimum
// obstacle, self, arm and cable clearance with where it occurs; any contact or broken limit fails.
//
// The search. The dense configurations are not all checked: each body pair (a body against an
// obstacle, the floor or another body) is bounded between configurations by its own motion bound
// (robot::MotionBounds: a body against the static scene moves by its link's bound; two bodies by
// their relative motion, so the joints under both do not count). Knowing the distances d_i and
// d_j at configurations i < j, every configuration between them is at least
// (d_i + d_j - m_ij) / 2 away, m_ij the motion bound from i to j. A stretch whose bound is
// positive and at least the running minimum of its category plus `tolerance_m` can neither
// touch nor lower the minimum by more than the tolerance, and is dropped; any other is split
// (branch and bound, lowest bound first) down to neighbouring configurations. So the reported
// minima are at most tolerance_m above the true minima over the dense configurations, a pair
// that could touch there is always computed, and where a stretch is dropped its pair is clear
// continuously, not only at the configurations.
//
// The cable tube. A branch's curve is sampled at kCableSpheres points x_k at equal steps of s
// (cable::predictedCurve, on a grid kCableRefine times finer), and each x_k carries a ball of
// radius r + L_k / 2, r the tube's radius and L_k the longer of the arcs from x_k to its
// neighbours (measured on the finer grid). Every point z of the tube lies within r of some curve
// point y, and y lies within half its arc's length of one of the arc's ends x_k, so
// |z - x_k| <= r + L_k / 2: the union of the balls contains the tube. The cable's distances are
// the balls' exact distances (a ball against a mesh, geometry::sphereMeshDistance; the floor;
// a cable's bounding ball against each object's bounding box first), so the reported cable
// clearance is a lower bound of the tube's, low by at most L_k / 2 (about 1.3 cm on bar_lab's
// 0.58 m forearm run). They are computed at the dense configurations only; between them the
// hose moves about as the links that carry it (max_step_m), its shape by what the network does.

#include "cast/cable/cable_envelope.hpp"
#include "cast/cable/cable_models.hpp"
#include "cast/common/termination.hpp"
#include "cast/costs/collision_model.hpp"
#include "cast/geometry/exact_distance.hpp"
#include "cast/planning/time_parameterization.hpp"

#include <Eigen/Geometry>

#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace cast::planning {

struct CertifyOptions {
  double max_step_m = 0.01;  ///< largest motion of any robot point between checks
  /// Clearances beyond this are reported as this (bounding spheres and FCL stop early): the
  /// figures that matter are the small ones.
  double report_limit_m = 0.5;
  /// How far above the true minimum (over the dense configurations) a reported minimum may be:
  /// the slack that lets the search drop stretches near, but not below, the minimum.
  double tolerance_m = 1e-3;
  double limit_tolerance = 1e-6;  ///< relative slack on velocity and acceleration limits
  /// Whether a cable contact (a learned curve's tube or a tool loop's envelope) fails the
  /// certificate; when false it is reported (Certificate::cable, ::envelope, ::cable_contact)
  /// and the plan keeps it as a warning (the plan option "cable_contact_fails": false).
  bool cable_contact_fails = true;
  /// The search stops at the deadline or once the cancel flag is set (checked every few
  /// distances, well within 50 ms): the certificate then does not pass (Certificate::ended).
  Termination termination;
};

struct MeshClearance {
  double distance_m = std::numeric_limits<double>::infinity();
  double time_s = 0.0;
  std::string link;   ///< robot link or carried object
  std::string other;  ///< scene object, "floor", or the other link / carried object
  /// For the cable clearance: the branch of a curve cable (1-based, as in the violation text);
  /// 0 for an enveloped cable and in the other categories.
  int branch = 0;
};

struct Certificate {
  bool collision_free = true;
  bool within_limits = true;
  MeshClearance obstacle;
  MeshClearance self;  ///< the motion's self-collision pairs: across the arms, bridges, carried
  MeshClearance arm;   ///< the non-adjacent pairs of one arm that only the meshes check
  /// The learned cable curves (a tube per branch): `link` names the cable, `branch` its branch.
  /// A contact fails the certificate. Infinite with empty names when no cable is checked.
  MeshClearance cable;
  /// The enveloped cables (the tool loops' binned spheres), as `cable`. Where a loop's bin
  /// touches, the loop is simulated at that configuration (see "The tool loops" above) and its
  /// rest shapes, inflated by the envelope's margin, stand for the bin.
  MeshClearance envelope;
  /// Configurations at which a tool loop was simulated because its bin touched.
  int loop_simulations = 0;
  /// The first cable contact when CertifyOptions::cable_contact_fails is false ("t = 6.1 s:
  /// robot1_tool_loop touches 'column_left'"); empty without one.
  std::string cable_contact;
  /// The first problem found: "t = 1.24 s: robot1_gripper touches 'table'",
  /// "t = 1.2 s: robot1_cable (branch 2) touches 'table'" or
  /// "t = 0.5 s: robot1_joint_2 acceleration 3.2 exceeds the limit 3".
  std::string violation;
  std::size_t configurations = 0;  ///< dense configurations covered
  std::size_t exact_queries = 0;   ///< mesh-mesh distances computed (FCL)
  double tolerance_m = 0.0;        ///< CertifyOptions::tolerance_m of this certificate
  /// Whether the search ran to its end; if not, `violation` says where it stopped.
  enum class Ended { kComplete, kAtDeadline, kCancelled };
  Ended ended = Ended::kComplete;

  bool passed() const { return collision_free && within_limits && ended == Ended::kComplete; }
};

/// The closest pair of one category at one configuration and its witness points.
struct ClosestPair {
  /// Exact mesh distance (m), 0 for touching meshes, capped at the report limit.
  double distance_m = std::numeric_limits<double>::infinity();
  std::string link;   ///< robot link or carried object; empty when no pair is within the limit
  std::string other;  ///< scene object, "floor", or the other link / carried object
  int branch = 0;     ///< for the cable category, as MeshClearance::branch
  /// The nearest points of `link` and `other`, world frame (m); NaN when not known (no pair
  /// within the limit, or touching meshes, for which FCL gives no witness).
  Eigen::Vector3d p_W_link = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d p_W_other = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
};

/// The clearances at one configuration, in the certificate's categories.
struct ConfigurationClearance {
  ClosestPair obstacle;
  ClosestPair self;
  ClosestPair arm;
  /// `link` the cable; its witness is on the cable's covering ball, not on the hose's axis.
  /// Infinite with empty names when no cable is checked.
  ClosestPair cable;
};

/// An object carried by a link during one motion.
struct CarriedMesh {
  int link = -1;
  Eigen::Isometry3d X_LO = Eigen::Isometry3d::Identity();  ///< object frame in the link frame
  std::shared_ptr<const geometry::MeshBvh> mesh;           ///< object frame, named by its id
};

/// What one motion is checked against, besides its collision model's self-collision pairs.
struct CertifyScene {
  std::vector<std::shared_ptr<const geometry::MeshBvh>> obstacles;  ///< world frame, named
  std::vector<CarriedMesh> carried;
  std::vector<std::string> allow_contact;
  /// The models of the robot's cables (MotionScene::cables; null: none): each curve cable with a
  /// learned model is checked as its tube, each enveloped cable with an envelope as its bins.
  std::shared_ptr<const cable::CableModels> cables;
};

/// The robot's link meshes and the envelopes of its enveloped cables, built once per robot.
class MeshCertifier {
 public:
  /// The balls that cover a branch's tube (see "The cable tube"), and the finer grid their arcs
  /// are measured on.
  static constexpr int kCableSpheres = 24;
  static constexpr int kCableRefine = 4;

  /// @throws geometry::MeshError when a collision mesh cannot be read.
  explicit MeshCertifier(std::shared_ptr<const robot::RobotModel> robot);

  const robot::RobotModel& robot() const { return *robot_; }

  /// `robot` is the motion's collision model (its self pairs include those of carried objects).
  /// Thread-safe: the certifier is immutable, every call keeps its own working memory.
  /// @throws std::invalid_argument for a collision model of another robot, a carried mesh on an
  ///   unknown link, cable models of another robot (counts, inputs, an envelope's cable or frame
  ///   link), or a non-positive
  ///   max_step_m or report_limit_m or negative tolerance_m.
  Certificate certify(const costs::RobotCollisionModel& robot, const CertifyScene& scene,
                      const TimedTrajectory& trajectory, const CertifyOptions& options = {}) const;

  /// The exact mesh clearances at `configurations` (stacked joint values, e.g. the trajectory at
  /// chosen times), over the body pairs certify() checks for `trajectory` (so links that stand
  /// still in it are not measured against the static scene): for drawing a clearance curve and
  /// the closest pair. Each category's minimum is exact up to `report_limit_m` (beyond it the
  /// limit, without a pair). Costs one mesh-mesh distance per pair that its bounding spheres do
  /// not rule out, per configuration. Thread-safe as certify().
  /// @throws std::invalid_argument as certify() for the model and scene, for a non-positive
  ///   report_limit_m, or for a configuration of the wrong size.
  std::vector<ConfigurationClearance> clearances(const costs::RobotCollisionModel& robot,
                                                 const CertifyScene& scene,
                                                 const TimedTrajectory& trajectory,
                                                 std::span<const Eigen::VectorXd> configurations,
                                                 double report_limit_m = 0.5) const;

  /// The first contact between non-adjacent links of one arm at q ("robot1_link_4 touches
  /// 'robot1_link_6'"), or empty: the pairs the sphere model cannot see (they touch within its
  /// margin at the reference pose), checked on the meshes for IK answers, starts and goals.
  std::string armContact(const Eigen::VectorXd& q) const;

 private:
  std::shared_ptr<const robot::RobotModel> robot_;
  std::vector<std::shared_ptr<const geometry::MeshBvh>> link_meshes_;  // by link index (or null)
  std::vector<std::pair<int, int>> arm_pairs_;  // non-adjacent link pairs of one arm, a < b
};

}  // namespace cast::planning
