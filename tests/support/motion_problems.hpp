#pragma once
// Generated motion problems for bar_lab, in the spirit of MotionBenchMaker (Chamzas et al. 2022,
// "MotionBenchMaker: A Tool to Generate and Benchmark Motion Planning Datasets"): families of
// randomized scenes built from closed box meshes, start/goal pairs drawn in each scene, and an
// independent dense mesh check of the trajectories a planner returns. Everything is
// deterministic from ProblemOptions::seed (std::mt19937 seeded per scene and per problem).
//
// Families (furniture inside x 2.5..11.5, y 0.5..6.8 of the cell; the work floor is z = 0):
//   tables    2-3 work tables (top 1.2-2.4 x 0.7-1.2 m at 0.72-0.95 m, four legs), 1-3 timber
//             parts lying on each;
//   shelves   2-3 racks (1.2-2.0 wide, 0.4-0.6 deep, 1.5-2.1 high, 3-5 boards, side panels and a
//             back), each open towards +-x or +-y;
//   portals   2-3 portal frames (two posts, a lintel; opening 1.6-3.0 wide, 1.6-2.3 high) across
//             x or y, to reach through or pass over;
//   wall      a wall across the whole cell at x 6-8 (0.1-0.2 thick, 1.2-2.2 high) between the
//             robots' work areas, with 1-2 full-height openings 1.2-2.0 wide;
//   pillars   building columns on a grid (3.0-4.5 m by 2.5-4.0 m, a quarter of the grid points
//             left empty), 0.3-0.5 m square and 4.0-4.5 m high: in the way of the arms and of the
//             Z columns, below the gantry carts;
//   clutter   12-24 crates (0.25-0.8 wide, 0.2-1.0 high) on the floor, some with a second crate
//             stacked on top.
//
// Problems: scene k % scenes of the family holds problem k. Problem k moves robot1, robot2 or
// both (k % 3), with a long gantry move (some moving bridge travels more than 4 m) when
// (k / 3) % 2 == 0. Each arm end (the start of both arms, the goal of the moving ones) is a
// reach configuration with probability 0.6 and else a random one (gantry uniform, arm around a
// hanging pose). A reach configuration puts the TCP at one of the scene's reach targets (just
// above a part, a table top, a crate or a lintel, inside a shelf compartment, in a portal's or
// the wall's opening, before a wall's or a pillar's face), found by damped least squares on the
// TCP pose from a random arm pose. Invalid draws are redrawn (see ProblemScene::valid), keeping
// each end's kind for 250 draws so that the kind that misses more often keeps its share.
//
// Thread safety: a DenseMeshCheck is immutable and may be queried from several threads at once
// (MeshBvh allows concurrent queries; each call has its own kinematics workspace).

#include "cast/geometry/exact_distance.hpp"
#include "cast/planning/pipeline.hpp"
#include "cast/planning/workspace.hpp"
#include "cast/robot/kinematics.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace cast::testing {

/// A scene obstacle: its id and its closed mesh in the world frame (m).
using NamedMesh = std::pair<std::string, geometry::TriangleMesh>;

/// An independent dense mesh check of timed trajectories, written without MeshCertifier: every
/// link collision mesh (robot::linkCollisionMesh) against every obstacle and the floor, and every
/// link of one group against every link of another group (robot1 against robot2 on bar_lab,
/// bridges included). Between consecutive samples the joints are interpolated linearly in
/// sub-steps so that no robot point moves more than `max_step_m` per check, by the bound
///     |dp| <= sum_j |dq_j| lever_j,   lever_j = 1 (prismatic) or R (revolute),
/// where R bounds the distance of any link point from any revolute joint above it (the joint
/// offsets down the tree plus the link mesh's extent, by the triangle inequality). Queries are
/// contact-only (DistanceOptions::distance_bound = 5 mm) behind a bounding-sphere broad phase.
class DenseMeshCheck {
 public:
  /// @throws geometry::MeshError for an invalid robot or obstacle mesh, std::invalid_argument
  ///   for max_step_m <= 0.
  DenseMeshCheck(std::shared_ptr<const robot::RobotModel> robot,
                 const std::vector<NamedMesh>& obstacles, double max_step_m = 0.0025);

  /// The first contact at configuration q (dof values): "robot1_link_4 / shelf_3",
  /// "robot2_nailgun / floor", "robot1_link_6 / robot2_link_5"; "" when there is none.
  std::string contactAt(const Eigen::VectorXd& q) const;

  /// The first contact along the trajectory, with its time: "t = 1.24 s: robot1_link_4 /
  /// shelf_3"; "" when there is none.
  std::string firstContact(const planning::TimedTrajectory& trajectory) const;

  /// R (m per rad) of the interpolation bound.
  double revoluteLever() const { return revolute_lever_m_; }
  /// The largest robot-point motion between checks (m).
  double maxStep() const { return max_step_m_; }

 private:
  struct Body {
    int link = -1;
    int group = -1;  // index into RobotModel::groups() of the joint that moves it last
    std::string name;
    geometry::MeshBvh mesh;                              // link frame
    Eigen::Vector3d centre_L = Eigen::Vector3d::Zero();  // bounding sphere
    double radius = 0.0;
  };
  struct Obstacle {
    std::string name;
    geometry::MeshBvh mesh;     // world frame
    Eigen::AlignedBox3d box_W;  // its bounds (the broad phase tests spheres against them)
  };

  std::string contactAt(const Eigen::VectorXd& q, robot::KinematicsWorkspace& ws) const;

  std::shared_ptr<const robot::RobotModel> robot_;
  std::vector<Body> bodies_;
  std::vector<Obstacle> obstacles_;
  Eigen::VectorXd levers_;  // lever_j per stacked joint
  double revolute_lever_m_ = 0.0;
  double max_step_m_;
};

/// A TCP pose a reach configuration aims at.
struct ReachTarget {
  Eigen::Vector3d p_WT;  ///< TCP position, world (m)
  Eigen::Vector3d z_WT;  ///< approach direction (the tool's +z), world, unit
};

/// One generated scene: its obstacles, a bar_lab workspace over them and the checks.
struct ProblemScene {
  std::string name;  ///< "<family>_<index>", e.g. "shelves_2"
  std::vector<NamedMesh> obstacles;
  std::vector<ReachTarget> targets;
  /// The field region: the obstacles' bounds grown by 0.3 m, from the floor to at most 3 m
  /// (above, the field answers with bounding boxes, exact for the pillars); cell 0.03 m.
  Eigen::AlignedBox3d region;
  std::unique_ptr<planning::Workspace> workspace;
  /// The workspace's scene of a motion of both groups: every link checked against the scene.
  planning::MotionScene whole_robot;
  std::unique_ptr<DenseMeshCheck> check;  ///< of these obstacles

  /// Whether the stacked configuration q is a valid problem end: within the limits, bridge2 at
  /// least 1.5 m beyond bridge1, sphereStateValid with every link checked against the scene,
  /// no arm self contact (MeshCertifier::armContact) and no contact for `check`.
  bool valid(const Eigen::VectorXd& q) const;
};

/// A start and a goal in one scene.
struct MotionProblem {
  std::string name;                 ///< "<scene>/<index in the family>", e.g. "shelves_2/05"
  std::size_t scene = 0;            ///< index into ProblemFamily::scenes
  std::vector<std::string> groups;  ///< the moving groups: {"robot1"}, {"robot2"} or both
  Eigen::VectorXd start;            ///< stacked (18 values), valid
  Eigen::VectorXd goal;             ///< stacked, valid; equal to start outside `groups`
  bool long_move = false;           ///< some moving bridge travels more than 4 m

  /// planMotion's goals: each group's values of `goal` as GroupGoal::toConfiguration.
  std::map<std::string, planning::GroupGoal> groupGoals(const robot::RobotModel& model) const;
  /// The stacked indices of `groups`, sorted (planOmplBaseline's subspace).
  std::vector<int> joints(const robot::RobotModel& model) const;
};

struct ProblemFamily {
  std::string name;
  std::vector<ProblemScene> scenes;
  std::vector<MotionProblem> problems;
};

struct ProblemOptions {
  unsigned seed = 1;
  int scenes = 3;     ///< per family
  int problems = 18;  ///< per family, dealt round-robin over its scenes
};

/// "tables", "shelves", "portals", "wall", "pillars", "clutter".
const std::vector<std::string>& motionFamilies();

/// The scenes and problems of `family` (problem k does not depend on how many follow it).
/// @throws std::invalid_argument for an unknown family or non-positive counts,
///   std::runtime_error when no valid problem is found in 3000 draws.
ProblemFamily generateFamily(const std::string& family, const ProblemOptions& options = {});

}  // namespace cast::testing
