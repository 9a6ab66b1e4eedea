#include "cast/api/timber_assembly.hpp"

#include "cast/api/api_error.hpp"
#include "cast/api/frame_json.hpp"
#include "cast/api/json_parse.hpp"
#include "cast/api/json_path.hpp"
#include "cast/geometry/exact_distance.hpp"
#include "cast/geometry/triangle_mesh.hpp"
#include "cast/robot/kinematics.hpp"
#include "cast/robot/robot_spheres.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <sstream>

namespace cast::api {

namespace {

using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector3d;
using nlohmann::json;

constexpr double kAxisTolerance = 1e-3;  // |cos| of a direction that counts as a world axis
constexpr double kTouch = 0.002;         // boxes closer than this overlap (m)
// The tools' meshes keep kToolMargin from the beams and kToolsApart from each other at the
// scripted poses, and kPlannedMargin at the planned goals: those are checked on the robot's
// sphere model (bar_lab's tools: spheres up to 0.07 m out of the meshes) against the field.
constexpr double kToolMargin = 0.005;
constexpr double kToolsApart = 0.03;
constexpr double kPlannedMargin = 0.10;
constexpr double kToolsApartPlanned = 0.13;
constexpr double kPlannedMarginHeld =
    0.16;  // a tool's spheres and a carried beam's (<= 0.1 out)  // two tools' spheres
constexpr double kAboveMargin = 0.08;  // a lifted beam keeps this from the beams in (m)
constexpr double kSlideM = 0.25;
constexpr double kTipRoom = 0.02;  // the gripper's jaw tips stay this short of a beam's far side
constexpr double kBehindM = 0.2;   // a nail this far on the holder's side of its grip waits
constexpr double kRailRoom = 0.7;
constexpr double kHolderReach =
    1.2;  // and at most this far back from its grip   // the holder's bridge stays this far short
          // of a nail       // a beam slid into its place comes from this far (m)
constexpr double kArmLength = 0.5;  // the arm's room behind a tool (m)
constexpr double kArmHalfWidth = 0.12;

ApiError invalid(const std::string& path, const std::string& message) {
  return ApiError(ErrorCode::kInvalidRequest, path, message);
}

std::string text(double value) {
  std::ostringstream out;
  out.precision(3);
  out << value;
  return out.str();
}

// ---------------------------------------------------------------------------------------------
// The request's "cell".

double number(const json& object, const std::string& path, const char* key, double fallback,
              double lo, double hi) {
  if (!object.contains(key)) return fallback;
  const json& value = object.at(key);
  const std::string at = jsonPointerChild(path, key);
  if (!value.is_number() || !std::isfinite(value.get<double>()) || value.get<double>() < lo ||
      value.get<double>() > hi) {
    throw invalid(at, "expected a number in [" + text(lo) + ", " + text(hi) + "]");
  }
  return value.get<double>();
}

Eigen::VectorXd numbers(const json& object, const std::string& path, const char* key,
                        std::size_t count) {
  const json& value = object.at(key);
  const std::string at = jsonPointerChild(path, key);
  if (!value.is_array() || (count != 0 && value.size() != count) || value.empty()) {
    throw invalid(at, count != 0 ? "expected " + std::to_string(count) + " numbers"
                                 : std::string("expected an array of numbers"));
  }
  Eigen::VectorXd out(static_cast<Eigen::Index>(value.size()));
  for (std::size_t i = 0; i < value.size(); ++i) {
    if (!value[i].is_number() || !std::isfinite(value[i].get<double>())) {
      throw invalid(jsonPointerChild(at, i), "expected a finite number");
    }
    out[static_cast<Eigen::Index>(i)] = value[i].get<double>();
  }
  return out;
}

std::string name(const json& object, const std::string& path, const char* key,
                 const std::string& fallback) {
  if (!object.contains(key)) return fallback;
  if (!object.at(key).is_string() || object.at(key).get<std::string>().empty()) {
    throw invalid(jsonPointerChild(path, key), "expected a group name");
  }
  return object.at(key).get<std::string>();
}

}  // namespace

TimberCell timberCellFromJson(const json& value, const std::string& path) {
  TimberCell cell;
  if (value.is_null()) return cell;
  if (!value.is_object()) throw invalid(path, "expected an object");
  rejectUnknownFields(
      value, path, {"holder",        "nailer",        "origin",       "yaw_deg",    "centre_xy",
                    "table_top_m",   "table_inset_m", "rack_xy",      "rack_top_m", "rack_gap_m",
                    "jaw_opening_m", "lift_m",        "nail_back_m",  "staging_m",  "field_cell_m",
                    "clearance_m",   "speed_scale",   "time_limit_s", "seed",       "start"});
  cell.holder = name(value, path, "holder", cell.holder);
  cell.nailer = name(value, path, "nailer", cell.nailer);
  if (cell.holder == cell.nailer) {
    throw invalid(jsonPointerChild(path, "nailer"),
                  "the nailer must be another group than the holder");
  }
  if (value.contains("origin")) cell.origin = numbers(value, path, "origin", 3);
  cell.yaw_rad = number(value, path, "yaw_deg", 0.0, -360.0, 360.0) * M_PI / 180.0;
  if (value.contains("centre_xy")) cell.centre_xy = numbers(value, path, "centre_xy", 2);
  if (value.contains("rack_xy")) cell.rack_xy = numbers(value, path, "rack_xy", 2);
  cell.table_top_m = number(value, path, "table_top_m", cell.table_top_m, 0.0, 10.0);
  cell.table_inset_m = number(value, path, "table_inset_m", cell.table_inset_m, 0.0, 10.0);
  cell.rack_top_m = number(value, path, "rack_top_m", cell.rack_top_m, 0.0, 10.0);
  cell.rack_gap_m = number(value, path, "rack_gap_m", cell.rack_gap_m, 0.0, 1.0);
  cell.jaw_opening_m = number(value, path, "jaw_opening_m", cell.jaw_opening_m, 0.001, 2.0);
  cell.lift_m = number(value, path, "lift_m", cell.lift_m, 0.01, 0.5);
  cell.nail_back_m = number(value, path, "nail_back_m", cell.nail_back_m, 0.01, 0.5);
  cell.staging_m = number(value, path, "staging_m", cell.staging_m, 0.01, 0.5);
  cell.field_cell_m = number(value, path, "field_cell_m", cell.field_cell_m, 0.005, 0.5);
  cell.clearance_m = number(value, path, "clearance_m", cell.clearance_m, 0.0, 1.0);
  cell.speed_scale = number(value, path, "speed_scale", cell.speed_scale, 0.01, 1.0);
  cell.time_limit_s = number(value, path, "time_limit_s", cell.time_limit_s, 0.1, 3600.0);
  cell.seed = static_cast<int>(number(value, path, "seed", cell.seed, 0, 2147483647));
  if (value.contains("seed") && !value.at("seed").is_number_integer()) {
    throw invalid(jsonPointerChild(path, "seed"), "expected an integer");
  }
  if (value.contains("start")) cell.start = numbers(value, path, "start", 0);
  return cell;
}

namespace {

// ---------------------------------------------------------------------------------------------
// Boxes: a centre frame (x along a beam) and half sizes.

struct Box {
  Isometry3d X = Isometry3d::Identity();
  Vector3d half = Vector3d::Zero();

  Vector3d axis(int k) const { return X.linear().col(k); }
  Vector3d centre() const { return X.translation(); }
  double extentAlong(const Vector3d& d) const {
    return std::abs(d.dot(axis(0))) * half.x() + std::abs(d.dot(axis(1))) * half.y() +
           std::abs(d.dot(axis(2))) * half.z();
  }
  double lowest() const { return centre().z() - extentAlong(Vector3d::UnitZ()); }
  Eigen::AlignedBox3d bounds() const {
    Vector3d r;
    for (int k = 0; k < 3; ++k) r[k] = extentAlong(Vector3d::Unit(k));
    return {centre() - r, centre() + r};
  }
};

// Separating axes (the 3 + 3 face normals and their 9 cross products): true when the boxes,
// each shrunk by `shrink`, overlap.
bool overlap(const Box& a, const Box& b, double shrink) {
  Box sa = a, sb = b;
  sa.half = (a.half.array() - shrink).max(0.0);
  sb.half = (b.half.array() - shrink).max(0.0);
  const Vector3d t = sb.centre() - sa.centre();
  std::vector<Vector3d> axes;
  for (int i = 0; i < 3; ++i) {
    axes.push_back(sa.axis(i));
    axes.push_back(sb.axis(i));
    for (int j = 0; j < 3; ++j) axes.push_back(sa.axis(i).cross(sb.axis(j)));
  }
  for (const Vector3d& axis : axes) {
    if (axis.squaredNorm() < 1e-12) continue;
    const Vector3d n = axis.normalized();
    if (std::abs(t.dot(n)) > sa.extentAlong(n) + sb.extentAlong(n)) return false;
  }
  return true;
}

// The world axis (+-x, +-y, +-z) that d is, or none.
std::optional<Vector3d> worldAxis(const Vector3d& d) {
  for (int k = 0; k < 3; ++k) {
    if (std::abs(std::abs(d[k]) - 1.0) < kAxisTolerance) {
      return Vector3d::Unit(k) * (d[k] > 0 ? 1.0 : -1.0);
    }
  }
  return std::nullopt;
}

// A rotation with the given z and x axes (x made orthogonal to z).
Matrix3d rotationZX(const Vector3d& z, const Vector3d& x) {
  const Vector3d zn = z.normalized();
  const Vector3d xn = (x - x.dot(zn) * zn).normalized();
  Matrix3d r;
  r.col(0) = xn;
  r.col(1) = zn.cross(xn);
  r.col(2) = zn;
  return r;
}

Isometry3d pose(const Matrix3d& r, const Vector3d& p) {
  Isometry3d X = Isometry3d::Identity();
  X.linear() = r;
  X.translation() = p;
  return X;
}

// ---------------------------------------------------------------------------------------------
// Beams cut at their butt joints.

struct Beam {
  std::string object;  // the scene object's id
  std::string label;   // "beam 'main' (guid)"
  std::string guid;
  Box box;  // world
};

Vector3d endPoint(const Box& b, int end) {
  return b.centre() + end * b.half.x() * b.axis(0);
}

// Moves end `end` (+1: the +x end) of `b` by tau along its outward direction (tau < 0 shortens).
void moveEnd(Box& b, int end, double tau) {
  const Vector3d u = b.axis(0);
  const Vector3d moved = endPoint(b, end) + tau * end * u;
  const Vector3d other = endPoint(b, -end);
  b.X.translation() = 0.5 * (moved + other);
  b.half.x() = 0.5 * (moved - other).norm();
}

int nearestEnd(const Box& b, const Vector3d& p) {
  return (endPoint(b, 1) - p).squaredNorm() <= (endPoint(b, -1) - p).squaredNorm() ? 1 : -1;
}

bool contains(const Box& b, const Vector3d& p, double grow) {
  const Vector3d local = b.X.inverse() * p;
  return (local.array().abs() <= b.half.array() + grow).all();
}

// The outward normal of the face of `b` most opposed to d (the face a body moving along d meets).
Vector3d facing(const Box& b, const Vector3d& d) {
  Vector3d best = Vector3d::Zero();
  for (int k = 0; k < 3; ++k) {
    for (const double sign : {1.0, -1.0}) {
      const Vector3d n = sign * b.axis(k);
      if (best.isZero() || n.dot(d) < best.dot(d)) best = n;
    }
  }
  return best;
}

// Where the ray p + t d (t > 0) leaves box b, from inside: the exit distance and the outward
// normal and half size of the face it leaves through.
struct Exit {
  double t = std::numeric_limits<double>::infinity();
  Vector3d n = Vector3d::Zero();
  double h = 0.0;
};
Exit exitOf(const Box& b, const Vector3d& p, const Vector3d& d) {
  const Vector3d local_p = b.X.inverse() * p;
  const Vector3d local_d = b.X.linear().transpose() * d;
  Exit out;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(local_d[k]) < 1e-9) continue;
    const double sign = local_d[k] > 0 ? 1.0 : -1.0;
    const double t = (sign * b.half[k] - local_p[k]) / local_d[k];
    if (t < out.t) out = {t, sign * b.axis(k), b.half[k]};
  }
  return out;
}

// Cuts end `end` of x back to the face of y its centreline runs in through: the whole end
// section outside that face.
void cutAt(Box& x, int end, const Box& y) {
  const Vector3d o = end * x.axis(0);
  const Exit exit = exitOf(y, endPoint(x, end), -o);
  const double into = exit.n.dot(o);
  if (!std::isfinite(exit.t) || into > -0.2) return;  // grazing: not a butt
  const double section =
      std::abs(exit.n.dot(x.axis(1))) * x.half.y() + std::abs(exit.n.dot(x.axis(2))) * x.half.z();
  const double tau = (exit.h + section - exit.n.dot(endPoint(x, end) - y.centre())) / into;
  if (tau < 0.0) moveEnd(x, end, tau);
}

// Moves end `end` of y out to the far face of x (an L joint's second beam covers the corner).
void reachFarFace(Box& y, int end, const Box& x) {
  const Vector3d o = end * y.axis(0);
  const Exit exit = exitOf(x, endPoint(y, end), o);
  if (std::isfinite(exit.t) && exit.t > 0.0 && exit.n.dot(o) > 0.2) moveEnd(y, end, exit.t);
}

// How a joint's two beams meet, from their boxes (the joint's kind and the order of its beams
// are not relied on): `butting` has its end (`end`) inside `into`; at a corner both have, and
// the first of the joint butts; where neither has (beams crossing), `lap`.
struct Butt {
  std::size_t butting = 0, into = 0;
  int end = 1;
  bool corner = false, lap = false;
};

Butt buttOf(const TimberJoint& joint, const std::vector<Box>& boxes, const Vector3d& at) {
  const Box& a = boxes[joint.first];
  const Box& b = boxes[joint.second];
  const bool a_butts = contains(b, endPoint(a, nearestEnd(a, at)), 1e-3);
  const bool b_butts = contains(a, endPoint(b, nearestEnd(b, at)), 1e-3);
  Butt out;
  out.butting = (b_butts && !a_butts) ? joint.second : joint.first;
  out.into = out.butting == joint.first ? joint.second : joint.first;
  out.end = nearestEnd(boxes[out.butting], at);
  out.corner = a_butts && b_butts;
  out.lap = !a_butts && !b_butts;
  return out;
}

// The model's boxes cut at the joints (model frame): every butting end back to the face it runs
// into; then at a corner the other beam out to the butting one's far face, where that meets no
// beam.
std::vector<Box> cutBoxes(const TimberModel& model, const std::vector<Butt>& butts,
                          const std::string& beams_path) {
  std::vector<Box> boxes;
  for (const TimberBeam& beam : model.beams) boxes.push_back({beam.X_MB, 0.5 * beam.size});
  const std::vector<Box> original = boxes;
  for (const Butt& butt : butts) {
    if (!butt.lap) cutAt(boxes[butt.butting], butt.end, original[butt.into]);
  }
  for (std::size_t j = 0; j < butts.size(); ++j) {
    const Butt& butt = butts[j];
    if (!butt.corner) continue;
    const Vector3d at = model.joints[j].location.value_or(original[butt.into].centre());
    Box reached = boxes[butt.into];
    reachFarFace(reached, nearestEnd(original[butt.into], at), boxes[butt.butting]);
    bool meets = false;
    for (std::size_t b = 0; b < boxes.size() && !meets; ++b) {
      meets = b != butt.into && overlap(reached, boxes[b], kTouch);
    }
    if (!meets) boxes[butt.into] = reached;
  }
  for (std::size_t b = 0; b < boxes.size(); ++b) {
    const TimberBeam& beam = model.beams[b];
    if (boxes[b].half.x() < 0.025) {
      throw invalid(jsonPointerChild(beams_path, beam.id),
                    "beam '" + beam.name + "' (" + beam.id +
                        ") is less than 0.05 m long once cut back at its butt joints");
    }
    for (std::size_t other = b + 1; other < boxes.size(); ++other) {
      if (overlap(boxes[b], boxes[other], kTouch)) {
        throw invalid(jsonPointerChild(beams_path, beam.id),
                      "beam '" + beam.name + "' (" + beam.id + ") overlaps beam '" +
                          model.beams[other].name + "' (" + model.beams[other].id +
                          ") where no butt joint cuts one of them back");
      }
    }
  }
  return boxes;
}

// ---------------------------------------------------------------------------------------------
// The tools, as their collision meshes in the TCP frame.

struct ToolGeometry {
  const robot::Tool* tool = nullptr;
  std::unique_ptr<geometry::MeshBvh> mesh;  // null: the tool has no collision geometry
  // The room the arm's wrist and forearm take behind the tool (TCP frame): kArmLength along
  // the tool's axis from the back of its meshes, kArmHalfWidth about it.
  Box arm;
  std::vector<int> gantry;  // stacked index of the prismatic joint along x, y, z
  std::array<double, 3> gantry_sign{1.0, 1.0, 1.0};
};

ToolGeometry toolGeometry(const robot::RobotModel& robot, const std::string& group,
                          const std::string& path) {
  ToolGeometry out;
  const robot::Group* g = robot.findGroup(group);
  if (g == nullptr) {
    throw ApiError(ErrorCode::kInvalidGroupName, path,
                   "the robot '" + robot.name() + "' has no group '" + group + "'");
  }
  out.tool = robot.findToolOfGroup(group);
  if (out.tool == nullptr) {
    throw ApiError(ErrorCode::kInvalidGroupName, path, "group '" + group + "' has no tool");
  }
  robot::KinematicsWorkspace ws(robot);
  const Eigen::VectorXd q0 = 0.5 * (robot.lowerLimits() + robot.upperLimits());
  robot::forwardKinematics(robot, ws, q0);
  // The links rigid with the tool: up through fixed joints, then everything fixed below.
  int root = out.tool->link;
  while (robot.links()[root].parent_joint >= 0 &&
         !robot.joints()[robot.links()[root].parent_joint].moves()) {
    root = robot.joints()[robot.links()[root].parent_joint].parent_link;
  }
  std::vector<int> rigid{root};
  for (std::size_t i = 0; i < rigid.size(); ++i) {
    for (const robot::Joint& joint : robot.joints()) {
      if (joint.parent_link == rigid[i] && !joint.moves()) rigid.push_back(joint.child_link);
    }
  }
  const Isometry3d X_TW = (ws.X_WL(out.tool->link) * out.tool->X_LT).inverse();
  geometry::TriangleMesh merged;
  for (const int link : rigid) {
    const geometry::TriangleMesh mesh = robot::linkCollisionMesh(robot, link);
    const geometry::TriangleMesh in_tcp = geometry::transformed(mesh, X_TW * ws.X_WL(link));
    const int offset = static_cast<int>(merged.vertices.size());
    merged.vertices.insert(merged.vertices.end(), in_tcp.vertices.begin(), in_tcp.vertices.end());
    for (const auto& t : in_tcp.triangles) {
      merged.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
    }
  }
  double back = 0.0;
  if (!merged.triangles.empty()) {
    out.mesh = std::make_unique<geometry::MeshBvh>(merged, group + " tool");
    back = out.mesh->localBounds().min().z();
  }
  out.arm.X.translation() = Vector3d(0, 0, back - 0.5 * kArmLength);
  out.arm.half = Vector3d(kArmHalfWidth, kArmHalfWidth, 0.5 * kArmLength);
  out.gantry = {-1, -1, -1};
  for (const int q : g->q_indices) {
    const robot::Joint& joint = robot.actuatedJoint(q);
    if (joint.type != robot::JointType::kPrismatic) continue;
    const Isometry3d X_WP = ws.X_WL(joint.parent_link) * joint.X_PJ;
    if (const auto axis = worldAxis(X_WP.linear() * joint.axis_J)) {
      const int k = axis->x() != 0 ? 0 : axis->y() != 0 ? 1 : 2;
      if (out.gantry[static_cast<std::size_t>(k)] < 0) {
        out.gantry[static_cast<std::size_t>(k)] = q;
        out.gantry_sign[static_cast<std::size_t>(k)] = (*axis)[k];
      }
    }
  }
  if (std::find(out.gantry.begin(), out.gantry.end(), -1) != out.gantry.end()) {
    throw ApiError(ErrorCode::kInvalidGroupName, path,
                   "group '" + group +
                       "' needs a prismatic joint along each world axis (its gantry) for the "
                       "scripted moves");
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// The build.

struct Obstacle {
  std::string id;
  Box box;
  std::unique_ptr<geometry::MeshBvh> mesh;
};

std::unique_ptr<geometry::MeshBvh> boxBvh(const Box& box, const std::string& name) {
  return std::make_unique<geometry::MeshBvh>(geometry::boxMesh(2.0 * box.half), name);
}

// The first obstacle (of `candidates`, by index) the tool at X_WT comes within `margin` of.
const Obstacle* toolHits(const ToolGeometry& tool, const Isometry3d& X_WT,
                         const std::vector<const Obstacle*>& candidates, double margin) {
  if (!tool.mesh) return nullptr;
  geometry::DistanceOptions options;
  options.distance_bound = margin;
  for (const Obstacle* o : candidates) {
    const geometry::MeshDistanceResult r =
        geometry::meshDistance(*tool.mesh, X_WT, *o->mesh, o->box.X, options);
    if (!r.beyond_bound) return o;
  }
  return nullptr;
}

// The distance (up to kRoomBound) from the tool at X_WT to the nearest of `candidates`.
constexpr double kRoomBound = 0.25;
double toolRoom(const ToolGeometry& tool, const Isometry3d& X_WT,
                const std::vector<const Obstacle*>& candidates) {
  if (!tool.mesh) return kRoomBound;
  geometry::DistanceOptions options;
  options.distance_bound = kRoomBound;
  double room = kRoomBound;
  for (const Obstacle* o : candidates) {
    const geometry::MeshDistanceResult r =
        geometry::meshDistance(*tool.mesh, X_WT, *o->mesh, o->box.X, options);
    if (!r.beyond_bound) room = std::min(room, r.distance);
  }
  return room;
}

// The first of `candidates` that the room the arm needs behind its tool (a box along the tool's
// axis, ToolGeometry::arm) overlaps.
const Obstacle* armHits(const ToolGeometry& tool, const Isometry3d& X_WT,
                        const std::vector<const Obstacle*>& candidates) {
  Box arm = tool.arm;
  arm.X = X_WT * tool.arm.X;
  for (const Obstacle* o : candidates) {
    if (overlap(arm, o->box, 0.0)) return o;
  }
  return nullptr;
}

bool toolsMeet(const ToolGeometry& a, const Isometry3d& X_WA, const ToolGeometry& b,
               const Isometry3d& X_WB, double apart) {
  if (!a.mesh || !b.mesh) return false;
  geometry::DistanceOptions options;
  options.distance_bound = apart;
  return !geometry::meshDistance(*a.mesh, X_WA, *b.mesh, X_WB, options).beyond_bound;
}

struct Nail {
  std::string joint;  // its guid
  std::string entry;  // the object the nose touches
  Isometry3d X_WT;    // the gun's TCP at the nail (nose on the surface)
  Vector3d d;         // the nail's direction (a world axis)
  // The scripted single-axis moves from the planned staging pose to the stand-off (nail_back_m
  // before the nail); each is undone, last first, after the withdraw.
  std::vector<Vector3d> in_moves;
  bool after_release = false;  // driven once the holder has let go and gone for the next beam

  Isometry3d standOff(double back) const {
    Isometry3d X = X_WT;
    X.translation() -= back * d;
    return X;
  }
  Isometry3d staging(double back) const {
    Isometry3d X = standOff(back);
    for (const Vector3d& move : in_moves) X.translation() -= move;
    return X;
  }
};

// How a beam goes onto its place: from `down_m` above a point `side_m` beside it along the
// world axis `side` (none: straight from above), lowered, then slid in.
struct Approach {
  Vector3d side = Vector3d::Zero();
  double side_m = 0.0, down_m = 0.0;
  Vector3d lowered() const { return side * side_m; }  // after the lowering, from the place
  Vector3d start() const { return lowered() + down_m * Vector3d::UnitZ(); }
};

struct Grasp {
  Isometry3d X_BT;  // TCP in the beam's frame
  Approach way;     // onto the place
  Vector3d away;    // world direction the gripper slides off along at the release
  double release_m = 0.0;
  bool touches = false;  // the jaws touch the beam's sides
};

struct Member {
  std::size_t beam = 0;
  Grasp grasp;
  std::vector<Nail> nails;
  std::vector<std::string> rests_on;  // objects it touches at its place
};

class Builder {
 public:
  Builder(const TimberModel& model, const robot::RobotModel& robot, const TimberCell& cell,
          const std::string& beams_path, const std::string& cell_path)
      : model_(model), robot_(robot), cell_(cell), beams_path_(beams_path) {
    holder_ = toolGeometry(robot, cell.holder, jsonPointerChild(cell_path, "holder"));
    nailer_ = toolGeometry(robot, cell.nailer, jsonPointerChild(cell_path, "nailer"));
    std::vector<Box> original;
    for (const TimberBeam& beam : model.beams) original.push_back({beam.X_MB, 0.5 * beam.size});
    for (const TimberJoint& joint : model.joints) {
      const Vector3d at = joint.location.value_or(
          0.5 * (original[joint.first].centre() + original[joint.second].centre()));
      butts_.push_back(buttOf(joint, original, at));
    }
    place(cutBoxes(model, butts_, beams_path));
  }

  TimberAssembly build(const std::string& robot_id);

 private:
  [[noreturn]] void fail(std::size_t b, const std::string& why) const {
    const TimberBeam& beam = model_.beams[b];
    throw invalid(jsonPointerChild(beams_path_, beam.id), beams_[b].label + " " + why);
  }

  void place(const std::vector<Box>& model_boxes);
  std::vector<std::size_t> order();
  std::vector<Approach> approaches(std::size_t b, const std::vector<bool>& in,
                                   std::string& blocked) const;
  std::vector<const Obstacle*> obstacles(const std::vector<bool>& in, std::size_t also) const;
  bool meets(const Butt& butt) const;
  std::vector<Nail> nailsAt(std::size_t j, std::size_t held,
                            const std::vector<const Obstacle*>& around, std::string& why) const;
  /// A grasp, and for each joint the first of its nails whose gun keeps clear of the gripper.
  std::optional<Grasp> grasp(std::size_t b, const std::vector<std::vector<Nail>>& options,
                             const std::vector<const Obstacle*>& in, std::string& why,
                             std::vector<Nail>& nails) const;
  Isometry3d rackPose(std::size_t b, const Grasp& grasp, double y_near) const;
  Eigen::VectorXd startConfiguration(double first_slot_y) const;
  // How far a beam is lowered onto its place (and lifted off the rack): lift_m, or more for a
  // deep beam, so that lifted it clears the beams level with it by clearance_m.
  double lift(std::size_t b) const {
    return std::min(0.5, std::max(cell_.lift_m, 2.0 * beams_[b].box.extentAlong(Vector3d::UnitZ()) +
                                                    cell_.clearance_m));
  }

  const TimberModel& model_;
  const robot::RobotModel& robot_;
  const TimberCell& cell_;
  std::string beams_path_;
  ToolGeometry holder_, nailer_;
  std::vector<std::string> warnings_;
  std::vector<Butt> butts_;                        // per joint of the model
  std::vector<std::vector<Approach>> approaches_;  // per beam, found by order(), best first
  std::vector<Beam> beams_;
  std::vector<Obstacle> objects_;             // the beams (same indices), then the table
  Isometry3d X_WM_ = Isometry3d::Identity();  // the model in the world
  // Along world x, the side of the holder the nailer stays on (their bridges share a rail and
  // cannot pass): +1 when the nailer is at larger x.
  double nailer_side_ = 1.0;
  Eigen::AlignedBox3d footprint_;
};

void Builder::place(const std::vector<Box>& model_boxes) {
  Isometry3d X_WM = Isometry3d::Identity();
  X_WM.linear() = Eigen::AngleAxisd(cell_.yaw_rad, Vector3d::UnitZ()).toRotationMatrix();
  Eigen::AlignedBox3d bounds;
  for (const Box& b : model_boxes) {
    Box w = b;
    w.X = X_WM * b.X;
    bounds.extend(w.bounds());
  }
  if (cell_.origin) {
    X_WM.translation() = *cell_.origin;
  } else {
    const Vector3d c = bounds.center();
    X_WM.translation() = Vector3d(cell_.centre_xy.x() - c.x(), cell_.centre_xy.y() - c.y(),
                                  cell_.table_top_m - bounds.min().z());
  }
  X_WM_ = X_WM;
  footprint_ = Eigen::AlignedBox3d();
  for (std::size_t b = 0; b < model_boxes.size(); ++b) {
    const TimberBeam& beam = model_.beams[b];
    Beam out;
    out.guid = beam.id;
    out.object = beam.name + "-" + beam.id.substr(0, 8);
    std::replace(out.object.begin(), out.object.end(), '/', '_');
    out.label = "beam '" + beam.name + "' (" + beam.id + ")";
    out.box = model_boxes[b];
    out.box.X = X_WM * model_boxes[b].X;
    footprint_.extend(out.box.bounds());
    beams_.push_back(out);
    objects_.push_back({out.object, out.box, boxBvh(out.box, out.object)});
  }
  const double lowest = footprint_.min().z();
  if (lowest > 0.05) {
    Box table;
    // Inset from the footprint's edges, by at most a quarter of its width on each side.
    const Vector3d extent = footprint_.sizes();
    const Vector3d inset(std::min(cell_.table_inset_m, 0.25 * extent.x()),
                         std::min(cell_.table_inset_m, 0.25 * extent.y()), 0.0);
    const Vector3d lo = footprint_.min() + inset;
    const Vector3d hi = footprint_.max() - inset;
    table.X.translation() =
        Vector3d(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), 0.5 * lowest);
    table.half = Vector3d(0.5 * (hi.x() - lo.x()), 0.5 * (hi.y() - lo.y()), 0.5 * lowest);
    objects_.push_back({"table", table, boxBvh(table, "table")});
  }
}

// A beam goes in when it stands on the table (or the floor) or is joined to a beam that is in,
// what it rests on (the beams it is joined to below it) is in, and its way down is free. Of
// those, the first in the model's order for which every beam it butts into (its end on that
// beam's face), unless above it, is in already: a joist after both the beams it spans, a ceiling
// after the wall plates. Where none is (beams butting into each other in a ring at one level),
// the first in the model's order.
std::vector<std::size_t> Builder::order() {
  const std::size_t n = beams_.size();
  const double ground = footprint_.min().z();
  std::vector<std::vector<std::size_t>> joined(n), butts_into(n);
  for (const TimberJoint& joint : model_.joints) {
    joined[joint.first].push_back(joint.second);
    joined[joint.second].push_back(joint.first);
  }
  for (const Butt& butt : butts_) {
    if (!butt.lap) butts_into[butt.butting].push_back(butt.into);
  }
  struct State {
    bool can = false;    // it may go in now
    bool ready = false;  // and everything it butts into is in
    std::vector<Approach> ways;
    std::string why;
  };
  const auto state = [&](std::size_t b, const std::vector<bool>& in) {
    State st;
    const bool grounded = beams_[b].box.lowest() <= ground + 0.005;
    const bool held = std::any_of(joined[b].begin(), joined[b].end(), [&](std::size_t other) {
      return in[other] && overlap(beams_[b].box, beams_[other].box, -kTouch);
    });
    const bool supported = std::all_of(joined[b].begin(), joined[b].end(), [&](std::size_t other) {
      return in[other] || beams_[other].box.centre().z() >= beams_[b].box.lowest();
    });
    // Nothing still to come lies under it (the gripper reaches a beam from above).
    bool covers = false;
    const Eigen::AlignedBox3d over = beams_[b].box.bounds();
    for (std::size_t other = 0; other < n && !covers; ++other) {
      if (in[other] || other == b) continue;
      const Eigen::AlignedBox3d under = beams_[other].box.bounds();
      covers = under.max().z() <= over.min().z() + kTouch &&
               under.min().x() < over.max().x() + 0.1 && over.min().x() < under.max().x() + 0.1 &&
               under.min().y() < over.max().y() + 0.1 && over.min().y() < under.max().y() + 0.1;
    }
    const bool settled =
        !covers && std::all_of(butts_into[b].begin(), butts_into[b].end(), [&](std::size_t other) {
          return in[other] || beams_[other].box.centre().z() > beams_[b].box.centre().z() + 0.05;
        });
    std::string blocked;
    st.ways = approaches(b, in, blocked);
    st.can = (grounded || held) && supported && !st.ways.empty();
    st.ready = st.can && (grounded || settled);
    st.why = st.ways.empty()
                 ? "cannot go in: its way onto its place, from above or from a side, is blocked "
                   "by " +
                       blocked
             : !supported ? "cannot go in: a beam it rests on cannot go in before it"
                          : "cannot go in: it does not stand on the table and is not joined to a "
                            "beam that can";
    return st;
  };

  // The model's order, where every beam in turn is ready.
  approaches_.assign(n, {});
  std::vector<bool> in(n, false);
  std::vector<std::size_t> out;
  for (std::size_t b = 0; b < n; ++b) {
    State st = state(b, in);
    if (!st.ready) break;
    approaches_[b] = std::move(st.ways);
    in[b] = true;
    out.push_back(b);
  }
  if (out.size() == n) return out;

  // Else bottom up: the lowest beam that is ready (the first in the model's order of those level
  // with it); where none is (beams butting into each other in a ring at one level), the lowest
  // that may go in.
  approaches_.assign(n, {});
  in.assign(n, false);
  out.clear();
  while (out.size() < n) {
    std::optional<std::size_t> next, fallback;
    std::optional<State> chosen, fallback_state;
    std::string why;
    std::size_t why_of = n;
    for (std::size_t b = 0; b < n; ++b) {
      if (in[b]) continue;
      State st = state(b, in);
      const auto lower = [&](const std::optional<std::size_t>& than) {
        return !than || beams_[b].box.centre().z() < beams_[*than].box.centre().z() - 0.01;
      };
      if (st.ready && lower(next)) {
        next = b;
        chosen = st;
      } else if (st.can && lower(fallback)) {
        fallback = b;
        fallback_state = st;
      } else if (!st.can && why_of == n) {
        why_of = b;
        why = st.why;
      }
    }
    if (!next) {
      next = fallback;
      chosen = fallback_state;
    }
    if (!next) fail(why_of, why);
    approaches_[*next] = std::move(chosen->ways);
    in[*next] = true;
    out.push_back(*next);
  }
  return out;
}

// The ways onto its place whose start keeps kAboveMargin from the beams that are in and whose
// path meets none of them (touching is allowed: it slides along the beams it butts into):
// straight down from above first, then down beside its place and slid in along a horizontal
// world axis.
std::vector<Approach> Builder::approaches(std::size_t b, const std::vector<bool>& in,
                                          std::string& blocked) const {
  std::vector<Approach> out;
  const Box& place = beams_[b].box;
  const auto meets = [&](const Vector3d& from, const Vector3d& to, double grow) -> const Beam* {
    for (std::size_t other = 0; other < beams_.size(); ++other) {
      if (!in[other]) continue;
      Box near = beams_[other].box;
      near.half.array() += grow;
      for (int k = 0; k <= 8; ++k) {
        Box moved = place;
        moved.X.translation() += from + (to - from) * (k / 8.0);
        if (overlap(moved, near, grow > 0.0 ? 0.0 : kTouch)) return &beams_[other];
      }
    }
    return nullptr;
  };
  // Beside it on the holder's side first (its arm then need not reach past the place).
  const std::array<Vector3d, 5> sides{Vector3d::Zero(), -nailer_side_ * Vector3d::UnitX(),
                                      Vector3d::UnitY(), -Vector3d::UnitY(),
                                      nailer_side_ * Vector3d::UnitX()};
  for (const Vector3d& side : sides) {
    // Beside its place, the least lift that keeps the margin first (a shorter scripted move).
    std::vector<double> downs{lift(b)};
    if (!side.isZero() && cell_.lift_m < lift(b)) downs.insert(downs.begin(), cell_.lift_m);
    for (const double down : downs) {
      Approach a;
      a.side = side;
      a.side_m = side.isZero() ? 0.0 : kSlideM;
      a.down_m = down;
      const Beam* hit = meets(a.start(), a.start(), kAboveMargin);
      if (!hit) hit = meets(a.start(), a.lowered(), 0.0);
      if (!hit) hit = meets(a.lowered(), Vector3d::Zero(), 0.0);
      if (!hit) {
        out.push_back(a);
        break;
      }
      if (blocked.empty()) blocked = hit->label;
    }
  }
  return out;
}

std::vector<const Obstacle*> Builder::obstacles(const std::vector<bool>& in,
                                                std::size_t also) const {
  std::vector<const Obstacle*> out;
  for (std::size_t b = 0; b < beams_.size(); ++b) {
    if (in[b] || b == also) out.push_back(&objects_[b]);
  }
  for (std::size_t o = beams_.size(); o < objects_.size(); ++o) out.push_back(&objects_[o]);
  return out;
}

// Whether a joint's beams touch once cut: the butting end on the other's face (within what an
// oblique cut leaves), crossing beams overlapping in plan where they touch.
bool Builder::meets(const Butt& butt) const {
  const Box& x = beams_[butt.butting].box;
  const Box& y = beams_[butt.into].box;
  if (butt.lap) return overlap(x, y, -kTouch);
  const Vector3d o = butt.end * x.axis(0);
  const Vector3d n = facing(y, o);
  const double oblique =
      std::abs(n.dot(x.axis(1))) * x.half.y() + std::abs(n.dot(x.axis(2))) * x.half.z();
  const Vector3d local = y.X.inverse() * endPoint(x, butt.end);
  const double outside = (local.cwiseAbs() - y.half).cwiseMax(0.0).norm();
  return outside <= oblique + kTouch;
}

std::vector<Nail> Builder::nailsAt(std::size_t j, std::size_t held,
                                   const std::vector<const Obstacle*>& around,
                                   std::string& why) const {
  const TimberJoint& joint = model_.joints[j];
  const Butt& butt = butts_[j];
  const Box& x = beams_[butt.butting].box;
  const Box& y = beams_[butt.into].box;
  const int end = butt.end;
  const Vector3d o = end * x.axis(0);
  const Vector3d p_end = endPoint(x, end);
  struct Candidate {
    Vector3d p, d;
    std::size_t entry;
  };
  std::vector<Candidate> candidates;
  if (butt.lap) {
    // Crossing beams: down through the upper one at the joint.
    const Vector3d at = joint.location ? X_WM_ * *joint.location : 0.5 * (x.centre() + y.centre());
    const std::size_t upper = x.centre().z() >= y.centre().z() ? butt.butting : butt.into;
    const Box& u = beams_[upper].box;
    const Vector3d on_axis = u.centre() + u.axis(0).dot(at - u.centre()) * u.axis(0);
    const Exit exit = exitOf(u, on_axis, Vector3d::UnitZ());
    if (std::isfinite(exit.t))
      candidates.push_back({on_axis + exit.t * Vector3d::UnitZ(), -Vector3d::UnitZ(), upper});
  }
  // Through the continuous beam into the butting beam's end.
  if (const auto d = worldAxis(-o); !butt.lap && d && d->z() < 0.5) {
    const Exit exit = exitOf(y, p_end, o);
    if (std::isfinite(exit.t) && exit.t > 0.0 && exit.t < 1.0) {
      candidates.push_back({p_end + exit.t * o, *d, butt.into});
    }
  }
  // Into the butting beam's side, by its end.
  for (const Vector3d& d : {Vector3d(0, 1, 0), Vector3d(0, -1, 0), Vector3d(1, 0, 0),
                            Vector3d(-1, 0, 0), Vector3d(0, 0, -1)}) {
    if (butt.lap || std::abs(d.dot(x.axis(0))) > kAxisTolerance) continue;
    for (const double back : {0.07, 0.10, 0.14}) {
      if (back > x.half.x()) continue;
      candidates.push_back({p_end - back * o - x.extentAlong(d) * d, d, butt.butting});
    }
  }
  why = candidates.empty() ? "no nail along a world axis reaches it" : "";
  // Every nail the gun reaches with its arm's room behind it free, the roomiest first (its gun
  // farthest from everything at the staging and stand-off poses).
  std::vector<std::pair<double, Nail>> found;
  for (const Candidate& c : candidates) {
    // A gun standing on the holder's side of its nail waits until the holder has gone.
    const bool holders_side = c.d.x() * nailer_side_ > 0.5;
    std::vector<Vector3d> tool_x;
    if (c.d.z() < -0.5) {
      tool_x = {Vector3d::UnitX(), Vector3d::UnitY()};
    } else {
      tool_x = {Vector3d::UnitZ(), Vector3d::UnitZ().cross(c.d)};
    }
    std::vector<const Obstacle*> others;
    for (const Obstacle* ob : around) {
      if (ob != &objects_[c.entry]) others.push_back(ob);
    }
    // Staged above the stand-off, or back along the nail, or both.
    std::vector<std::vector<Vector3d>> stagings{{-cell_.staging_m * Vector3d::UnitZ()}};
    if (c.d.z() > -0.5) {
      stagings.push_back({cell_.staging_m * c.d});
      stagings.push_back({-cell_.staging_m * Vector3d::UnitZ(), cell_.staging_m * c.d});
    }
    for (const Vector3d& tx : tool_x) {
      for (const std::vector<Vector3d>& moves : stagings) {
        Nail nail{joint.id, objects_[c.entry].id, pose(rotationZX(c.d, tx), c.p), c.d, moves};
        const Isometry3d X_back = nail.standOff(cell_.nail_back_m);
        const Isometry3d X_stage = nail.staging(cell_.nail_back_m);
        const Obstacle* hit = toolHits(nailer_, X_stage, around, kPlannedMargin);
        // The held beam is a carried object there, on spheres of its own.
        if (!hit) hit = toolHits(nailer_, X_stage, {&objects_[held]}, kPlannedMarginHeld);
        if (!hit && moves.size() > 1) {
          Isometry3d X_between = X_stage;
          X_between.translation() += moves.front();
          hit = toolHits(nailer_, X_between, around, kToolMargin);
        }
        if (!hit) hit = toolHits(nailer_, X_back, around, kToolMargin);
        for (int k = 1; k <= 4 && !hit; ++k) {
          Isometry3d X = X_back;
          X.translation() += cell_.nail_back_m * k / 4.0 * c.d;
          hit = toolHits(nailer_, X, others, kToolMargin);
        }
        if (!hit) hit = armHits(nailer_, X_back, around);
        if (!hit) hit = armHits(nailer_, X_stage, around);
        if (hit) {
          if (why.empty()) why = "the nail gun meets '" + hit->id + "' at every nail tried";
          continue;
        }
        const double room =
            std::min(toolRoom(nailer_, X_stage, around), toolRoom(nailer_, X_back, others));
        nail.after_release = holders_side;
        found.emplace_back(room - (holders_side ? 1.0 : 0.0), std::move(nail));
      }
    }
  }
  std::stable_sort(found.begin(), found.end(),
                   [](const auto& l, const auto& r) { return l.first > r.first; });
  std::vector<Nail> out;
  for (auto& [room, nail] : found) out.push_back(std::move(nail));
  return out;
}

std::optional<Grasp> Builder::grasp(std::size_t b, const std::vector<std::vector<Nail>>& options,
                                    const std::vector<const Obstacle*>& in, std::string& why,
                                    std::vector<Nail>& nails) const {
  const Box& box = beams_[b].box;
  why.clear();
  for (const Vector3d& a : {Vector3d(0, 0, -1), Vector3d(1, 0, 0), Vector3d(0, -1, 0),
                            Vector3d(0, 1, 0), Vector3d(-1, 0, 0)}) {
    // The gripper stands on the holder's side of the beam, never on the nailer's.
    if (a.x() * nailer_side_ < -0.5) continue;
    const Vector3d a_B = box.X.linear().transpose() * a;
    int across = -1;
    if (std::abs(std::abs(a_B.y()) - 1.0) < kAxisTolerance) across = 2;
    if (std::abs(std::abs(a_B.z()) - 1.0) < kAxisTolerance) across = 1;
    if (across < 0) continue;
    const double side = 2.0 * box.half[across];
    if (side > cell_.jaw_opening_m + 1e-9) {
      if (why.empty()) {
        why = "is " + text(side) + " m across the side the gripper would take from " +
              (a.z() < 0 ? std::string("above") : std::string("the side")) + ", wider than its " +
              text(cell_.jaw_opening_m) + " m opening";
      }
      continue;
    }
    // Tool x across the jaws, pointing up (or +x, +y) in the world.
    Vector3d x_B = Vector3d::Unit(across);
    const Vector3d x_W = box.X.linear() * x_B;
    const int big = x_W.cwiseAbs().maxCoeff() == std::abs(x_W.z()) ? 2
                    : std::abs(x_W.y()) >= std::abs(x_W.x())       ? 1
                                                                   : 0;
    if (x_W[big] < 0) x_B = -x_B;
    const double release = box.extentAlong(a) + 0.13;
    const double tip = holder_.mesh ? holder_.mesh->localBounds().max().z() : 0.0;
    std::vector<double> offsets{0.0};
    for (int k = 1; k <= 9; ++k) {  // every 5 % of the length, up to 45 % from the centre
      offsets.push_back(0.05 * k * 2.0 * box.half.x());
      offsets.push_back(-0.05 * k * 2.0 * box.half.x());
    }
    // Farthest from the nails first.
    // Far from the nails.
    auto distance = [&](double s) {
      double nearest = std::numeric_limits<double>::infinity();
      const Vector3d p = box.centre() + s * box.axis(0);
      for (const std::vector<Nail>& joint : options) {
        nearest = std::min(nearest, (joint.front().X_WT.translation() - p).norm());
      }
      return nearest;
    };
    std::stable_sort(offsets.begin(), offsets.end(),
                     [&](double l, double r) { return distance(l) > distance(r); });
    for (const Approach& way : approaches_[b]) {
      for (const double s : offsets) {
        Grasp g;
        g.way = way;
        // The TCP on the beam's axis, or back from it so that the jaws' tips stay kTipRoom
        // short of the beam's far side (what it lies or rests on).
        const double back = std::max(0.0, tip + kTipRoom - box.extentAlong(a));
        g.X_BT = pose(rotationZX(a_B, x_B), Vector3d(s, 0, 0) - back * a_B);
        g.away = -a;
        g.release_m = std::min(release, 0.5);
        g.touches = side > cell_.jaw_opening_m - 0.005;
        const Isometry3d X_place = box.X * g.X_BT;
        Isometry3d X_above = X_place;
        X_above.translation() += way.start();
        Isometry3d X_lowered = X_place;
        X_lowered.translation() += way.lowered();
        Isometry3d X_off = X_place;
        X_off.translation() += g.release_m * g.away;
        std::vector<const Obstacle*> with_beam = in;
        with_beam.push_back(&objects_[b]);
        const Obstacle* hit = toolHits(holder_, X_place, in, kToolMargin);
        if (!hit) hit = toolHits(holder_, X_above, in, kPlannedMargin);
        if (!hit) hit = toolHits(holder_, X_lowered, in, kToolMargin);
        if (!hit) hit = toolHits(holder_, X_off, with_beam, kToolMargin);
        if (!hit) hit = armHits(holder_, X_place, in);
        if (!hit) hit = armHits(holder_, X_above, in);
        if (hit) {
          why = "cannot be held clear of '" + hit->id + "' from any side the gripper takes";
          continue;
        }
        const auto clear = [&](const Nail& nail) {
          return !toolsMeet(holder_, X_place, nailer_, nail.X_WT, kToolsApart) &&
                 !toolsMeet(holder_, X_place, nailer_, nail.standOff(cell_.nail_back_m),
                            kToolsApart) &&
                 !toolsMeet(holder_, X_place, nailer_, nail.staging(cell_.nail_back_m),
                            kToolsApartPlanned);
        };
        nails.clear();
        bool meets_gun = false;
        for (const std::vector<Nail>& joint : options) {
          // A nail on the holder's side of its grip waits until it has let go and moved off
          // (the bridges cannot pass); the others are driven while it holds the beam.
          const auto behind = [&](const Nail& nail) {
            return nail.after_release ||
                   (nail.X_WT.translation().x() - X_place.translation().x()) * nailer_side_ <
                       -kBehindM;
          };
          const auto it = std::find_if(joint.begin(), joint.end(), [&](const Nail& nail) {
            return behind(nail) || clear(nail);
          });
          if (it == joint.end()) {
            meets_gun = true;
            break;
          }
          nails.push_back(*it);
          nails.back().after_release = behind(*it);
        }
        if (meets_gun) {
          why = "cannot be held where the nail gun keeps clear of the gripper at its nails";
          continue;
        }
        return g;
      }
    }
  }
  if (why.empty()) why = "has no side whose normal is a world axis for the gripper to take";
  return std::nullopt;
}

// The beam on the rack: along world x, the gripper's side up, its near side at y_near.
Isometry3d Builder::rackPose(std::size_t b, const Grasp& grasp, double y_near) const {
  const Box& box = beams_[b].box;
  const Vector3d a_B = grasp.X_BT.linear().col(2);
  Matrix3d source, target;
  source << Vector3d::UnitX(), a_B, Vector3d::UnitX().cross(a_B);
  target << Vector3d::UnitX(), -Vector3d::UnitZ(), Vector3d::UnitX().cross(-Vector3d::UnitZ());
  Box on_rack = box;
  on_rack.X.linear() = target * source.transpose();
  const double half_y = on_rack.extentAlong(Vector3d::UnitY());
  const double half_z = on_rack.extentAlong(Vector3d::UnitZ());
  on_rack.X.translation() = Vector3d(cell_.rack_xy.x(), y_near + half_y, cell_.rack_top_m + half_z);
  return on_rack.X;
}

Eigen::VectorXd Builder::startConfiguration(double first_slot_y) const {
  if (cell_.start.size() != 0) return cell_.start;
  Eigen::VectorXd q = 0.5 * (robot_.lowerLimits() + robot_.upperLimits());
  const auto set = [&](const ToolGeometry& tool, const std::string& group, const Vector3d& at) {
    for (int k = 0; k < 3; ++k) {
      const int i = tool.gantry[static_cast<std::size_t>(k)];
      q[i] = at[k] * tool.gantry_sign[static_cast<std::size_t>(k)];
    }
    // bar_lab's tools-down pose for a six-axis arm (joints 2, 3 and 5).
    const std::array<double, 6> down{0.0, 0.3, -0.4, 0.0, -1.4708, 0.0};
    int r = 0;
    for (const int i : robot_.findGroup(group)->q_indices) {
      if (robot_.actuatedJoint(i).type == robot::JointType::kRevolute && r < 6) {
        q[i] = down[static_cast<std::size_t>(r++)];
      }
    }
  };
  set(holder_, cell_.holder, Vector3d(cell_.rack_xy.x(), first_slot_y, 1.0));
  set(nailer_, cell_.nailer, Vector3d(footprint_.max().x() + 1.6, footprint_.center().y(), 1.0));
  return q.cwiseMax(robot_.lowerLimits()).cwiseMin(robot_.upperLimits());
}

json frameValue(const Isometry3d& X) {
  return {{"dtype", "compas.geometry/Frame"}, {"data", frameJson(X)}};
}

json boxObject(const std::string& id, const Box& box) {
  return {{"id", id},
          {"mesh",
           {{"dtype", "compas.geometry/Box"},
            {"data",
             {{"frame", frameValue(Isometry3d::Identity())},
              {"xsize", 2.0 * box.half.x()},
              {"ysize", 2.0 * box.half.y()},
              {"zsize", 2.0 * box.half.z()}}}}},
          {"frame", frameValue(box.X)}};
}

json scripted(const robot::RobotModel& robot, const std::string& group, const ToolGeometry& tool,
              const Vector3d& move) {
  const auto axis = worldAxis(move.normalized());
  const int k = axis->x() != 0 ? 0 : axis->y() != 0 ? 1 : 2;
  const int q = tool.gantry[static_cast<std::size_t>(k)];
  return {{"group", group},
          {"joint", robot.actuatedJoint(q).name},
          {"delta", move[k] * tool.gantry_sign[static_cast<std::size_t>(k)]}};
}

TimberAssembly Builder::build(const std::string& robot_id) {
  if (cell_.start.size() == static_cast<Eigen::Index>(robot_.dof())) {
    const double holder_x = cell_.start[holder_.gantry[0]] * holder_.gantry_sign[0];
    const double nailer_x = cell_.start[nailer_.gantry[0]] * nailer_.gantry_sign[0];
    nailer_side_ = nailer_x >= holder_x ? 1.0 : -1.0;
  }
  const std::vector<std::size_t> sequence = order();
  std::vector<bool> in(beams_.size(), false);
  std::vector<Member> members;
  for (const std::size_t b : sequence) {
    Member m;
    m.beam = b;
    const std::vector<const Obstacle*> around = obstacles(in, b);
    std::vector<std::vector<Nail>> nail_options;  // per joint nailed in this step
    for (std::size_t j = 0; j < model_.joints.size(); ++j) {
      const TimberJoint& joint = model_.joints[j];
      const std::size_t other = joint.first == b ? joint.second : joint.first;
      if ((joint.first != b && joint.second != b) || !in[other]) continue;
      if (!meets(butts_[j])) {
        warnings_.push_back("joint '" + joint.id + "' (" + joint.kind + ") of " + beams_[b].label +
                            " and " + beams_[other].label +
                            " is not nailed: the beams do not touch once cut back at their other "
                            "joints");
        continue;
      }
      std::string why;
      std::vector<Nail> options = nailsAt(j, b, around, why);
      if (options.empty()) {
        fail(b, "cannot be nailed at joint '" + joint.id + "' (" + joint.kind + " with " +
                    beams_[other].label + "): " + why);
      }
      nail_options.push_back(std::move(options));
    }
    // What it touches at its place (and slides along on the way there).
    for (std::size_t other = 0; other < beams_.size(); ++other) {
      if (in[other] && overlap(beams_[b].box, beams_[other].box, -kTouch)) {
        m.rests_on.push_back(beams_[other].object);
      }
    }
    if (beams_[b].box.lowest() <= footprint_.min().z() + 0.005 && objects_.size() > beams_.size()) {
      m.rests_on.push_back("table");
    }
    std::string why;
    const std::optional<Grasp> grasp =
        this->grasp(b, nail_options, obstacles(in, beams_.size()), why, m.nails);
    if (!grasp) fail(b, why);
    m.grasp = *grasp;
    members.push_back(std::move(m));
    in[b] = true;
  }

  // The rack, in the order the beams go in.
  std::vector<Isometry3d> on_rack(beams_.size());
  double y = cell_.rack_xy.y();
  double longest = 0.0;
  for (const Member& m : members) {
    on_rack[m.beam] = rackPose(m.beam, m.grasp, y);
    Box b = beams_[m.beam].box;
    b.X = on_rack[m.beam];
    y += 2.0 * b.extentAlong(Vector3d::UnitY()) + cell_.rack_gap_m;
    longest = std::max(longest, 2.0 * b.half.x());
  }
  Box rack;
  rack.half =
      Vector3d(0.5 * longest + 0.1, 0.5 * (y - cell_.rack_xy.y()) + 0.05, 0.5 * cell_.rack_top_m);
  rack.X.translation() =
      Vector3d(cell_.rack_xy.x(), 0.5 * (y + cell_.rack_xy.y()) - 0.5 * cell_.rack_gap_m,
               0.5 * cell_.rack_top_m);
  const double first_y =
      members.empty() ? cell_.rack_xy.y() : on_rack[members.front().beam].translation().y();
  const Eigen::VectorXd start = startConfiguration(first_y);

  json objects = json::array();
  Eigen::AlignedBox3d all = footprint_;
  for (std::size_t o = beams_.size(); o < objects_.size(); ++o) {
    objects.push_back(boxObject(objects_[o].id, objects_[o].box));
  }
  objects.push_back(boxObject("rack", rack));
  all.extend(rack.bounds());
  for (const Member& m : members) {
    Box b = beams_[m.beam].box;
    b.X = on_rack[m.beam];
    objects.push_back(boxObject(beams_[m.beam].object, b));
  }

  const std::string holder_link = robot_.links()[holder_.tool->link].name;
  std::vector<double> nailer_start;
  for (const int i : robot_.findGroup(cell_.nailer)->q_indices) nailer_start.push_back(start[i]);
  json steps = json::array();
  // The nailer's maneuvers for a member's nails driven while it is held (or after it is let go),
  // then back to where it parks.
  const auto drive = [&](const Member& m, bool after_release, json& maneuvers) {
    const std::string& id = beams_[m.beam].object;
    bool any = false;
    for (const Nail& nail : m.nails) {
      if (nail.after_release != after_release) continue;
      any = true;
      const std::string n = nail.joint.substr(0, 8);
      maneuvers.push_back(
          {{"name", "to nail " + n + " of " + id},
           {"goal", {{cell_.nailer, {{"frame", frameValue(nail.staging(cell_.nail_back_m))}}}}}});
      for (const Vector3d& move : nail.in_moves) {
        maneuvers.push_back({{"name", "close in to nail " + n},
                             {"scripted", scripted(robot_, cell_.nailer, nailer_, move)}});
      }
      maneuvers.push_back(
          {{"name", "nail " + n + " approach"},
           {"scripted", scripted(robot_, cell_.nailer, nailer_, cell_.nail_back_m * nail.d)},
           {"allow_contact", {nail.entry}}});
      maneuvers.push_back(
          {{"name", "nail " + n + " withdraw"},
           {"scripted", scripted(robot_, cell_.nailer, nailer_, -cell_.nail_back_m * nail.d)},
           {"allow_contact", {nail.entry}}});
      for (auto move = nail.in_moves.rbegin(); move != nail.in_moves.rend(); ++move) {
        maneuvers.push_back({{"name", "back from nail " + n},
                             {"scripted", scripted(robot_, cell_.nailer, nailer_, -*move)}});
      }
    }
    if (any) {
      maneuvers.push_back(
          {{"name", "park " + cell_.nailer},
           {"goal", {{cell_.nailer, {{"configuration", {{"joint_values", nailer_start}}}}}}}});
    }
  };
  const auto release = [&](const Member& m) {
    return json{
        {"name", "release " + beams_[m.beam].object},
        {"scripted", scripted(robot_, cell_.holder, holder_, m.grasp.release_m * m.grasp.away)},
        {"allow_contact", {beams_[m.beam].object}}};
  };
  const Member* previous = nullptr;
  for (const Member& m : members) {
    const Beam& beam = beams_[m.beam];
    const std::string& id = beam.object;
    json maneuvers = json::array();
    if (previous != nullptr) maneuvers.push_back(release(*previous));
    Isometry3d X_above = on_rack[m.beam] * m.grasp.X_BT;
    Box on_rack_box = beam.box;
    on_rack_box.X = on_rack[m.beam];
    const double up =
        std::min(0.5, std::max(cell_.lift_m, 2.0 * on_rack_box.extentAlong(Vector3d::UnitZ()) +
                                                 cell_.clearance_m));
    X_above.translation().z() += up;
    maneuvers.push_back(
        {{"name", "reach " + id}, {"goal", {{cell_.holder, {{"frame", frameValue(X_above)}}}}}});
    if (previous != nullptr) drive(*previous, true, maneuvers);
    json descend = {{"name", "descend to " + id},
                    {"scripted", scripted(robot_, cell_.holder, holder_, -up * Vector3d::UnitZ())}};
    if (m.grasp.touches) descend["allow_contact"] = {id};
    maneuvers.push_back(descend);
    maneuvers.push_back(
        {{"name", "lift " + id},
         {"pick", {{"object", id}, {"link", holder_link}}},
         {"scripted", scripted(robot_, cell_.holder, holder_, up * Vector3d::UnitZ())},
         {"allow_contact", {"rack"}}});
    const Approach& way = m.grasp.way;
    Isometry3d X_over = beam.box.X * m.grasp.X_BT;
    X_over.translation() += way.start();
    json carry_goal = {{"frame", frameValue(X_over)}};
    if (std::any_of(m.nails.begin(), m.nails.end(),
                    [](const Nail& nail) { return !nail.after_release; })) {
      // The holder's bridge keeps to its side of every nail, leaving the nailer's bridge room.
      double reach = nailer_side_ > 0 ? std::numeric_limits<double>::infinity()
                                      : -std::numeric_limits<double>::infinity();
      for (const Nail& nail : m.nails) {
        if (nail.after_release) continue;
        for (const Isometry3d& X : {nail.X_WT, nail.staging(cell_.nail_back_m)}) {
          reach = nailer_side_ > 0 ? std::min(reach, X.translation().x())
                                   : std::max(reach, X.translation().x());
        }
      }
      // ... and within kHolderReach of its grip, so that its arm does not stretch out over the
      // beams in.
      const double near = reach - nailer_side_ * kRailRoom;
      const double far = X_over.translation().x() - nailer_side_ * kHolderReach;
      const int q = holder_.gantry[0];
      const robot::JointLimits& limits = robot_.actuatedJoint(q).limits;
      const double sign = holder_.gantry_sign[0];
      double lo = std::min(near * sign, far * sign), hi = std::max(near * sign, far * sign);
      if ((near - far) * nailer_side_ < 0.0) {  // the grip is too far from the nails for both
        lo = nailer_side_ * sign > 0 ? limits.lower : near * sign;
        hi = nailer_side_ * sign > 0 ? near * sign : limits.upper;
      }
      lo = std::max(lo, limits.lower);
      hi = std::min(hi, limits.upper);
      if (lo < hi) {
        carry_goal["joint_ranges"] = {{robot_.actuatedJoint(q).name, std::vector<double>{lo, hi}}};
      }
    }
    maneuvers.push_back({{"name", "carry " + id}, {"goal", {{cell_.holder, carry_goal}}}});
    json lower = {
        {"name", "lower " + id},
        {"scripted", scripted(robot_, cell_.holder, holder_, -way.down_m * Vector3d::UnitZ())}};
    if (way.side_m > 0.0) {
      maneuvers.push_back(lower);
      lower = {{"name", "slide in " + id},
               {"scripted", scripted(robot_, cell_.holder, holder_, -way.lowered())}};
    }
    if (!m.rests_on.empty()) lower["allow_contact"] = m.rests_on;
    maneuvers.push_back(lower);
    drive(m, false, maneuvers);
    steps.push_back({{"name", beam.label.substr(5)}, {"maneuvers", maneuvers}, {"place", {id}}});
    previous = &m;
  }
  if (previous != nullptr) {
    json maneuvers = json::array({release(*previous)});
    std::vector<double> holder_start;
    for (const int i : robot_.findGroup(cell_.holder)->q_indices) holder_start.push_back(start[i]);
    maneuvers.push_back(
        {{"name", "park " + cell_.holder},
         {"goal", {{cell_.holder, {{"configuration", {{"joint_values", holder_start}}}}}}}});
    drive(*previous, true, maneuvers);
    steps.push_back({{"name", "clear"}, {"maneuvers", maneuvers}});
  }

  const double margin = 0.4;
  json field = {{"cell_m", cell_.field_cell_m},
                {"min", {all.min().x() - margin, all.min().y() - margin, 0.0}},
                {"max", {all.max().x() + margin, all.max().y() + margin, all.max().z() + 0.6}}};
  TimberAssembly out;
  out.warnings = warnings_;
  for (const Member& m : members) {
    out.placements.push_back({beams_[m.beam].guid, beams_[m.beam].object, beams_[m.beam].box.X,
                              2.0 * beams_[m.beam].box.half});
    out.order.push_back(beams_[m.beam].guid);
    out.nails += m.nails.size();
  }
  out.assembly = {
      {"robot", robot_id},
      {"units", "m"},
      {"objects", objects},
      {"field", field},
      {"start", {{"joint_values", std::vector<double>(start.data(), start.data() + start.size())}}},
      {"options",
       {{"clearance_m", cell_.clearance_m},
        {"speed_scale", cell_.speed_scale},
        {"time_limit_s", cell_.time_limit_s},
        {"seed", cell_.seed},
        {"cable_contact_fails", false}}},
      {"steps", steps}};
  return out;
}

}  // namespace

TimberAssembly timberAssembly(const TimberModel& model, const robot::RobotModel& robot,
                              const std::string& robot_id, const TimberCell& cell,
                              const std::string& cell_path) {
  return Builder(model, robot, cell, model.elements_path, cell_path).build(robot_id);
}

}  // namespace cast::api
