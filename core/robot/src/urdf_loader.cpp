#include "cast/robot/urdf_loader.hpp"

#include <console_bridge/console.h>
#include <tinyxml.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <numbers>
#include <set>
#include <sstream>
#include <unordered_map>
#include <utility>

namespace cast::robot {
namespace {

using Kind = UrdfError::Kind;

std::string quoted(std::string_view what, std::string_view name) {
  return std::string(what) + " '" + std::string(name) + "'";
}

const char* attributeOrEmpty(const TiXmlElement* element, const char* name) {
  const char* value = element->Attribute(name);
  return value != nullptr ? value : "";
}

// The structural facts of the document that urdfdom either does not keep (document order) or
// reports poorly (two parents, cycles): checked first so every error names its element.
struct DocumentTree {
  std::vector<std::string> link_names;  // document order
  std::unordered_map<std::string, int> link_index;
  std::vector<std::string> joint_names;           // document order
  std::vector<int> parent_of_link;                // link -> parent link or -1
  std::vector<int> joint_to_link;                 // link -> joint index or -1
  std::vector<std::vector<int>> children_joints;  // link -> joints, document order
  std::vector<int> joint_child;                   // joint -> child link
  int root = -1;
};

DocumentTree checkTree(const TiXmlElement* robot) {
  DocumentTree tree;
  for (const TiXmlElement* e = robot->FirstChildElement("link"); e != nullptr;
       e = e->NextSiblingElement("link")) {
    const std::string name = attributeOrEmpty(e, "name");
    if (name.empty()) throw UrdfError(Kind::kInvalidUrdf, "link", "missing name attribute");
    if (!tree.link_index.emplace(name, static_cast<int>(tree.link_names.size())).second) {
      throw UrdfError(Kind::kDuplicateName, quoted("link", name), "defined twice");
    }
    tree.link_names.push_back(name);
  }
  if (tree.link_names.empty()) throw UrdfError(Kind::kInvalidUrdf, "robot", "has no links");

  const std::size_t n = tree.link_names.size();
  tree.parent_of_link.assign(n, -1);
  tree.joint_to_link.assign(n, -1);
  tree.children_joints.resize(n);
  std::unordered_map<std::string, int> joint_index;
  for (const TiXmlElement* e = robot->FirstChildElement("joint"); e != nullptr;
       e = e->NextSiblingElement("joint")) {
    const std::string name = attributeOrEmpty(e, "name");
    if (name.empty()) throw UrdfError(Kind::kInvalidUrdf, "joint", "missing name attribute");
    const std::string element = quoted("joint", name);
    const int j = static_cast<int>(tree.joint_names.size());
    if (!joint_index.emplace(name, j).second) {
      throw UrdfError(Kind::kDuplicateName, element, "defined twice");
    }
    const std::string type = attributeOrEmpty(e, "type");
    if (type == "floating" || type == "planar") {
      throw UrdfError(Kind::kUnknownJointType, element,
                      "unsupported joint type '" + type +
                          "' (CAST plans revolute, continuous, prismatic and fixed joints)");
    }
    if (type != "revolute" && type != "continuous" && type != "prismatic" && type != "fixed") {
      throw UrdfError(
          Kind::kUnknownJointType, element,
          "unknown joint type '" + type + "' (expected revolute, continuous, prismatic or fixed)");
    }
    auto link_of = [&](const char* tag) {
      const TiXmlElement* ref = e->FirstChildElement(tag);
      const std::string link = ref != nullptr ? attributeOrEmpty(ref, "link") : "";
      if (link.empty()) {
        throw UrdfError(Kind::kInvalidUrdf, element,
                        std::string("missing <") + tag + " link=\"...\"/>");
      }
      auto it = tree.link_index.find(link);
      if (it == tree.link_index.end()) {
        throw UrdfError(Kind::kUnknownLink, element,
                        std::string(tag) + " link '" + link + "' is not defined");
      }
      return it->second;
    };
    const int parent = link_of("parent");
    const int child = link_of("child");
    if (parent == child) {
      throw UrdfError(Kind::kCycle, element,
                      "connects link '" + tree.link_names[child] + "' to itself");
    }
    if (tree.joint_to_link[child] != -1) {
      throw UrdfError(Kind::kTwoParents, quoted("link", tree.link_names[child]),
                      "has two parents: joints '" + tree.joint_names[tree.joint_to_link[child]] +
                          "' and '" + name + "'");
    }
    tree.joint_to_link[child] = j;
    tree.parent_of_link[child] = parent;
    tree.children_joints[parent].push_back(j);
    tree.joint_child.push_back(child);
    tree.joint_names.push_back(name);
  }

  // With at most one parent per link, a cycle is found by walking up from any link.
  for (std::size_t start = 0; start < n; ++start) {
    std::vector<bool> seen(n, false);
    int l = static_cast<int>(start);
    std::vector<int> path;
    while (l != -1 && !seen[l]) {
      seen[l] = true;
      path.push_back(l);
      l = tree.parent_of_link[l];
    }
    if (l != -1) {
      std::string loop = tree.link_names[l];
      for (int m = tree.parent_of_link[l]; m != l; m = tree.parent_of_link[m]) {
        loop = tree.link_names[m] + " -> " + loop;
      }
      loop = tree.link_names[l] + " -> " + loop;
      throw UrdfError(Kind::kCycle, quoted("link", tree.link_names[l]),
                      "is part of a kinematic cycle (" + loop + ")");
    }
  }
  for (std::size_t l = 0; l < n; ++l) {
    if (tree.parent_of_link[l] != -1) continue;
    if (tree.root != -1) {
      throw UrdfError(Kind::kNotATree, quoted("link", tree.link_names[l]),
                      "is a second root (the first is '" + tree.link_names[tree.root] +
                          "'): every link but one needs a parent joint");
    }
    tree.root = static_cast<int>(l);
  }
  return tree;
}

// urdfdom reports through console_bridge; capture its errors for our message and keep the
// process's stderr quiet. console_bridge's handler is global, hence the lock.
class CapturingHandler final : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) {
      if (!messages.empty()) messages += "; ";
      messages += text;
    }
  }
  std::string messages;
};

urdf::ModelInterfaceSharedPtr parseWithUrdfdom(const std::string& xml, std::string& errors) {
  static std::mutex mutex;
  std::lock_guard lock(mutex);
  CapturingHandler handler;
  console_bridge::useOutputHandler(&handler);
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    handler.messages += e.what();
  }
  console_bridge::restorePreviousOutputHandler();
  errors = handler.messages;
  return model;
}

Eigen::Isometry3d toIsometry(const urdf::Pose& pose) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() =
      Eigen::Quaterniond(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z)
          .normalized()
          .toRotationMatrix();
  X.translation() = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  return X;
}

Eigen::Vector3d parseVector3(const std::string& text, const std::string& element,
                             const std::string& attribute) {
  Eigen::Vector3d v;
  const char* p = text.data();
  const char* end = text.data() + text.size();
  auto skip_space = [&] {
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r')) ++p;
  };
  for (int i = 0; i < 3; ++i) {
    skip_space();
    double value = 0.0;
    auto [next, ec] = std::from_chars(p, end, value);
    if (ec != std::errc() || !std::isfinite(value)) {
      throw UrdfError(Kind::kInvalidCastBlock, element,
                      attribute + "=\"" + text + "\" must be three finite numbers");
    }
    v[i] = value;
    p = next;
  }
  skip_space();
  if (p != end) {
    throw UrdfError(Kind::kInvalidCastBlock, element,
                    attribute + "=\"" + text + "\" must be three finite numbers");
  }
  return v;
}

// URDF rpy: fixed-axis roll about x, then pitch about y, then yaw about z.
Eigen::Matrix3d rotationFromRpy(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

std::filesystem::path resolveMesh(const std::string& filename, const UrdfOptions& options,
                                  const std::string& element) {
  constexpr std::string_view kPackage = "package://";
  constexpr std::string_view kFile = "file://";
  if (options.mesh_files) {
    const auto it = options.mesh_files->find(filename);
    if (it == options.mesh_files->end()) {
      throw UrdfError(Kind::kMissingMesh, element,
                      "mesh '" + filename + "' is not among the meshes given");
    }
    return it->second;
  }
  std::filesystem::path path;
  if (filename.starts_with(kPackage)) {
    const std::string rest = filename.substr(kPackage.size());
    const std::size_t slash = rest.find('/');
    const std::string package = rest.substr(0, slash);
    if (slash == std::string::npos || package.empty()) {
      throw UrdfError(Kind::kMissingMesh, element,
                      "mesh '" + filename + "': expected package://NAME/PATH");
    }
    std::filesystem::path root;
    if (auto it = options.package_dirs.find(package); it != options.package_dirs.end()) {
      root = it->second;
    } else {
      std::string looked;
      for (const std::filesystem::path& dir : options.package_search_dirs) {
        std::error_code ec;
        if (std::filesystem::is_directory(dir / package, ec)) {
          root = dir / package;
          break;
        }
        looked += (looked.empty() ? "" : ", ") + (dir / package).string();
      }
      if (root.empty()) {
        throw UrdfError(Kind::kMissingMesh, element,
                        "mesh '" + filename + "': package '" + package + "' is not known (" +
                            (looked.empty() ? std::string("no package folders given")
                                            : "looked for " + looked) +
                            "; give its folder as --package-dir " + package + "=DIR)");
      }
    }
    path = root / rest.substr(slash + 1);
  } else if (filename.starts_with(kFile)) {
    path = filename.substr(kFile.size());
  } else {
    path = std::filesystem::path(filename).is_absolute() ? std::filesystem::path(filename)
                                                         : options.base_dir / filename;
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw UrdfError(Kind::kMissingMesh, element,
                    "mesh file '" + filename + "' not found (looked for " + path.string() + ")");
  }
  return path;
}

// Joint::mimic_of of a mimic joint whose leader is not resolved yet.
constexpr int kMimicPending = std::numeric_limits<int>::max();

Joint convertJoint(const urdf::Joint& source, int parent, int child) {
  const std::string element = quoted("joint", source.name);
  Joint joint;
  joint.name = source.name;
  joint.parent_link = parent;
  joint.child_link = child;
  joint.X_PJ = toIsometry(source.parent_to_joint_origin_transform);
  joint.axis_J = Eigen::Vector3d::Zero();
  if (!joint.X_PJ.matrix().allFinite()) {
    throw UrdfError(Kind::kInvalidUrdf, element, "origin must be finite");
  }
  if (source.mimic && source.type != urdf::Joint::FIXED) {
    // Resolved to its leader's index once every joint is read (resolveMimics).
    joint.mimic_of = kMimicPending;
    joint.mimic_multiplier = source.mimic->multiplier;
    joint.mimic_offset = source.mimic->offset;
    if (!std::isfinite(joint.mimic_multiplier) || !std::isfinite(joint.mimic_offset)) {
      throw UrdfError(Kind::kInvalidUrdf, element, "mimic multiplier and offset must be finite");
    }
  }
  switch (source.type) {
    case urdf::Joint::REVOLUTE: joint.type = JointType::kRevolute; break;
    case urdf::Joint::CONTINUOUS: joint.type = JointType::kContinuous; break;
    case urdf::Joint::PRISMATIC: joint.type = JointType::kPrismatic; break;
    case urdf::Joint::FIXED: joint.type = JointType::kFixed; return joint;
    default: throw UrdfError(Kind::kUnknownJointType, element, "unsupported joint type");
  }

  const Eigen::Vector3d axis(source.axis.x, source.axis.y, source.axis.z);
  if (!axis.allFinite() || axis.norm() < 1e-9) {
    throw UrdfError(Kind::kZeroAxis, element, "axis must be a non-zero finite vector");
  }
  joint.axis_J = axis.normalized();

  if (!source.limits) {
    throw UrdfError(Kind::kInvalidLimits, element,
                    "needs <limit velocity=\"...\"/> (the planner times motions with it)");
  }
  const urdf::JointLimits& limits = *source.limits;
  if (joint.type == JointType::kContinuous) {
    joint.limits.lower = -2.0 * std::numbers::pi;
    joint.limits.upper = 2.0 * std::numbers::pi;
  } else {
    joint.limits.lower = limits.lower;
    joint.limits.upper = limits.upper;
    if (!std::isfinite(limits.lower) || !std::isfinite(limits.upper)) {
      throw UrdfError(Kind::kInvalidLimits, element, "limits must be finite");
    }
    if (limits.lower > limits.upper) {
      std::ostringstream message;
      message << "limit lower " << limits.lower << " > upper " << limits.upper;
      throw UrdfError(Kind::kInvalidLimits, element, message.str());
    }
  }
  if (!std::isfinite(limits.velocity) || limits.velocity <= 0.0) {
    throw UrdfError(
        Kind::kInvalidLimits, element,
        "velocity limit must be positive and finite, got " + std::to_string(limits.velocity));
  }
  joint.limits.velocity = limits.velocity;
  joint.limits.acceleration = limits.velocity;  // default: full speed within one second
  return joint;
}

struct Parts {
  std::vector<Link> links;
  std::vector<Joint> joints;
  std::vector<Group> groups;
  std::vector<Tool> tools;
  std::vector<Cable> cables;
  std::vector<int> accelerations_given;  // stacked indices with an <acceleration> entry
  Semantics semantics;
  bool srdf_groups = false;  // the SRDF's groups are in `groups` (read before the <cast> block)

  int actuatedJoint(const std::string& name, const std::string& element) const {
    for (const Joint& joint : joints) {
      if (joint.name != name) continue;
      if (!joint.actuated()) {
        throw UrdfError(Kind::kInvalidCastBlock, element,
                        "joint '" + name + "' is fixed; only actuated joints belong here");
      }
      return joint.q_index;
    }
    throw UrdfError(Kind::kUnknownJoint, element, "joint '" + name + "' is not defined");
  }

  int link(const std::string& name, const std::string& element) const {
    for (std::size_t l = 0; l < links.size(); ++l) {
      if (links[l].name == name) return static_cast<int>(l);
    }
    throw UrdfError(Kind::kUnknownLink, element, "link '" + name + "' is not defined");
  }

  Joint& jointAt(int q_index) {
    for (Joint& joint : joints) {
      if (joint.q_index == q_index) return joint;
    }
    throw std::logic_error("no joint with that stacked index");
  }
};

std::string requiredAttribute(const TiXmlElement* e, const char* name, const std::string& element) {
  const std::string value = attributeOrEmpty(e, name);
  if (value.empty()) {
    throw UrdfError(Kind::kInvalidCastBlock, element,
                    std::string("missing attribute '") + name + "'");
  }
  return value;
}

void readGroup(const TiXmlElement* e, Parts& parts) {
  const std::string name = requiredAttribute(e, "name", "<cast><group>");
  const std::string element = quoted("group", name);
  for (const Group& group : parts.groups) {
    if (group.name == name) {
      throw UrdfError(Kind::kDuplicateName, element,
                      parts.srdf_groups ? "defined twice (or in the SRDF too)" : "defined twice");
    }
  }
  Group group{name, {}};
  for (const TiXmlElement* j = e->FirstChildElement(); j != nullptr; j = j->NextSiblingElement()) {
    if (j->ValueStr() != "joint") {
      throw UrdfError(Kind::kInvalidCastBlock, element,
                      "unexpected <" + j->ValueStr() + "> (a group lists <joint name=\"...\"/>)");
    }
    const int q = parts.actuatedJoint(requiredAttribute(j, "name", element), element);
    for (int existing : group.q_indices) {
      if (existing == q) {
        throw UrdfError(Kind::kInvalidCastBlock, element,
                        "lists joint '" + parts.jointAt(q).name + "' twice");
      }
    }
    group.q_indices.push_back(q);
  }
  if (group.q_indices.empty()) throw UrdfError(Kind::kInvalidCastBlock, element, "is empty");
  parts.groups.push_back(std::move(group));
}

void readTool(const TiXmlElement* e, Parts& parts) {
  const std::string name = requiredAttribute(e, "name", "<cast><tool>");
  const std::string element = quoted("tool", name);
  for (const Tool& existing : parts.tools) {
    if (existing.name == name) throw UrdfError(Kind::kDuplicateName, element, "defined twice");
  }
  Tool tool;
  tool.name = name;
  tool.group = requiredAttribute(e, "group", element);
  const bool known_group = std::any_of(parts.groups.begin(), parts.groups.end(),
                                       [&](const Group& g) { return g.name == tool.group; });
  if (!known_group) {
    throw UrdfError(
        Kind::kInvalidCastBlock, element,
        "group '" + tool.group + "' is not defined (define groups before tools, or in the SRDF)");
  }
  tool.link = parts.link(requiredAttribute(e, "link", element), element);
  if (const TiXmlElement* tcp = e->FirstChildElement("tcp")) {
    const std::string xyz = attributeOrEmpty(tcp, "xyz");
    const std::string rpy = attributeOrEmpty(tcp, "rpy");
    tool.X_LT.translation() =
        xyz.empty() ? Eigen::Vector3d::Zero() : parseVector3(xyz, element, "tcp xyz");
    tool.X_LT.linear() = rotationFromRpy(rpy.empty() ? Eigen::Vector3d::Zero()
                                                     : parseVector3(rpy, element, "tcp rpy"));
  }
  parts.tools.push_back(std::move(tool));
}

void readAcceleration(const TiXmlElement* e, Parts& parts) {
  const std::string joint_name = requiredAttribute(e, "joint", "<cast><acceleration>");
  const std::string element = "acceleration of joint '" + joint_name + "'";
  const int q_index = parts.actuatedJoint(joint_name, element);
  if (std::find(parts.accelerations_given.begin(), parts.accelerations_given.end(), q_index) !=
      parts.accelerations_given.end()) {
    throw UrdfError(Kind::kDuplicateName, element, "given twice");
  }
  parts.accelerations_given.push_back(q_index);
  Joint& joint = parts.jointAt(q_index);
  const std::string text = requiredAttribute(e, "limit", element);
  double limit = 0.0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), limit);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(limit) ||
      limit <= 0.0) {
    throw UrdfError(Kind::kInvalidLimits, element,
                    "limit=\"" + text + "\" must be a positive finite number");
  }
  joint.limits.acceleration = limit;
}

// A number attribute of a <cable>: finite, and positive (or, with allow_zero, not negative).
double cableNumber(const TiXmlElement* e, const char* name, const std::string& element,
                   bool allow_zero = false) {
  const std::string text = requiredAttribute(e, name, element);
  double value = 0.0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(value) ||
      value < 0.0 || (value == 0.0 && !allow_zero)) {
    throw UrdfError(Kind::kInvalidCastBlock, element,
                    std::string(name) + "=\"" + text + "\" must be a " +
                        (allow_zero ? "non-negative" : "positive") + " finite number");
  }
  return value;
}

// <cable name group model? frame rest_length radius mass_per_m bending_stiffness>: two
// <attach link xyz> and the <input joint> list, all on the cable's group (docs/robot-model.md).
void readCable(const TiXmlElement* e, Parts& parts) {
  Cable cable;
  cable.name = requiredAttribute(e, "name", "<cast><cable>");
  const std::string element = quoted("cable", cable.name);
  for (const Cable& existing : parts.cables) {
    if (existing.name == cable.name)
      throw UrdfError(Kind::kDuplicateName, element, "defined twice");
  }
  cable.group = requiredAttribute(e, "group", element);
  const auto group = std::find_if(parts.groups.begin(), parts.groups.end(),
                                  [&](const Group& g) { return g.name == cable.group; });
  if (group == parts.groups.end()) {
    throw UrdfError(
        Kind::kInvalidCastBlock, element,
        "group '" + cable.group + "' is not defined (define groups before cables, or in the SRDF)");
  }
  if (const char* model = e->Attribute("model")) {
    const std::string value = model;
    if (value == "curve") {
      cable.model = Cable::Model::kCurve;
    } else if (value == "envelope") {
      cable.model = Cable::Model::kEnvelope;
    } else {
      throw UrdfError(Kind::kInvalidCastBlock, element,
                      "model=\"" + value + "\" must be \"curve\" or \"envelope\"");
    }
  }
  cable.frame_link = parts.link(requiredAttribute(e, "frame", element), element);
  cable.rest_length_m = cableNumber(e, "rest_length", element);
  cable.radius_m = cableNumber(e, "radius", element);
  cable.mass_per_m_kg = cableNumber(e, "mass_per_m", element);
  cable.bending_stiffness_Nm2 = cableNumber(e, "bending_stiffness", element, true);
  int attachments = 0;
  for (const TiXmlElement* c = e->FirstChildElement(); c != nullptr; c = c->NextSiblingElement()) {
    if (c->ValueStr() == "attach") {
      if (attachments == 2) throw UrdfError(Kind::kInvalidCastBlock, element, "has three <attach>");
      const int link = parts.link(requiredAttribute(c, "link", element), element);
      const Eigen::Vector3d p =
          parseVector3(requiredAttribute(c, "xyz", element), element, "attach xyz");
      (attachments == 0 ? cable.link_a : cable.link_b) = link;
      (attachments == 0 ? cable.p_a : cable.p_b) = p;
      ++attachments;
    } else if (c->ValueStr() == "input") {
      const int q = parts.actuatedJoint(requiredAttribute(c, "joint", element), element);
      if (std::find(group->q_indices.begin(), group->q_indices.end(), q) ==
          group->q_indices.end()) {
        throw UrdfError(
            Kind::kInvalidCastBlock, element,
            "input joint '" + parts.jointAt(q).name + "' is not in group '" + cable.group + "'");
      }
      if (std::find(cable.inputs.begin(), cable.inputs.end(), q) != cable.inputs.end()) {
        throw UrdfError(Kind::kInvalidCastBlock, element,
                        "lists input joint '" + parts.jointAt(q).name + "' twice");
      }
      cable.inputs.push_back(q);
    } else {
      throw UrdfError(Kind::kInvalidCastBlock, element,
                      "unexpected <" + c->ValueStr() + "> (a cable has <attach> and <input>)");
    }
  }
  if (attachments != 2) {
    throw UrdfError(Kind::kInvalidCastBlock, element, "needs two <attach link xyz>");
  }
  if (cable.inputs.empty()) {
    throw UrdfError(Kind::kInvalidCastBlock, element, "needs at least one <input joint>");
  }
  parts.cables.push_back(std::move(cable));
}

void readSphereBudget(const TiXmlElement* e, Parts& parts) {
  const std::string link_name = requiredAttribute(e, "link", "<cast><spheres>");
  const std::string element = "spheres of link '" + link_name + "'";
  const int link_index = parts.link(link_name, element);
  Link& link = parts.links[static_cast<std::size_t>(link_index)];
  if (link.sphere_budget != 0) throw UrdfError(Kind::kDuplicateName, element, "given twice");
  const std::string text = requiredAttribute(e, "budget", element);
  int budget = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), budget);
  if (ec != std::errc() || end != text.data() + text.size() || budget < 1) {
    throw UrdfError(Kind::kInvalidCastBlock, element,
                    "budget=\"" + text + "\" must be a positive integer");
  }
  link.sphere_budget = budget;
  std::istringstream meets(attributeOrEmpty(e, "only_meets"));
  for (std::string other; meets >> other;) {
    const int other_index = parts.link(other, element);
    if (other_index == link_index) {
      throw UrdfError(Kind::kInvalidCastBlock, element, "only_meets lists the link itself");
    }
    link.only_meets.push_back(other_index);
  }
}

UrdfError srdfError(Kind kind, const std::string& element, const std::string& message) {
  return UrdfError(kind, element, message, "SRDF");
}

// The index of link `name`, which an SRDF element refers to.
int srdfLink(const Parts& parts, const std::string& name, const std::string& element) {
  for (std::size_t l = 0; l < parts.links.size(); ++l) {
    if (parts.links[l].name == name) return static_cast<int>(l);
  }
  throw srdfError(Kind::kUnknownLink, element, "link '" + name + "' is not in the URDF");
}

// The SRDF's planning groups (UrdfOptions::srdf), appended to parts.groups.
class SrdfGroups {
 public:
  SrdfGroups(const TiXmlElement* robot, Parts& parts) : parts_(parts) {
    for (const TiXmlElement* e = robot->FirstChildElement("group"); e != nullptr;
         e = e->NextSiblingElement("group")) {
      const char* name = e->Attribute("name");
      if (name == nullptr || *name == '\0') {
        throw srdfError(Kind::kInvalidSrdf, "<group>", "needs a name");
      }
      if (!defined_.emplace(name, e).second) {
        throw srdfError(Kind::kDuplicateName, quoted("group", name), "defined twice");
      }
      order_.push_back(name);
    }
  }

  void append() {
    for (const std::string& name : order_) {
      std::vector<int> q;
      std::vector<std::string> stack;
      collect(name, stack, q);
      if (q.empty()) continue;  // no actuated joint: not a planning group
      parts_.groups.push_back({name, std::move(q)});
    }
  }

 private:
  void add(int joint, std::vector<int>& q) const {
    const Joint& j = parts_.joints[static_cast<std::size_t>(joint)];
    if (j.actuated() && std::find(q.begin(), q.end(), j.q_index) == q.end()) {
      q.push_back(j.q_index);
    }
  }

  void collect(const std::string& name, std::vector<std::string>& stack, std::vector<int>& q) {
    const std::string element = quoted("group", name);
    if (std::find(stack.begin(), stack.end(), name) != stack.end()) {
      throw srdfError(Kind::kInvalidSrdf, element, "contains itself through its subgroups");
    }
    stack.push_back(name);
    const TiXmlElement* group = defined_.at(name);
    for (const TiXmlElement* e = group->FirstChildElement(); e != nullptr;
         e = e->NextSiblingElement()) {
      const std::string& tag = e->ValueStr();
      const std::string value = attributeOrEmpty(e, tag == "chain" ? "tip_link" : "name");
      if (tag == "joint") {
        bool found = false;
        for (std::size_t j = 0; j < parts_.joints.size(); ++j) {
          if (parts_.joints[j].name != value) continue;
          add(static_cast<int>(j), q);
          found = true;
        }
        if (!found) {
          throw srdfError(Kind::kUnknownJoint, element, "joint '" + value + "' is not in the URDF");
        }
      } else if (tag == "link") {
        const int parent =
            parts_.links[static_cast<std::size_t>(srdfLink(parts_, value, element))].parent_joint;
        if (parent >= 0) add(parent, q);
      } else if (tag == "chain") {
        const std::string base = attributeOrEmpty(e, "base_link");
        const int base_link = srdfLink(parts_, base, element);
        std::vector<int> joints;  // tip to base
        int at = srdfLink(parts_, value, element);
        while (at != base_link) {
          const int parent = parts_.links[static_cast<std::size_t>(at)].parent_joint;
          if (parent < 0) {
            throw srdfError(
                Kind::kInvalidSrdf, element,
                "is not a chain: link '" + value + "' does not descend from '" + base + "'");
          }
          joints.push_back(parent);
          at = parts_.joints[static_cast<std::size_t>(parent)].parent_link;
        }
        for (auto it = joints.rbegin(); it != joints.rend(); ++it) add(*it, q);
      } else if (tag == "group") {
        if (defined_.count(value) == 0) {
          throw srdfError(Kind::kInvalidSrdf, element, "subgroup '" + value + "' is not defined");
        }
        collect(value, stack, q);
      } else {
        throw srdfError(Kind::kInvalidSrdf, element,
                        "unexpected <" + tag + "> (a group holds joint, link, chain and group)");
      }
    }
    stack.pop_back();
  }

  Parts& parts_;
  std::map<std::string, const TiXmlElement*> defined_;
  std::vector<std::string> order_;
};

// `xml` parsed into `document`, and its root <robot>; `name` ("URDF", "SRDF") prefixes the errors.
const TiXmlElement* robotElement(TiXmlDocument& document, const std::string& xml,
                                 std::string_view name, Kind not_a_robot) {
  document.Parse(xml.c_str());
  if (document.Error()) {
    std::ostringstream message;
    message << "malformed XML at line " << document.ErrorRow() << ", column " << document.ErrorCol()
            << ": " << document.ErrorDesc();
    throw UrdfError(Kind::kMalformedXml, "document", message.str(), name);
  }
  const TiXmlElement* robot = document.RootElement();
  if (robot == nullptr || robot->ValueStr() != "robot") {
    throw UrdfError(not_a_robot, "document", "the root element must be <robot>", name);
  }
  return robot;
}

// The SRDF's end effectors (tools at their parent link, unless the <cast> block has a tool of
// that name with its TCP), group states and collision rules.
class SrdfSemantics {
 public:
  explicit SrdfSemantics(Parts& parts) : parts_(parts) {}

  void read(const TiXmlElement* robot) {
    std::set<std::pair<int, int>> disabled;  // as listed
    std::set<std::pair<int, int>> enabled;
    std::vector<int> default_off;
    std::map<std::pair<int, int>, std::string> reasons;
    for (const TiXmlElement* e = robot->FirstChildElement(); e != nullptr;
         e = e->NextSiblingElement()) {
      const std::string& tag = e->ValueStr();
      if (tag == "end_effector") {
        endEffector(e);
      } else if (tag == "group_state") {
        groupState(e);
      } else if (tag == "disable_collisions" || tag == "enable_collisions") {
        const std::string element = "<" + tag + ">";
        const int a = srdfLink(parts_, requiredAttribute(e, "link1", element), element);
        const int b = srdfLink(parts_, requiredAttribute(e, "link2", element), element);
        if (a == b) continue;  // a link against itself is never checked anyway
        const std::pair<int, int> pair{std::min(a, b), std::max(a, b)};
        if (tag == "enable_collisions") {
          enabled.insert(pair);
        } else if (disabled.insert(pair).second) {
          reasons[pair] = attributeOrEmpty(e, "reason");
        }
      } else if (tag == "disable_default_collisions") {
        default_off.push_back(srdfLink(parts_,
                                       requiredAttribute(e, "link", "<disable_default_collisions>"),
                                       "<disable_default_collisions>"));
      }
    }
    for (int l : default_off) {
      parts_.links[static_cast<std::size_t>(l)].meets_scene = false;
      for (int other = 0; other < static_cast<int>(parts_.links.size()); ++other) {
        if (other == l) continue;
        const std::pair<int, int> pair{std::min(l, other), std::max(l, other)};
        if (disabled.insert(pair).second) reasons[pair] = "Default";
      }
    }
    for (const auto& pair : disabled) {
      if (enabled.count(pair) != 0) continue;
      parts_.semantics.disabled_collisions.push_back({pair.first, pair.second, reasons[pair]});
    }
  }

 private:
  const Group* group(const std::string& name) const {
    for (const Group& g : parts_.groups) {
      if (g.name == name) return &g;
    }
    return nullptr;
  }

  void endEffector(const TiXmlElement* e) {
    const std::string name = requiredAttribute(e, "name", "<end_effector>");
    const std::string element = quoted("end_effector", name);
    for (const Tool& tool : parts_.tools) {
      if (tool.name == name) return;  // the <cast> block's tool, with its TCP, wins
    }
    Tool tool;
    tool.name = name;
    tool.link = srdfLink(parts_, requiredAttribute(e, "parent_link", element), element);
    // The arm that carries it: parent_group, else the first group moving its parent link.
    if (const std::string parent = attributeOrEmpty(e, "parent_group"); !parent.empty()) {
      if (group(parent) == nullptr) {
        throw srdfError(Kind::kInvalidSrdf, element,
                        "parent_group '" + parent + "' is not a planning group");
      }
      tool.group = parent;
    } else {
      std::vector<int> support;
      for (int l = tool.link; parts_.links[static_cast<std::size_t>(l)].parent_joint >= 0;) {
        const Joint& j = parts_.joints[static_cast<std::size_t>(
            parts_.links[static_cast<std::size_t>(l)].parent_joint)];
        if (j.actuated()) support.push_back(j.q_index);
        l = j.parent_link;
      }
      for (const Group& g : parts_.groups) {
        if (std::any_of(g.q_indices.begin(), g.q_indices.end(), [&](int q) {
              return std::find(support.begin(), support.end(), q) != support.end();
            })) {
          tool.group = g.name;
          break;
        }
      }
      if (tool.group.empty()) return;  // nothing moves it: not a tool to plan for
    }
    parts_.tools.push_back(std::move(tool));
  }

  void groupState(const TiXmlElement* e) {
    NamedState state;
    state.name = requiredAttribute(e, "name", "<group_state>");
    state.group = requiredAttribute(e, "group", quoted("group_state", state.name));
    const std::string element = "group_state '" + state.name + "' of '" + state.group + "'";
    const Group* g = group(state.group);
    if (g == nullptr) return;  // a group without actuated joints (skipped above)
    for (const NamedState& other : parts_.semantics.named_states) {
      if (other.group == state.group && other.name == state.name) {
        throw srdfError(Kind::kDuplicateName, element, "defined twice");
      }
    }
    for (const TiXmlElement* j = e->FirstChildElement("joint"); j != nullptr;
         j = j->NextSiblingElement("joint")) {
      const std::string joint = requiredAttribute(j, "name", element);
      const auto found = std::find_if(parts_.joints.begin(), parts_.joints.end(),
                                      [&](const Joint& x) { return x.name == joint; });
      if (found == parts_.joints.end()) {
        throw srdfError(Kind::kUnknownJoint, element, "joint '" + joint + "' is not in the URDF");
      }
      if (!found->actuated()) continue;
      const std::string text = requiredAttribute(j, "value", element);
      double value = 0.0;
      auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
      if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(value)) {
        throw srdfError(Kind::kInvalidSrdf, element,
                        "joint '" + joint + "' value=\"" + text + "\" is not a finite number");
      }
      if (value < found->limits.lower - 1e-9 || value > found->limits.upper + 1e-9) {
        throw srdfError(Kind::kInvalidLimits, element,
                        "joint '" + joint + "' value " + text + " is outside its limits");
      }
      state.values.emplace_back(found->q_index, value);
    }
    parts_.semantics.named_states.push_back(std::move(state));
  }

  Parts& parts_;
};

// The SRDF's groups come first, so that the <cast> block's tools and cables can name them;
// its end effectors after the <cast> block, whose tools of the same names win.
void readSrdfGroups(const TiXmlElement* robot, Parts& parts) {
  SrdfGroups(robot, parts).append();
  parts.srdf_groups = true;
}

void readCastBlock(const TiXmlElement* cast, Parts& parts) {
  for (const TiXmlElement* e = cast->FirstChildElement(); e != nullptr;
       e = e->NextSiblingElement()) {
    const std::string& tag = e->ValueStr();
    if (tag == "group") {
      readGroup(e, parts);
    } else if (tag == "tool") {
      readTool(e, parts);
    } else if (tag == "acceleration") {
      readAcceleration(e, parts);
    } else if (tag == "spheres") {
      readSphereBudget(e, parts);
    } else if (tag == "cable") {
      readCable(e, parts);
    } else {
      throw UrdfError(
          Kind::kInvalidCastBlock, "<cast>",
          "unexpected <" + tag + "> (expected group, tool, acceleration, spheres or cable)");
    }
  }
}

// A <cast> element given apart from the URDF (the API's "cast" JSON, converted): its errors
// are the cast block's, not the URDF's.
void readSeparateCastBlock(const std::string& xml, Parts& parts) {
  TiXmlDocument document;
  document.Parse(xml.c_str());
  const TiXmlElement* cast = document.RootElement();
  if (document.Error() || cast == nullptr || cast->ValueStr() != "cast") {
    throw UrdfError(Kind::kInvalidCastBlock, "document", "must be one <cast> element",
                    "cast block");
  }
  try {
    readCastBlock(cast, parts);
  } catch (const UrdfError& e) {
    throw UrdfError(e.kind(), e.element(), e.detail(), "cast block");
  }
}

}  // namespace

UrdfError::UrdfError(Kind kind, std::string element, const std::string& message,
                     std::string_view document)
    : std::runtime_error(std::string(document) + " " + element + ": " + message),
      kind_(kind),
      element_(std::move(element)),
      detail_(message) {}

std::shared_ptr<const RobotModel> loadRobotModelFile(const std::filesystem::path& urdf_file,
                                                     UrdfOptions options,
                                                     std::vector<std::string>* warnings) {
  std::ifstream in(urdf_file, std::ios::binary);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(urdf_file, ec) || !in) {
    throw UrdfError(Kind::kMissingFile, "file '" + urdf_file.string() + "'",
                    "not found or not readable");
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (!options.srdf_file.empty()) {
    std::ifstream srdf(options.srdf_file, std::ios::binary);
    if (!std::filesystem::is_regular_file(options.srdf_file, ec) || !srdf) {
      throw UrdfError(Kind::kMissingFile, "file '" + options.srdf_file.string() + "'",
                      "not found or not readable", "SRDF");
    }
    std::ostringstream srdf_text;
    srdf_text << srdf.rdbuf();
    options.srdf = srdf_text.str();
  }
  if (options.base_dir.empty()) options.base_dir = urdf_file.parent_path();
  if (options.package_search_dirs.empty()) {
    std::filesystem::path dir =
        std::filesystem::absolute(urdf_file).lexically_normal().parent_path();
    for (int level = 0; level < 3 && !dir.empty(); ++level) {
      options.package_search_dirs.push_back(dir);
      if (dir == dir.parent_path()) break;
      dir = dir.parent_path();
    }
  }
  return loadRobotModel(text.str(), options, warnings);
}

namespace {

// One <collision> or <visual> geometry of link `element`. A mesh whose file cannot be found is
// an error for collision geometry (`warnings` null) and a warning, and nothing, for visual.
std::optional<CollisionMesh> convertGeometry(const urdf::Geometry& geometry,
                                             const urdf::Pose& origin, const UrdfOptions& options,
                                             const std::string& element,
                                             std::vector<std::string>* warnings) {
  const bool visual = warnings != nullptr;
  CollisionMesh out;
  out.X_LG = toIsometry(origin);
  std::string what;  // for the messages
  switch (geometry.type) {
    case urdf::Geometry::MESH: {
      const auto& mesh = static_cast<const urdf::Mesh&>(geometry);
      what = "mesh '" + mesh.filename + "'";
      if (visual) {
        try {
          out.file = resolveMesh(mesh.filename, options, element);
        } catch (const UrdfError& e) {
          if (e.kind() != Kind::kMissingMesh) throw;
          warnings->push_back(element + ": visual " + e.detail() + " (not drawn)");
          return std::nullopt;
        }
      } else {
        out.file = resolveMesh(mesh.filename, options, element);
      }
      out.scale = Eigen::Vector3d(mesh.scale.x, mesh.scale.y, mesh.scale.z);
      break;
    }
    case urdf::Geometry::BOX: {
      const auto& box = static_cast<const urdf::Box&>(geometry);
      out.shape = CollisionMesh::Shape::kBox;
      out.size = Eigen::Vector3d(box.dim.x, box.dim.y, box.dim.z);
      what = "box";
      break;
    }
    case urdf::Geometry::CYLINDER: {
      const auto& cylinder = static_cast<const urdf::Cylinder&>(geometry);
      out.shape = CollisionMesh::Shape::kCylinder;
      out.size = Eigen::Vector3d(cylinder.radius, cylinder.length, 0.0);
      what = "cylinder";
      break;
    }
    case urdf::Geometry::SPHERE: {
      const auto& sphere = static_cast<const urdf::Sphere&>(geometry);
      out.shape = CollisionMesh::Shape::kSphere;
      out.size = Eigen::Vector3d(sphere.radius, 0.0, 0.0);
      what = "sphere";
      break;
    }
    default:
      throw UrdfError(Kind::kInvalidUrdf, element,
                      std::string(visual ? "visual" : "collision") +
                          " geometry must be a mesh, box, cylinder or sphere");
  }
  const int sizes = out.shape == CollisionMesh::Shape::kBox        ? 3
                    : out.shape == CollisionMesh::Shape::kCylinder ? 2
                    : out.shape == CollisionMesh::Shape::kSphere   ? 1
                                                                   : 0;
  for (int k = 0; k < sizes; ++k) {
    if (!(out.size[k] > 0.0) || !std::isfinite(out.size[k])) {
      throw UrdfError(Kind::kInvalidUrdf, element, what + " needs positive finite sizes");
    }
  }
  if (!out.scale.allFinite() || (out.scale.array() <= 0.0).any() ||
      !out.X_LG.matrix().allFinite()) {
    throw UrdfError(Kind::kInvalidUrdf, element,
                    what + " needs a positive scale and a finite origin");
  }
  return out;
}

// A mimic joint follows an actuated joint that is not above it (the panda's second finger
// follows the first, its sibling): a leader on its own chain would count twice in its links'
// Jacobians, and a mimic of a mimic or of a fixed joint has nothing to follow.
void resolveMimics(const urdf::ModelInterface& source, const DocumentTree& tree, Parts& parts) {
  for (std::size_t j = 0; j < parts.joints.size(); ++j) {
    Joint& joint = parts.joints[j];
    if (joint.mimic_of != kMimicPending) continue;
    const std::string element = quoted("joint", joint.name);
    const std::string leader = source.getJoint(tree.joint_names[j])->mimic->joint_name;
    const auto found = std::find_if(parts.joints.begin(), parts.joints.end(),
                                    [&](const Joint& x) { return x.name == leader; });
    if (found == parts.joints.end()) {
      throw UrdfError(Kind::kUnknownJoint, element,
                      "mimics joint '" + leader + "', which is not defined");
    }
    if (!found->actuated()) {
      throw UrdfError(Kind::kInvalidUrdf, element,
                      "mimics joint '" + leader + "', which is " +
                          (found->moves() ? "a mimic joint itself" : "fixed") +
                          ": a mimic joint follows an actuated joint");
    }
    for (int link = joint.parent_link;
         parts.links[static_cast<std::size_t>(link)].parent_joint >= 0;) {
      const Joint& above = parts.joints[static_cast<std::size_t>(
          parts.links[static_cast<std::size_t>(link)].parent_joint)];
      if (&above == &*found) {
        throw UrdfError(
            Kind::kInvalidUrdf, element,
            "mimics joint '" + leader +
                "', which moves it already (a leader above its mimic is not supported)");
      }
      link = above.parent_link;
    }
    joint.mimic_of = static_cast<int>(found - parts.joints.begin());
  }
}

}  // namespace

std::shared_ptr<const RobotModel> loadRobotModel(const std::string& urdf_xml,
                                                 const UrdfOptions& options,
                                                 std::vector<std::string>* warnings) {
  TiXmlDocument document;
  const TiXmlElement* robot = robotElement(document, urdf_xml, "URDF", Kind::kInvalidUrdf);
  const DocumentTree tree = checkTree(robot);

  std::string urdfdom_errors;
  const urdf::ModelInterfaceSharedPtr source = parseWithUrdfdom(urdf_xml, urdfdom_errors);
  if (!source) {
    throw UrdfError(Kind::kInvalidUrdf, quoted("robot", attributeOrEmpty(robot, "name")),
                    "rejected by urdfdom: " + urdfdom_errors);
  }

  // Links parents-before-children (depth first from the root, children in document order).
  Parts parts;
  std::vector<int> order_of_doc_link(tree.link_names.size(), -1);
  std::vector<int> stack{tree.root};
  while (!stack.empty()) {
    const int doc_link = stack.back();
    stack.pop_back();
    order_of_doc_link[doc_link] = static_cast<int>(parts.links.size());
    Link link;
    link.name = tree.link_names[doc_link];
    link.parent_joint = tree.joint_to_link[doc_link];
    parts.links.push_back(std::move(link));
    const auto& children = tree.children_joints[doc_link];
    for (auto it = children.rbegin(); it != children.rend(); ++it) {
      stack.push_back(tree.joint_child[*it]);
    }
  }

  // Joints in document order, which is the stacked order of the actuated ones.
  int q_index = 0;
  for (std::size_t j = 0; j < tree.joint_names.size(); ++j) {
    const urdf::JointConstSharedPtr source_joint = source->getJoint(tree.joint_names[j]);
    const int child = tree.joint_child[j];
    Joint joint = convertJoint(*source_joint, order_of_doc_link[tree.parent_of_link[child]],
                               order_of_doc_link[child]);
    if (joint.actuated()) joint.q_index = q_index++;
    parts.joints.push_back(std::move(joint));
  }
  resolveMimics(*source, tree, parts);

  std::vector<std::string> ignored;
  std::vector<std::string>* notes = warnings != nullptr ? warnings : &ignored;
  for (Link& link : parts.links) {
    const std::string element = quoted("link", link.name);
    const urdf::LinkConstSharedPtr source_link = source->getLink(link.name);
    for (const urdf::CollisionSharedPtr& collision : source_link->collision_array) {
      if (!collision || !collision->geometry) continue;
      link.collision_meshes.push_back(
          *convertGeometry(*collision->geometry, collision->origin, options, element, nullptr));
    }
    for (const urdf::VisualSharedPtr& visual : source_link->visual_array) {
      if (!visual || !visual->geometry) continue;
      if (std::optional<CollisionMesh> mesh =
              convertGeometry(*visual->geometry, visual->origin, options, element, notes)) {
        link.visual_meshes.push_back(std::move(*mesh));
      }
    }
    if (link.collision_meshes.empty() && !link.visual_meshes.empty()) {
      link.collision_meshes = link.visual_meshes;
      notes->push_back(element + " has no collision geometry: its visual geometry stands in");
    }
  }

  TiXmlDocument srdf_document;
  const TiXmlElement* srdf =
      options.srdf.empty() ? nullptr
                           : robotElement(srdf_document, options.srdf, "SRDF", Kind::kInvalidSrdf);
  if (srdf != nullptr) readSrdfGroups(srdf, parts);
  if (const TiXmlElement* cast = robot->FirstChildElement("cast")) {
    if (cast->NextSiblingElement("cast") != nullptr) {
      throw UrdfError(Kind::kInvalidCastBlock, "<cast>", "appears more than once");
    }
    if (!options.cast_xml.empty()) {
      throw UrdfError(Kind::kInvalidCastBlock, "<cast>",
                      "is in the URDF and given apart as well: give it once");
    }
    readCastBlock(cast, parts);
  }
  if (!options.cast_xml.empty()) readSeparateCastBlock(options.cast_xml, parts);
  if (srdf != nullptr) SrdfSemantics(parts).read(srdf);

  return std::make_shared<const RobotModel>(attributeOrEmpty(robot, "name"), std::move(parts.links),
                                            std::move(parts.joints), std::move(parts.groups),
                                            std::move(parts.tools), std::move(parts.cables),
                                            std::move(parts.semantics));
}

}  // namespace cast::robot
