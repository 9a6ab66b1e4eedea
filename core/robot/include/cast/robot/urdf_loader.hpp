#pragma once
// Loading a RobotModel from URDF (parsed by urdfdom) plus CAST's own <cast> block inside the
// <robot> element, which carries what URDF cannot say: groups, tools and acceleration limits.
//
//   <robot name="bar_lab">
//     ... links and joints ...
//     <cast>
//       <group name="robot1"> <joint name="bridge1_joint_EA_X"/> ... </group>
//       <tool name="timber_gripper" group="robot1" link="robot1_tool0">
//         <tcp xyz="0 0 0.30" rpy="0 0 0"/>
//       </tool>
//       <acceleration joint="robot1_joint_1" limit="3.0"/>
//     </cast>
//   </robot>
//
// The stacked configuration lists the actuated joints in the order they appear in the file.
// Defaults (docs/robot-model.md): a joint without an <acceleration> entry gets
// acceleration = velocity limit per second; a continuous joint gets position limits
// [-2 pi, 2 pi]. Collision and visual meshes: relative filenames resolve against the URDF's folder,
// file:// against the file system, package://NAME/... through UrdfOptions::package_dirs, else
// as a folder named NAME in one of UrdfOptions::package_search_dirs (for a file: the URDF's
// folder and the two above it, which is where compas_fab's robot library and ROS packages keep
// it: ROBOT/urdf/x.urdf with ROBOT/NAME/meshes/..., or NAME/ beside ROBOT/).

#include "cast/robot/robot_model.hpp"

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace cast::robot {

/// Every way a URDF can be rejected. The message names the element ("joint 'j2'", "link 'a'").
class UrdfError : public std::runtime_error {
 public:
  enum class Kind {
    kMissingFile,
    kMalformedXml,
    kUnknownJointType,
    kUnknownLink,   ///< a joint, group or tool refers to a link that does not exist
    kUnknownJoint,  ///< a group or acceleration entry refers to a joint that does not exist
    kDuplicateName,
    kTwoParents,
    kCycle,
    kNotATree,  ///< more than one root link
    kMissingMesh,
    kZeroAxis,
    kInvalidLimits,     ///< lower > upper, non-finite, missing or non-positive velocity, ...
    kInvalidCastBlock,  ///< a malformed <cast> group, tool or acceleration entry
    kInvalidUrdf,       ///< anything else urdfdom rejects (its message is included)
    kInvalidSrdf,       ///< an SRDF group that is not what it says (a chain that is none, a cycle)
  };

  /// `document` prefixes the message: "URDF joint 'j2': ...", "SRDF group 'arm': ...".
  UrdfError(Kind kind, std::string element, const std::string& message,
            std::string_view document = "URDF");

  Kind kind() const { return kind_; }
  /// The offending element, e.g. "joint 'robot1_joint_2'".
  const std::string& element() const { return element_; }
  /// The message without the document and element.
  const std::string& detail() const { return detail_; }

 private:
  Kind kind_;
  std::string element_;
  std::string detail_;
};

struct UrdfOptions {
  /// Folder that relative mesh filenames resolve against (for loadRobotModel from a string).
  std::filesystem::path base_dir;
  /// package://NAME/rest resolves to package_dirs[NAME]/rest.
  std::map<std::string, std::filesystem::path> package_dirs;
  /// For a NAME not in package_dirs: DIR/NAME/rest for the first of these DIRs that has a
  /// folder NAME (loadRobotModelFile fills it when empty: the URDF's folder and two above).
  std::vector<std::filesystem::path> package_search_dirs;
  /// An SRDF (MoveIt's semantic description) whose groups join the <cast> block's: a group's
  /// <joint>s, the parent joints of its <link>s, the joints of its <chain base_link tip_link>
  /// (base to tip) and its subgroups' (<group name>, defined anywhere in the file), each actuated
  /// joint once, in that order; fixed joints are left out, and a group without an actuated joint
  /// (an end effector's tool0) is not a planning group and is left out. Its end effectors,
  /// group states and collision rules are read too (docs/robot-model.md); virtual joints are
  /// not. Empty: none. loadRobotModelFile reads srdf_file into it.
  std::string srdf;
  std::filesystem::path srdf_file;
  /// When given, the only mesh files: each URI as the URDF writes it (package://..., a relative
  /// or file:// name) maps to the file that holds it, and a URI not here is a kMissingMesh error
  /// (the server's uploaded cells). Nothing else is resolved.
  std::optional<std::map<std::string, std::filesystem::path>> mesh_files;
  /// A <cast> element given apart from the URDF (the API's "cast" JSON), for a URDF without
  /// one; its errors say "cast block". Empty: none.
  std::string cast_xml;
};

/// Loads and validates a URDF file. What is loaded with a caveat is said in `warnings` (when
/// given): a visual mesh that cannot be found (left out, not drawn), a link whose visual
/// geometry stands in for missing collision geometry. @throws UrdfError.
std::shared_ptr<const RobotModel> loadRobotModelFile(const std::filesystem::path& urdf_file,
                                                     UrdfOptions options = {},
                                                     std::vector<std::string>* warnings = nullptr);

/// Loads and validates URDF text; `warnings` as loadRobotModelFile. @throws UrdfError.
std::shared_ptr<const RobotModel> loadRobotModel(const std::string& urdf_xml,
                                                 const UrdfOptions& options,
                                                 std::vector<std::string>* warnings = nullptr);

}  // namespace cast::robot
