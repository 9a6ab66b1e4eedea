#include "cast/planning/robot_geometry.hpp"

#include "cast/common/content_hash.hpp"
#include "cast/geometry/mesh_import.hpp"
#include "cast/robot/self_collision_pairs.hpp"

#include <unistd.h>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>

namespace cast::planning {
namespace {

// Bump when the sphere fit, the pair computation or the file layout changes: old files become
// misses.
constexpr std::string_view kGeometryVersion = "CASTGEO1";

void putNumbers(std::ostream& out, std::initializer_list<double> values) {
  for (double v : values) out << ' ' << v;
}

void putPose(std::ostream& out, const Eigen::Isometry3d& X) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) out << ' ' << X.matrix()(r, c);
  }
}

std::string fileBytes(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (!in) {
    throw geometry::MeshError(geometry::MeshError::Kind::kParseFailed, file.string(),
                              "cannot read the collision mesh file");
  }
  return bytes.str();
}

void putQuality(std::ostream& out, const geometry::SphereQuality& q) {
  out << q.count;
  putNumbers(out, {q.coverage, q.protrusion_mean_m, q.protrusion_p95_m, q.protrusion_max_m,
                   q.allowance_m});
  out << ' ' << (q.within_bound ? 1 : 0);
}

void putReport(std::ostream& out, const robot::SphereModelReport& r) {
  out << r.count << ' ' << r.links_outside_bound;
  putNumbers(out, {r.min_coverage, r.protrusion_mean_m, r.protrusion_p95_m, r.protrusion_max_m});
  out << '\n';
}

bool getReport(std::istream& in, robot::SphereModelReport& r) {
  return static_cast<bool>(in >> r.count >> r.links_outside_bound >> r.min_coverage >>
                           r.protrusion_mean_m >> r.protrusion_p95_m >> r.protrusion_max_m);
}

struct Cached {
  robot::RobotSpheres spheres;
  std::vector<std::pair<int, int>> pairs;
};

std::string serialize(const robot::RobotSpheres& spheres,
                      const std::vector<std::pair<int, int>>& pairs) {
  std::ostringstream out;
  out.precision(17);
  out << kGeometryVersion << '\n' << spheres.spheres().size() << '\n';
  for (const robot::LinkSphere& s : spheres.spheres()) {
    out << s.link;
    putNumbers(out,
               {s.sphere.center.x(), s.sphere.center.y(), s.sphere.center.z(), s.sphere.radius});
    out << '\n';
  }
  out << spheres.linkReports().size() << '\n';
  for (const robot::LinkSphereReport& r : spheres.linkReports()) {
    out << r.link << ' ';
    putQuality(out, r.quality);
    out << '\n';
  }
  putReport(out, spheres.report());
  putReport(out, spheres.obstacleFacingReport());
  out << pairs.size() << '\n';
  for (const auto& [a, b] : pairs) out << a << ' ' << b << '\n';
  out << "end\n";
  return out.str();
}

// Nothing for a file that is not a complete, consistent record of this robot's links.
std::optional<Cached> deserialize(const std::string& text, const robot::RobotModel& robot) {
  std::istringstream in(text);
  std::string version;
  if (!(in >> version) || version != kGeometryVersion) return std::nullopt;
  const int links = static_cast<int>(robot.links().size());
  auto valid_link = [&](int link) { return link >= 0 && link < links; };
  std::size_t count = 0;
  if (!(in >> count) || count > 1'000'000) return std::nullopt;
  std::vector<robot::LinkSphere> spheres(count);
  for (robot::LinkSphere& s : spheres) {
    if (!(in >> s.link >> s.sphere.center.x() >> s.sphere.center.y() >> s.sphere.center.z() >>
          s.sphere.radius) ||
        !valid_link(s.link) || !(s.sphere.radius > 0.0)) {
      return std::nullopt;
    }
  }
  if (!(in >> count) || count > static_cast<std::size_t>(links)) return std::nullopt;
  std::vector<robot::LinkSphereReport> reports(count);
  for (robot::LinkSphereReport& r : reports) {
    geometry::SphereQuality& q = r.quality;
    int within = 0;
    if (!(in >> r.link >> q.count >> q.coverage >> q.protrusion_mean_m >> q.protrusion_p95_m >>
          q.protrusion_max_m >> q.allowance_m >> within) ||
        !valid_link(r.link)) {
      return std::nullopt;
    }
    q.within_bound = within != 0;
  }
  robot::SphereModelReport total;
  robot::SphereModelReport facing;
  if (!getReport(in, total) || !getReport(in, facing) || !(in >> count) ||
      count > static_cast<std::size_t>(links) * static_cast<std::size_t>(links)) {
    return std::nullopt;
  }
  std::vector<std::pair<int, int>> pairs(count);
  for (auto& [a, b] : pairs) {
    if (!(in >> a >> b) || !valid_link(a) || !valid_link(b)) return std::nullopt;
  }
  std::string end;
  if (!(in >> end) || end != "end") return std::nullopt;
  return Cached{robot::RobotSpheres(std::move(spheres), std::move(reports), total, facing),
                std::move(pairs)};
}

std::optional<std::string> readFile(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void writeAtomically(const std::filesystem::path& file, const std::string& text) {
  std::error_code ec;
  std::filesystem::create_directories(file.parent_path(), ec);
  const std::filesystem::path temporary =
      file.string() + ".tmp" + std::to_string(static_cast<long>(::getpid()));
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out << text;
    out.flush();
    if (!out) {
      std::filesystem::remove(temporary, ec);
      return;
    }
  }
  std::filesystem::rename(temporary, file, ec);
  if (ec) std::filesystem::remove(temporary, ec);
}

}  // namespace

std::filesystem::path defaultGeometryCacheDir() {
  auto variable = [](const char* name) -> std::string {
    const char* value = std::getenv(name);
    return value != nullptr ? value : "";
  };
  if (const std::string dir = variable("CAST_CACHE_DIR"); !dir.empty()) return dir;
  if (const std::string dir = variable("XDG_CACHE_HOME"); !dir.empty()) {
    return std::filesystem::path(dir) / "cast";
  }
  if (const std::string home = variable("HOME"); !home.empty()) {
    return std::filesystem::path(home) / ".cache" / "cast";
  }
  return {};
}

std::string robotGeometryKey(const robot::RobotModel& robot, const robot::SphereOptions& options) {
  std::ostringstream key;
  key.precision(17);
  key << kGeometryVersion << '\n' << robot.name() << '\n';
  for (const robot::Joint& j : robot.joints()) {
    key << "joint " << j.name << ' ' << static_cast<int>(j.type) << ' ' << j.parent_link << ' '
        << j.child_link << ' ' << j.q_index;
    putPose(key, j.X_PJ);
    putNumbers(key, {j.axis_J.x(), j.axis_J.y(), j.axis_J.z(), j.limits.lower, j.limits.upper});
    key << '\n';
  }
  for (const robot::Link& l : robot.links()) {
    key << "link " << l.name << ' ' << l.parent_joint << ' ' << l.sphere_budget << ' '
        << l.meets_scene << " meets";
    for (int other : l.only_meets) key << ' ' << other;
    key << '\n';
    for (const robot::CollisionMesh& c : l.collision_meshes) {
      key << " shape " << static_cast<int>(c.shape);
      putNumbers(key, {c.size.x(), c.size.y(), c.size.z(), c.scale.x(), c.scale.y(), c.scale.z()});
      putPose(key, c.X_LG);
      if (c.shape == robot::CollisionMesh::Shape::kMesh) {
        key << ' ' << c.file.extension().string() << ' ' << common::sha256Hex(fileBytes(c.file));
      }
      key << '\n';
    }
  }
  for (const robot::DisabledCollision& d : robot.disabledCollisions()) {
    key << "disabled " << d.a << ' ' << d.b << ' ' << d.reason << '\n';
  }
  for (const robot::Group& g : robot.groups()) {
    key << "group " << g.name;
    for (int q : g.q_indices) key << ' ' << q;
    key << '\n';
  }
  const robot::PairOptions pairs;
  key << "options " << options.preferred_link_spheres << ' ' << options.max_link_spheres;
  putNumbers(key, {options.bound.p95_m, options.bound.max_m, options.target_protrusion_m,
                   options.dense_spacing_m});
  key << " pairs " << pairs.samples << ' ' << pairs.seed;
  putNumbers(key, {pairs.always_fraction, pairs.default_margin});
  key << '\n';
  return common::sha256Hex(key.str());
}

RobotGeometry loadRobotGeometry(std::shared_ptr<const robot::RobotModel> robot,
                                const std::filesystem::path& dir,
                                const robot::SphereOptions& options,
                                const std::filesystem::path& cache_dir) {
  std::vector<cable::CableEnvelope> envelopes = cable::loadCableEnvelopes(*robot, dir);
  const auto start = std::chrono::steady_clock::now();
  std::filesystem::path file;
  std::optional<Cached> cached;
  if (!cache_dir.empty()) {
    file = cache_dir / "robot-geometry" / (robotGeometryKey(*robot, options) + ".txt");
    if (const std::optional<std::string> text = readFile(file)) cached = deserialize(*text, *robot);
  }
  const bool from_cache = cached.has_value();
  if (!cached) {
    robot::RobotSpheres links = robot::fitRobotSpheres(*robot, options);
    std::vector<std::pair<int, int>> pairs = robot::selfCollisionPairs(*robot, links);
    cached = Cached{std::move(links), std::move(pairs)};
    if (!file.empty()) writeAtomically(file, serialize(cached->spheres, cached->pairs));
  }
  const double fit_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  auto certifier = std::make_shared<const MeshCertifier>(robot);
  return {std::move(cached->spheres),
          std::move(cached->pairs),
          std::move(envelopes),
          std::move(certifier),
          fit_ms,
          from_cache};
}

}  // namespace cast::planning
