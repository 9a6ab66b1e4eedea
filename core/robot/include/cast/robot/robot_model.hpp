#pragma once
// The immutable description of a robot cell: kinematic tree, joints with limits, links with
// collision meshes, named groups of joints and tools. Built once by loadRobotModel()
// (urdf_loader.hpp) and shared read-only between threads as std::shared_ptr<const RobotModel>;
// all per-evaluation memory lives in a KinematicsWorkspace (kinematics.hpp), as in Pinocchio's
// Model/Data split.
//
// Units: metres, radians, seconds. Frames: every link L has a frame; X_PL is the pose of L in its
// parent link P at q = 0 composed with the joint motion (URDF convention: the joint frame is the
// child link frame).

#include <Eigen/Geometry>

#include <cstddef>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace cast::robot {

enum class JointType { kRevolute, kContinuous, kPrismatic, kFixed };

/// "revolute", "continuous", "prismatic", "fixed" (the URDF spelling).
std::string_view jointTypeName(JointType type);

/// Position, velocity and acceleration limits of one actuated joint (rad or m, per s, per s^2).
struct JointLimits {
  double lower = 0.0;
  double upper = 0.0;
  double velocity = 0.0;
  double acceleration = 0.0;
};

/// A joint connects a parent link to a child link. Fixed joints carry no configuration value.
struct Joint {
  std::string name;
  JointType type = JointType::kFixed;
  int parent_link = -1;    ///< index into RobotModel::links()
  int child_link = -1;     ///< index into RobotModel::links()
  Eigen::Isometry3d X_PJ;  ///< joint (= child link) frame in the parent link frame at q = 0
  Eigen::Vector3d axis_J;  ///< unit axis in the joint frame; zero for fixed joints
  JointLimits limits;      ///< meaningful for actuated joints only
  int q_index = -1;        ///< position in the stacked configuration; -1 when fixed or a mimic
  /// A mimic joint (URDF <mimic>) follows another: value = multiplier * leader + offset. It has
  /// no stacked index of its own; its leader (an actuated joint) moves it.
  int mimic_of = -1;  ///< index into RobotModel::joints() of the leader; -1: not a mimic
  double mimic_multiplier = 1.0;
  double mimic_offset = 0.0;
  // Derived by the RobotModel constructor for the kinematics' fast paths (inputs ignored):
  bool origin_is_translation = false;  ///< X_PJ has an identity rotation
  int axis_index = -1;                 ///< 0, 1, 2 when axis_J is +x, +y, +z; else -1
  /// Its slot in a KinematicsWorkspace: q_index for an actuated joint, dof() + m for the m-th
  /// mimic joint, -1 for a fixed one.
  int motion_slot = -1;

  /// Has a stacked index of its own (moves and is no mimic).
  bool actuated() const { return type != JointType::kFixed && mimic_of < 0; }
  bool moves() const { return type != JointType::kFixed; }
};

/// A collision mesh of a link: a file on disk (already resolved and checked to exist), scaled
/// by `scale` and placed at X_LG in the link frame.
/// One piece of a link's collision geometry: a mesh file, or a URDF primitive meshed as its shape
/// (a box exactly; a cylinder and a sphere as meshes that contain them; linkCollisionMesh).
struct CollisionMesh {
  enum class Shape { kMesh, kBox, kCylinder, kSphere };
  Shape shape = Shape::kMesh;
  std::filesystem::path file;  ///< kMesh
  /// kBox: its sizes along x, y, z; kCylinder: radius, length (along z), 0; kSphere: radius, 0, 0.
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  Eigen::Isometry3d X_LG = Eigen::Isometry3d::Identity();
};

struct Link {
  std::string name;
  int parent_joint = -1;  ///< index into RobotModel::joints(); -1 for the root link
  std::vector<CollisionMesh> collision_meshes;
  /// The <visual> geometry, for drawing only (the same kinds of shapes).
  std::vector<CollisionMesh> visual_meshes;
  int sphere_budget = 0;  ///< from <cast><spheres link budget>; 0: the fitter's default
  /// From <cast><spheres only_meets="a b">: the only links this one can ever touch (e.g. the two
  /// bridges on one rail); empty: it can meet anything.
  std::vector<int> only_meets;
  /// False for a link whose collisions the SRDF disables by default (<disable_default_collisions>,
  /// the panda's *_sc self-collision capsules): as MoveIt's allowed-collision matrix has it, the
  /// default covers the world too, so the link is kept clear of the other links it is enabled
  /// with only, never of the scene.
  bool meets_scene = true;

  /// Whether the scene (obstacles, the floor, carried objects) is kept clear of this link: not
  /// for a link that meets only some links (only_meets) or none of the world (meets_scene).
  bool meetsScene() const { return only_meets.empty() && meets_scene; }
};

/// A named slice of the stacked configuration (e.g. one arm with its gantry).
struct Group {
  std::string name;
  std::vector<int> q_indices;  ///< stacked indices, in the order the group lists its joints
};

/// A tool: the tool centre point (TCP) frame X_LT on a link, owned by a group.
struct Tool {
  std::string name;
  std::string group;
  int link = -1;
  Eigen::Isometry3d X_LT = Eigen::Isometry3d::Identity();
};

/// A cable housing carried by one arm (ROBOT.md, "Cable housings"): pinned at two points of the
/// arm's links, its rested shape predicted in the frame of `frame_link` from the joints `inputs`.
struct Cable {
  /// How the planner knows the housing's shape: a learned curve predicted from the inputs
  /// (cable/cable_model.hpp), or a conservative envelope fixed to the frame link, the union of
  /// its rest shapes over the inputs (a loop that a wrist joint winds; cable/cable_envelope.hpp).
  enum class Model { kCurve, kEnvelope };
  std::string name;
  std::string group;  ///< the arm that carries it
  Model model = Model::kCurve;
  int link_a = -1;  ///< first attachment: a link and a point in its frame
  Eigen::Vector3d p_a = Eigen::Vector3d::Zero();
  int link_b = -1;  ///< second attachment
  Eigen::Vector3d p_b = Eigen::Vector3d::Zero();
  int frame_link = -1;      ///< the prediction frame
  std::vector<int> inputs;  ///< stacked indices of the prediction's inputs, in order
  double rest_length_m = 0.0;
  double radius_m = 0.0;
  double mass_per_m_kg = 0.0;
  double bending_stiffness_Nm2 = 0.0;  ///< EI; 0 is a chain with no bending resistance
};

/// A link pair the planner need not check (SRDF <disable_collisions link1 link2 reason>, and
/// the pairs of a <disable_default_collisions> link not re-enabled by <enable_collisions>).
struct DisabledCollision {
  int a = -1;  ///< link indices, a < b
  int b = -1;
  std::string reason;  ///< the SRDF's ("Adjacent", "Never", "Default", ...); "Default" for the
                       ///< pairs of a disable_default_collisions link
};

/// A named configuration of a group (SRDF <group_state>): values of some of its joints.
struct NamedState {
  std::string name;
  std::string group;
  std::vector<std::pair<int, double>> values;  ///< stacked index, value
};

/// What an SRDF adds to the kinematic tree beyond groups and end effectors (which become Groups
/// and Tools).
struct Semantics {
  std::vector<DisabledCollision> disabled_collisions;
  std::vector<NamedState> named_states;
};

/// The immutable robot model. Links are stored parents-before-children (link 0 is the root), so
/// one forward pass over links() evaluates the whole tree.
class RobotModel {
 public:
  RobotModel(std::string name, std::vector<Link> links, std::vector<Joint> joints,
             std::vector<Group> groups, std::vector<Tool> tools, std::vector<Cable> cables = {},
             Semantics semantics = {});

  const std::string& name() const { return name_; }
  /// Number of actuated joints = size of the stacked configuration.
  int dof() const { return static_cast<int>(actuated_.size()); }

  std::span<const Link> links() const { return links_; }
  std::span<const Joint> joints() const { return joints_; }
  std::span<const Group> groups() const { return groups_; }
  std::span<const Tool> tools() const { return tools_; }
  std::span<const Cable> cables() const { return cables_; }
  std::span<const DisabledCollision> disabledCollisions() const {
    return semantics_.disabled_collisions;
  }
  std::span<const NamedState> namedStates() const { return semantics_.named_states; }
  /// The named state `name` of `group`, or nullptr.
  const NamedState* findNamedState(std::string_view group, std::string_view name) const;

  /// The actuated joint at stacked index i (0 <= i < dof()).
  const Joint& actuatedJoint(int q_index) const { return joints_[actuated_[q_index]]; }

  /// Stacked indices of the actuated joints between the root and `link` (inclusive), root first,
  /// a mimic joint's counting as its leader's. These are the only non-zero columns of any
  /// Jacobian of a point on that link.
  std::span<const int> supportingJoints(int link) const { return support_[link]; }

  /// How each supporting joint of a link moves it: the stacked index (as supportingJoints), the
  /// workspace slot of the joint that moves the link (the mimic's own for a mimic joint) and the
  /// rate of that motion per unit of the stacked value (the mimic's multiplier, else 1).
  struct Motion {
    int q = -1;
    int slot = -1;
    double scale = 1.0;
  };
  std::span<const Motion> supportingMotions(int link) const { return motions_[link]; }
  /// Joints that move (actuated and mimic): the size of a KinematicsWorkspace's slot arrays.
  int motionSlots() const { return motion_slots_; }

  std::optional<int> findLink(std::string_view name) const;
  std::optional<int> findJoint(std::string_view name) const;
  const Group* findGroup(std::string_view name) const;
  /// The first tool of `group`, or nullptr.
  const Tool* findToolOfGroup(std::string_view group) const;

  Eigen::VectorXd lowerLimits() const;
  Eigen::VectorXd upperLimits() const;
  /// True when every value is finite and within [lower, upper] of its joint.
  bool withinLimits(const Eigen::Ref<const Eigen::VectorXd>& q) const;

 private:
  std::string name_;
  std::vector<Link> links_;
  std::vector<Joint> joints_;
  std::vector<Group> groups_;
  std::vector<Tool> tools_;
  std::vector<Cable> cables_;
  Semantics semantics_;
  std::vector<int> actuated_;                 // joint index of each stacked coordinate
  std::vector<std::vector<int>> support_;     // per link: supporting stacked indices
  std::vector<std::vector<Motion>> motions_;  // per link: as support_, with slots and scales
  int motion_slots_ = 0;
};

}  // namespace cast::robot
