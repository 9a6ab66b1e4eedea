#include "cast/api/trajectory_formats.hpp"

#include "cast/api/api_error.hpp"
#include "cast/api/frame_json.hpp"
#include "cast/api/robot_json.hpp"
#include "cast/robot/kinematics.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace cast::api {
namespace {

using json = nlohmann::json;

// The shortest text that reads back to the same double.
std::string numberText(double x) {
  std::array<char, 32> buffer{};
  const auto [end, error] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), x);
  if (error != std::errc()) throw std::logic_error("numberText: buffer too small");
  return std::string(buffer.data(), end);
}

// compas_robots Joint type constants.
int compasJointType(robot::JointType type) {
  return type == robot::JointType::kPrismatic ? 2 : 0;  // PRISMATIC = 2, REVOLUTE = 0
}

json timeJson(double t) {
  const double secs = std::floor(t);
  return {{"secs", static_cast<long long>(secs)},
          {"nsecs", static_cast<long long>(std::llround((t - secs) * 1e9))}};
}

// The body shared by both compas envelopes, its points made as they are written.
// `compas1`: compas 1.x's value, with "attached_collision_meshes".
StreamedJson jointTrajectoryData(const robot::RobotModel& model,
                                 std::shared_ptr<const planning::TimedTrajectory> trajectory,
                                 double planning_time_s, bool compas1) {
  auto names = std::make_shared<json>(json::array());
  auto types = std::make_shared<json>(json::array());
  for (int i = 0; i < model.dof(); ++i) {
    names->push_back(model.actuatedJoint(i).name);
    types->push_back(compasJointType(model.actuatedJoint(i).type));
  }
  json start = json::object();
  if (!trajectory->samples.empty()) {
    start = {{"joint_values", jointVectorJson(trajectory->samples.front().q)},
             {"joint_types", *types},
             {"joint_names", *names}};
  }
  json frame = {{"points", json::array()},
                {"joint_names", *names},
                {"start_configuration", std::move(start)},
                {"fraction", 1.0},
                {"planning_time", planning_time_s},
                {"attributes", json::object()}};
  if (compas1) frame["attached_collision_meshes"] = json::array();
  StreamedJson data(std::move(frame));
  const std::size_t size = trajectory->samples.size();
  data.array("/points", size, [trajectory, names, types](std::size_t i) {
    const planning::TimedSample& s = trajectory->samples[i];
    return json{{"joint_values", jointVectorJson(s.q)},
                {"joint_types", *types},
                {"joint_names", *names},
                {"velocities", jointVectorJson(s.qd)},
                {"accelerations", jointVectorJson(s.qdd)},
                {"effort", json::array()},
                {"time_from_start", timeJson(s.t)}};
  });
  return data;
}

// A trajectory the caller keeps alive while the value is built.
std::shared_ptr<const planning::TimedTrajectory> borrowed(
    const planning::TimedTrajectory& trajectory) {
  return {std::shared_ptr<const planning::TimedTrajectory>(), &trajectory};
}

// Samples of `dof` values each (q, qd and qdd) at strictly increasing times, at least one.
void checkSamples(const planning::TimedTrajectory& trajectory, Eigen::Index dof,
                  const std::string& what) {
  const std::vector<planning::TimedSample>& samples = trajectory.samples;
  if (samples.empty()) throw std::invalid_argument(what + ": no samples");
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const planning::TimedSample& s = samples[k];
    if (s.q.size() != dof || s.qd.size() != dof || s.qdd.size() != dof) {
      throw std::invalid_argument(what + ": expected samples of " + std::to_string(dof) +
                                  " joint values, got " + std::to_string(s.q.size()));
    }
    if (k > 0 && !(s.t > samples[k - 1].t)) {
      throw std::invalid_argument(what + ": sample times must strictly increase");
    }
  }
}

bool endsWith(std::string_view text, std::string_view suffix) {
  return text.size() >= suffix.size() && text.substr(text.size() - suffix.size()) == suffix;
}

// One group as an ABB arm on a three-axis gantry: stacked indices in RRC's order.
struct RrcGroup {
  std::string name;
  std::string robot_namespace;
  std::array<int, 3> ext_axes{};  // EA_X, EA_Y, EA_Z
  std::array<int, 6> joints{};    // joint_1 .. joint_6
  const robot::Tool* tool = nullptr;
};

[[noreturn]] void rrcDoesNotFit(const std::string& group, const std::string& why) {
  throw ApiError(ErrorCode::kInvalidRequest, "/query/format",
                 "the rrc format needs every group to be 3 prismatic gantry axes (*_EA_X, *_EA_Y, "
                 "*_EA_Z) and 6 revolute joints (*_1 .. *_6) with a tool; group '" +
                     group + "' " + why);
}

RrcGroup rrcGroup(const robot::RobotModel& model, const robot::Group& group, std::size_t index) {
  RrcGroup out;
  out.name = group.name;
  out.robot_namespace = "rob" + std::to_string(index + 1);
  std::array<bool, 9> seen{};
  for (const int qi : group.q_indices) {
    const robot::Joint& joint = model.actuatedJoint(qi);
    int slot = -1;
    if (joint.type == robot::JointType::kPrismatic) {
      static constexpr std::array<std::string_view, 3> kAxes = {"_EA_X", "_EA_Y", "_EA_Z"};
      for (int k = 0; k < 3; ++k) {
        if (endsWith(joint.name, kAxes[static_cast<std::size_t>(k)])) slot = k;
      }
      if (slot >= 0) out.ext_axes[static_cast<std::size_t>(slot)] = qi;
    } else if (joint.type == robot::JointType::kRevolute) {
      const std::string& name = joint.name;
      const std::size_t n = name.size();
      if (n >= 2 && name[n - 2] == '_' && name[n - 1] >= '1' && name[n - 1] <= '6') {
        slot = 3 + (name[n - 1] - '1');
        out.joints[static_cast<std::size_t>(name[n - 1] - '1')] = qi;
      }
    }
    if (slot < 0) rrcDoesNotFit(group.name, "has joint '" + joint.name + "'");
    if (seen[static_cast<std::size_t>(slot)]) {
      rrcDoesNotFit(group.name, "has two joints like '" + joint.name + "'");
    }
    seen[static_cast<std::size_t>(slot)] = true;
  }
  if (!std::all_of(seen.begin(), seen.end(), [](bool b) { return b; })) {
    rrcDoesNotFit(group.name, "has " + std::to_string(group.q_indices.size()) + " joints");
  }
  out.tool = model.findToolOfGroup(group.name);
  if (out.tool == nullptr) rrcDoesNotFit(group.name, "has no tool");
  return out;
}

// To the nearest multiple of 1 / scale, never "-0".
double roundTo(double x, double scale) {
  const double r = std::round(x * scale) / scale;
  return r == 0.0 ? 0.0 : r;
}

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kStillTolerance = 1e-6;  // rad or m
constexpr double kMinSpeedMmS = 1.0;

json moveToJoints(const RrcGroup& group, const Eigen::VectorXd& q, double speed_mm_s,
                  const std::string& zone) {
  json joints = json::array();
  for (const int qi : group.joints) joints.push_back(roundTo(q[qi] * kRadToDeg, 1e4));
  json ext_axes = json::array();
  for (const int qi : group.ext_axes) ext_axes.push_back(roundTo(q[qi] * 1000.0, 1e2));
  return {{"instruction", "MoveToJoints"},
          {"joints", std::move(joints)},
          {"ext_axes", std::move(ext_axes)},
          {"speed", speed_mm_s},
          {"zone", zone}};
}

// Up to 0.1 mm/s (a hair of tolerance keeps 250.0000001 at 250), at least kMinSpeedMmS.
double instructionSpeed(double speed_m_s) {
  const double tenths = std::ceil(speed_m_s * 1e4 - 1e-6);
  return std::max(kMinSpeedMmS, tenths / 10.0);
}

bool knownZone(const std::string& zone) {
  static const std::array<const char*, 15> kZones = {"FINE", "Z0",  "Z1",   "Z5",   "Z10",
                                                     "Z15",  "Z20", "Z30",  "Z40",  "Z50",
                                                     "Z60",  "Z80", "Z100", "Z150", "Z200"};
  return std::any_of(kZones.begin(), kZones.end(), [&](const char* z) { return zone == z; });
}

// RFC 4180: a field with a comma, a quote or a line break is quoted, quotes doubled.
std::string csvField(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"') out.push_back('"');
    out.push_back(c);
  }
  out.push_back('"');
  return out;
}

}  // namespace

TrajectoryFormat trajectoryFormatFromString(std::string_view text, const std::string& path) {
  if (text == "compas_fab") return TrajectoryFormat::kCompasFab;
  if (text == "compas_fab_0.28" || text == "compas_fab1") return TrajectoryFormat::kCompasFab028;
  if (text == "rrc") return TrajectoryFormat::kRrc;
  if (text == "csv") return TrajectoryFormat::kCsv;
  constexpr std::size_t kEcho = 64;
  const std::string echo =
      text.size() > kEcho ? std::string(text.substr(0, kEcho)) + "..." : std::string(text);
  throw ApiError(ErrorCode::kInvalidRequest, path,
                 "expected one of compas_fab, compas_fab_0.28, rrc, csv, got '" + echo + "'");
}

namespace {

// The sample at time t of the interval from a to b (see resampleTrajectory).
planning::TimedSample sampleBetween(const planning::TimedSample& a, const planning::TimedSample& b,
                                    double t) {
  const Eigen::Index dof = a.q.size();
  Eigen::VectorXd x_a(2 * dof), x_b(2 * dof);
  x_a << a.q, a.qd;
  x_b << b.q, b.qd;
  const double dt = b.t - a.t;
  const double tau = std::clamp(t - a.t, 0.0, dt);
  planning::TimedSample s;
  s.t = t;
  planning::hermite(x_a, x_b, dt, tau, &s.q, &s.qd, nullptr);
  const double w = tau / dt;
  s.qdd = (1.0 - w) * a.qdd + w * b.qdd;
  return s;
}

}  // namespace

planning::TimedTrajectory trajectoryWindow(const planning::TimedTrajectory& trajectory,
                                           double from_s, double to_s) {
  const std::vector<planning::TimedSample>& in = trajectory.samples;
  if (in.empty()) throw std::invalid_argument("trajectoryWindow: no samples");
  checkSamples(trajectory, in.front().q.size(), "trajectoryWindow");
  if (!std::isfinite(from_s) || from_s < in.front().t || from_s >= in.back().t) {
    throw ApiError(ErrorCode::kInvalidRequest, "/query/from_s",
                   "expected a time in [" + numberText(in.front().t) + ", " +
                       numberText(in.back().t) + ") s, got " + numberText(from_s));
  }
  if (!std::isfinite(to_s) || to_s <= from_s) {
    throw ApiError(
        ErrorCode::kInvalidRequest, "/query/to_s",
        "expected a time after from_s (" + numberText(from_s) + " s), got " + numberText(to_s));
  }
  to_s = std::min(to_s, in.back().t);
  planning::TimedTrajectory out = trajectory;
  out.samples.clear();
  for (std::size_t k = 0; k + 1 < in.size(); ++k) {
    const planning::TimedSample& a = in[k];
    const planning::TimedSample& b = in[k + 1];
    if (b.t <= from_s || a.t >= to_s) continue;
    if (out.samples.empty()) out.samples.push_back(a.t == from_s ? a : sampleBetween(a, b, from_s));
    out.samples.push_back(b.t <= to_s ? b : sampleBetween(a, b, to_s));
  }
  return out;
}

std::vector<double> trajectoryTimes(const planning::TimedTrajectory& trajectory,
                                    const std::string& times_text, std::size_t max_times) {
  const std::vector<planning::TimedSample>& in = trajectory.samples;
  if (in.empty()) throw std::invalid_argument("trajectoryTimes: no samples");
  std::vector<double> times;
  std::stringstream list(times_text);
  for (std::string item; std::getline(list, item, ',');) {
    if (times.size() == max_times) {
      throw ApiError(ErrorCode::kInvalidRequest, "/query/t",
                     "at most " + std::to_string(max_times) + " times per request");
    }
    char* end = nullptr;
    const double t = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size() || !std::isfinite(t)) {
      throw ApiError(
          ErrorCode::kInvalidRequest, "/query/t",
          "expected times in seconds separated by commas, got '" + item.substr(0, 64) + "'");
    }
    if (t < in.front().t || t > in.back().t) {
      throw ApiError(ErrorCode::kInvalidRequest, "/query/t",
                     "expected times in [" + numberText(in.front().t) + ", " +
                         numberText(in.back().t) + "] s, got " + numberText(t));
    }
    times.push_back(t);
  }
  if (times.empty()) {
    throw ApiError(ErrorCode::kInvalidRequest, "/query/t",
                   "required: one or more times in seconds, e.g. t=0,1.5");
  }
  return times;
}

planning::TimedSample trajectorySampleAt(const planning::TimedTrajectory& trajectory, double t) {
  const std::vector<planning::TimedSample>& in = trajectory.samples;
  if (in.empty()) throw std::invalid_argument("trajectorySampleAt: no samples");
  if (in.size() == 1) return in.front();
  // The interval holding t (the last one for t_end), interpolated.
  std::size_t k = 0;
  while (k + 2 < in.size() && in[k + 1].t <= t) ++k;
  return t == in[k].t ? in[k] : (t == in[k + 1].t ? in[k + 1] : sampleBetween(in[k], in[k + 1], t));
}

nlohmann::json trajectoryPosesJson(const robot::RobotModel& model,
                                   const planning::TimedTrajectory& trajectory,
                                   const std::string& times_text, std::span<const int> links) {
  const std::vector<planning::TimedSample>& in = trajectory.samples;
  if (in.empty()) throw std::invalid_argument("trajectoryPosesJson: no samples");
  checkSamples(trajectory, in.front().q.size(), "trajectoryPosesJson");
  const std::vector<double> times = trajectoryTimes(trajectory, times_text, kMaxPoseTimes);
  std::vector<int> selected(links.begin(), links.end());
  if (selected.empty()) {
    for (std::size_t l = 0; l < model.links().size(); ++l) selected.push_back(static_cast<int>(l));
  }
  robot::KinematicsWorkspace ws(model);
  nlohmann::json poses = nlohmann::json::array();
  for (const double t : times) {
    const planning::TimedSample sample = trajectorySampleAt(trajectory, t);
    robot::forwardKinematics(model, ws, sample.q);
    nlohmann::json pose = linkPosesJson(model, ws, selected);
    nlohmann::json tools = nlohmann::json::object();
    for (const robot::Tool& tool : model.tools()) {
      const Eigen::Isometry3d X_WT = ws.X_WL(tool.link) * tool.X_LT;
      tools[tool.name] = {{"matrix", matrixJson(X_WT)}, {"frame", frameJson(X_WT)}};
    }
    pose["t"] = t;
    pose["joint_values"] = jointVectorJson(sample.q);
    pose["tools"] = std::move(tools);
    poses.push_back(std::move(pose));
  }
  return {{"poses", std::move(poses)}};
}

planning::TimedTrajectory resampleTrajectory(const planning::TimedTrajectory& trajectory,
                                             double rate_hz) {
  if (!std::isfinite(rate_hz) || rate_hz < kMinTrajectoryRateHz || rate_hz > kMaxTrajectoryRateHz) {
    throw ApiError(ErrorCode::kInvalidRequest, "/query/rate_hz",
                   "expected a rate in [1, 1000] Hz, got " + numberText(rate_hz));
  }
  const std::vector<planning::TimedSample>& in = trajectory.samples;
  if (in.empty()) throw std::invalid_argument("resampleTrajectory: no samples");
  const double duration = in.back().t - in.front().t;
  if (std::ceil(duration * rate_hz) + 1.0 > static_cast<double>(kMaxTrajectorySamples)) {
    throw ApiError(ErrorCode::kInvalidRequest, "/query/rate_hz",
                   "at most " + numberText(std::floor((kMaxTrajectorySamples - 1) / duration)) +
                       " Hz for this " + numberText(duration) + " s trajectory (" +
                       std::to_string(kMaxTrajectorySamples) + " samples), got " +
                       numberText(rate_hz));
  }
  const Eigen::Index dof = in.front().q.size();
  checkSamples(trajectory, dof, "resampleTrajectory");
  planning::TimedTrajectory out;
  out.duration_s = in.back().t;
  out.velocity_usage = trajectory.velocity_usage;
  out.acceleration_usage = trajectory.acceleration_usage;
  const double t0 = in.front().t;
  const double step = 1.0 / rate_hz;
  std::size_t k = 0;  // the input interval [in[k].t, in[k + 1].t) holding t
  for (long n = 0;; ++n) {
    const double t = t0 + static_cast<double>(n) * step;
    if (t >= out.duration_s - 1e-9) break;
    while (k + 2 < in.size() && in[k + 1].t <= t) ++k;
    out.samples.push_back(sampleBetween(in[k], in[k + 1], t));
  }
  out.samples.push_back(in.back());
  return out;
}

json jointVectorJson(const Eigen::VectorXd& v) {
  json out = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(v[i]);
  return out;
}

StreamedJson compasFabTrajectoryStream(const robot::RobotModel& model,
                                       std::shared_ptr<const planning::TimedTrajectory> trajectory,
                                       double planning_time_s) {
  return jointTrajectoryData(model, std::move(trajectory), planning_time_s, false)
      .within({{"dtype", "compas_fab.robots/JointTrajectory"}}, "/data");
}

StreamedJson compasFab028TrajectoryStream(
    const robot::RobotModel& model, std::shared_ptr<const planning::TimedTrajectory> trajectory,
    double planning_time_s) {
  return jointTrajectoryData(model, std::move(trajectory), planning_time_s, true)
      .within({{"dtype", "compas_fab.robots/JointTrajectory"}}, "/value");
}

json compasFabTrajectoryJson(const robot::RobotModel& model,
                             const planning::TimedTrajectory& trajectory, double planning_time_s) {
  return compasFabTrajectoryStream(model, borrowed(trajectory), planning_time_s).build();
}

json compasFab028TrajectoryJson(const robot::RobotModel& model,
                                const planning::TimedTrajectory& trajectory,
                                double planning_time_s) {
  return compasFab028TrajectoryStream(model, borrowed(trajectory), planning_time_s).build();
}

StreamedJson rrcTrajectoryStream(std::shared_ptr<const robot::RobotModel> shared_model,
                                 std::shared_ptr<const planning::TimedTrajectory> trajectory,
                                 const RrcOptions& options) {
  const robot::RobotModel& model = *shared_model;
  if (!knownZone(options.zone)) {
    throw std::invalid_argument("rrcTrajectoryJson: unknown zone '" + options.zone + "'");
  }
  checkSamples(*trajectory, model.dof(), "rrcTrajectoryJson");
  // What every instruction is made from, kept with the value.
  struct Rrc {
    std::shared_ptr<const robot::RobotModel> model;
    std::shared_ptr<const planning::TimedTrajectory> trajectory;
    std::vector<RrcGroup> groups;
    std::vector<std::vector<Eigen::Vector3d>> p_WT;  // tool centre points per group and sample
    std::string zone;
  };
  auto rrc = std::make_shared<Rrc>();
  rrc->model = shared_model;
  rrc->trajectory = trajectory;
  rrc->zone = options.zone;
  for (std::size_t g = 0; g < model.groups().size(); ++g) {
    rrc->groups.push_back(rrcGroup(model, model.groups()[g], g));
  }
  const std::vector<planning::TimedSample>& samples = trajectory->samples;
  robot::KinematicsWorkspace ws(model);
  rrc->p_WT.resize(rrc->groups.size());
  for (const planning::TimedSample& s : samples) {
    robot::forwardKinematics(model, ws, s.q);
    for (std::size_t g = 0; g < rrc->groups.size(); ++g) {
      const robot::Tool& tool = *rrc->groups[g].tool;
      rrc->p_WT[g].push_back((ws.X_WL(tool.link) * tool.X_LT).translation());
    }
  }

  json robots = json::object();
  json last_instruction = json::object();
  std::vector<std::pair<std::size_t, bool>> arrays;  // per group: instructions, moves
  for (std::size_t g = 0; g < rrc->groups.size(); ++g) {
    const RrcGroup& group = rrc->groups[g];
    const std::vector<int>& q_indices = model.groups()[g].q_indices;
    bool moves = false;
    for (const planning::TimedSample& s : samples) {
      for (const int qi : q_indices) {
        if (std::abs(s.q[qi] - samples.front().q[qi]) > kStillTolerance) moves = true;
      }
    }
    const std::size_t count = moves ? samples.size() - 1 : 1;
    arrays.emplace_back(count, moves);
    last_instruction[group.name] = count - 1;
    robots[group.name] = {{"namespace", group.robot_namespace}, {"instructions", json::array()}};
  }
  json sync = json::array();
  sync.push_back({{"name", "end"}, {"instructions", std::move(last_instruction)}});
  StreamedJson out({{"robots", std::move(robots)}, {"sync", std::move(sync)}});
  for (std::size_t g = 0; g < rrc->groups.size(); ++g) {
    const auto [count, moves] = arrays[g];
    const std::string at =
        (json::json_pointer("/robots") / rrc->groups[g].name / "instructions").to_string();
    out.array(at, count, [rrc, g, moves = moves](std::size_t i) {
      const RrcGroup& group = rrc->groups[g];
      const std::vector<planning::TimedSample>& all = rrc->trajectory->samples;
      if (!moves) return moveToJoints(group, all.back().q, kMinSpeedMmS, "FINE");
      // Instruction i goes to sample k = i + 1.
      const std::size_t k = i + 1;
      const double dt = all[k].t - all[k - 1].t;
      Eigen::Vector3d gantry;
      for (std::size_t a = 0; a < 3; ++a) {
        const int qi = group.ext_axes[a];
        gantry[static_cast<Eigen::Index>(a)] = all[k].q[qi] - all[k - 1].q[qi];
      }
      const double tcp_m = (rrc->p_WT[g][k] - rrc->p_WT[g][k - 1]).norm();
      const double speed = instructionSpeed(std::max(tcp_m, gantry.norm()) / dt);
      const bool last = k + 1 == all.size();
      return moveToJoints(group, all[k].q, speed, last ? std::string("FINE") : rrc->zone);
    });
  }
  return out;
}

json rrcTrajectoryJson(const robot::RobotModel& model, const planning::TimedTrajectory& trajectory,
                       const RrcOptions& options) {
  return rrcTrajectoryStream({std::shared_ptr<const robot::RobotModel>(), &model},
                             borrowed(trajectory), options)
      .build();
}

bool writeCsvTrajectory(const robot::RobotModel& model, const planning::TimedTrajectory& trajectory,
                        const StreamedJson::Sink& sink, std::size_t piece_bytes) {
  checkSamples(trajectory, model.dof(), "csvTrajectory");
  std::string out = "t";
  for (int i = 0; i < model.dof(); ++i) {
    out.push_back(',');
    out += csvField(model.actuatedJoint(i).name);
  }
  out += "\n";
  for (const planning::TimedSample& s : trajectory.samples) {
    out += numberText(s.t);
    for (Eigen::Index i = 0; i < s.q.size(); ++i) {
      out.push_back(',');
      out += numberText(s.q[i]);
    }
    out += "\n";
    if (out.size() >= piece_bytes) {
      if (!sink(out)) return false;
      out.clear();
    }
  }
  return sink(out);
}

std::string csvTrajectory(const robot::RobotModel& model,
                          const planning::TimedTrajectory& trajectory) {
  std::string text;
  writeCsvTrajectory(
      model, trajectory,
      [&text](std::string_view piece) {
        text += piece;
        return true;
      },
      std::size_t{1} << 16);
  return text;
}

}  // namespace cast::api
