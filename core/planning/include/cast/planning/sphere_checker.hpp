#pragma once
// The sphere model of one motion against the scene's distance field and against itself: the
// RRT seed's state and motion checks, and the start, goal and IK checks of the pipeline.
//
// A state is valid when every obstacle-facing sphere clears the field less its interpolation
// bound (a lower bound of the true distance, so interpolation never hides an obstacle) and no
// sphere pair of the self-collision link pairs overlaps. Each link is tried first as one bounding
// sphere (its spheres' hull): a link whose bounding sphere is clear needs none of its spheres;
// for pairs across two groups (the arms), a link is tried first against the other group's
// bounding sphere.
//
// A motion (the straight joint-space segment q(s) = a + s (b - a)) is checked by conservative
// advancement: at s, every sphere's clearance c (to the field, or the gap of a sphere pair) is
// known, and no sphere centre moves faster than the motion bound M of its link (of its pair's
// relative motion, for a pair) per unit s (robot::MotionBounds), so the segment up to s + c / M
// is free; the next check is there. Near obstacles the step also uses the link's geometry at s: a
// revolute joint j moves a point at distance rho_j from its axis by |dq_j| rho_j per unit s, and
// rho_j grows at most by the motion of the joints after j, so a link moves at most A h + B h^2 / 2
// over a step h (A from the rho_j now, B from the worst-case reaches); the larger of the two steps
// is taken. Far from obstacles one step covers the whole segment; near
// them the steps shrink with the clearance. The motion is valid when the steps reach s = 1 with
// every clearance at least kMotionClearance_m (a motion that grazes a sphere cannot be proven
// free in finitely many steps). Unlike checks at fixed spacing, nothing between the checks is
// left unproven.
//
// Not thread-safe: a checker owns the working memory of one thread (one per RRT query). The
// robot model and field it refers to must outlive it.

#include "cast/costs/collision_model.hpp"
#include "cast/geometry/distance_field.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace cast::planning {

class SphereChecker {
 public:
  /// The least sphere clearance (m) a valid motion keeps at its checks.
  static constexpr double kMotionClearance_m = 1e-4;
  /// A motion needing more checks than this is refused (fail closed).
  static constexpr int kMaxMotionChecks = 100000;

  SphereChecker(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field);

  /// Whether configuration q (all dof joints) is collision-free.
  bool valid(const Eigen::VectorXd& q);
  /// Whether the straight motion from a to b is collision-free throughout. On failure,
  /// `last_valid` (when given) is set to the s in [0, 1) up to which it is proven free.
  bool motionValid(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                   double* last_valid = nullptr);

  /// Why q is not valid: "robot2_nailgun reaches 0.031 m into the scene (near 'wall')" or
  /// "robot2_nailgun overlaps robot1_tool0 by 0.012 m", the deepest conflict; empty when valid.
  std::string conflict(const Eigen::VectorXd& q);

  /// What has blocked this checker's states and motions so far: the pair that blocked most
  /// often, with how often and how deep ("robot2_link_4 and the scene near 'wall': 412 times,
  /// 0.081 m deep"); empty when nothing was blocked.
  std::string blockingSummary() const;
  std::size_t stateChecks() const { return state_checks_; }

 private:
  // A conflict: a link against the scene (other < 0) or against another link.
  struct Block {
    int link = -1, other = -1;
    std::size_t count = 0;
    double depth = 0.0;
    Eigen::Vector3d where = Eigen::Vector3d::Zero();  // a sphere centre, for the scene's name
  };

  void kinematics(const Eigen::VectorXd& q);
  const Eigen::Vector3d& centre(int sphere);
  const Eigen::Vector3d& boundCentre(int link) const;
  double fieldClearance(const Eigen::Vector3d& p_W) const;
  // The least clearance of link's spheres (its obstacle spheres [first, first + count)).
  double sphereClearance(const costs::RobotCollisionModel::LinkSpheres& link, int* deepest);
  // The largest step h with A h + B h^2 / 2 <= c for the link's motion along delta at the current
  // configuration, leaving out the first `shared` joints of its chain (a pair's common joints).
  void localMotion(int link, std::size_t shared, const Eigen::VectorXd& delta, double* A,
                   double* B) const;
  // The least gap between the sphere pairs of a link pair when it is below `cap`, else `cap`; it
  // may stop early, with any gap found below `stop_below`.
  double pairGap(const costs::RobotCollisionModel::LinkPair& pair, double cap, double stop_below);
  void noteBlock(int link, int other, double depth, const Eigen::Vector3d& where);

  const costs::RobotCollisionModel& robot_;
  const geometry::DistanceField& field_;
  double field_bound_;  // the field's interpolation bound
  robot::KinematicsWorkspace ws_;
  std::vector<Eigen::Vector3d> centre_W_;  // sphere centres, computed when needed
  std::vector<unsigned> centre_epoch_;     // per sphere: the epoch its centre was computed at
  unsigned epoch_ = 0;                     // one per kinematics() call
  std::vector<Eigen::Vector3d> bound_W_;   // per link: its bounding sphere's centre
  std::vector<int> sphere_links_;             // the links with spheres
  std::vector<double> pair_reach_;            // per pair: the sum of its bounding radii
  std::vector<std::size_t> pair_shared_;      // per pair: the joints its links' chains share
  // The pairs of one link with the links of another group, tried together against that group's
  // bounding sphere; the pairs within a group alone.
  struct PairRun {
    int link = -1, group = -1;
    std::vector<std::size_t> pairs;
  };
  std::vector<PairRun> pair_runs_;
  std::vector<std::size_t> group_pairs_;
  std::vector<std::vector<int>> group_links_;  // per group: its links with spheres
  std::vector<Eigen::Vector3d> group_centre_;   // per group, after kinematics()
  std::vector<double> group_radius_;
  struct ChainJoint {
    int q;         // the stacked index that moves it
    int slot;      // the joint's motion slot (a mimic joint's own)
    double scale;  // |rate| per unit of q (a mimic's multiplier, else 1)
    bool prismatic;
    double reach;  // the worst-case reach (robot::MotionBounds, the scale included)
  };
  std::vector<std::vector<ChainJoint>> chain_;  // per link: its supporting joints, root first
  std::vector<std::pair<int, double>> near_b_;  // pairGap's spheres of link b, with lower bounds
  std::vector<double> link_rate_, pair_rate_;  // per unit s of the current motion
  std::vector<Block> blocks_;
  std::size_t state_checks_ = 0;
};

/// SphereChecker(robot, field).valid(q).
bool sphereStateValid(const costs::RobotCollisionModel& robot, const geometry::DistanceField& field,
                      const Eigen::VectorXd& q);

/// SphereChecker(robot, field).conflict(q).
std::string sphereConflict(const costs::RobotCollisionModel& robot,
                           const geometry::DistanceField& field, const Eigen::VectorXd& q);

}  // namespace cast::planning
