#include "blobs.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <memory>

namespace cast::server {

namespace {

constexpr std::string_view kMeshMagic = "CASTMSH1";
// Version 2 adds each sample's GP time s; version 1 blobs (schema 1 plans) still decode (s = 0).
constexpr std::string_view kTrajectoryMagic1 = "CASTTRJ1";
constexpr std::string_view kTrajectoryMagic = "CASTTRJ2";
constexpr std::string_view kVectorMagic = "CASTVEC1";
constexpr std::string_view kPlanMagic = "CASTPLN1";

template <typename T>
void put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out.append(bytes, sizeof(T));
}

void putString(std::string& out, std::string_view text) {
  put<std::uint64_t>(out, text.size());
  out.append(text);
}

void putVector(std::string& out, const Eigen::VectorXd& v) {
  put<std::uint64_t>(out, static_cast<std::uint64_t>(v.size()));
  for (Eigen::Index i = 0; i < v.size(); ++i) put<double>(out, v[i]);
}

class Reader {
 public:
  Reader(std::string_view blob, std::string_view magic, const char* what)
      : blob_(blob), what_(what) {
    if (blob_.substr(0, magic.size()) != magic) fail("wrong magic word");
    at_ = magic.size();
  }
  template <typename T>
  T get() {
    if (blob_.size() - at_ < sizeof(T)) fail("truncated");
    T value;
    std::memcpy(&value, blob_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return value;
  }
  std::size_t remaining() const { return blob_.size() - at_; }
  /// A count of items of at least `item_bytes` each that the rest can hold.
  std::uint64_t count(std::size_t item_bytes) {
    const auto n = get<std::uint64_t>();
    if (n > remaining() / std::max<std::size_t>(item_bytes, 1)) fail("sizes do not match");
    return n;
  }
  std::string string() {
    const std::uint64_t n = count(1);
    std::string text(blob_.substr(at_, n));
    at_ += n;
    return text;
  }
  Eigen::VectorXd vector() {
    Eigen::VectorXd v(static_cast<Eigen::Index>(count(8)));
    for (Eigen::Index i = 0; i < v.size(); ++i) v[i] = get<double>();
    return v;
  }
  [[noreturn]] void fail(const char* why) const {
    throw BlobError(std::string("stored ") + what_ + ": " + why);
  }

 private:
  std::string_view blob_;
  const char* what_;
  std::size_t at_ = 0;
};

}  // namespace

std::string encodeMesh(const geometry::TriangleMesh& mesh) {
  std::string out(kMeshMagic);
  out.reserve(out.size() + 16 + mesh.vertices.size() * 24 + mesh.triangles.size() * 12);
  put<std::uint64_t>(out, mesh.vertices.size());
  put<std::uint64_t>(out, mesh.triangles.size());
  for (const Eigen::Vector3d& v : mesh.vertices) {
    for (int k = 0; k < 3; ++k) put<double>(out, v[k]);
  }
  for (const auto& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) put<std::int32_t>(out, t[k]);
  }
  return out;
}

geometry::TriangleMesh decodeMesh(std::string_view blob) {
  Reader in(blob, kMeshMagic, "mesh");
  const auto nv = in.get<std::uint64_t>();
  const auto nt = in.get<std::uint64_t>();
  if (nv > in.remaining() / 24 || nt > in.remaining() / 12 || nv * 24 + nt * 12 != in.remaining()) {
    in.fail("sizes do not match");
  }
  geometry::TriangleMesh mesh;
  mesh.vertices.resize(nv);
  for (Eigen::Vector3d& v : mesh.vertices) {
    for (int k = 0; k < 3; ++k) v[k] = in.get<double>();
  }
  mesh.triangles.resize(nt);
  for (auto& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      t[k] = in.get<std::int32_t>();
      if (t[k] < 0 || static_cast<std::uint64_t>(t[k]) >= nv) in.fail("index out of range");
    }
  }
  return mesh;
}

std::string encodeTrajectory(const planning::TimedTrajectory& trajectory) {
  const std::size_t dof =
      trajectory.samples.empty() ? 0 : static_cast<std::size_t>(trajectory.samples[0].q.size());
  std::string out(kTrajectoryMagic);
  put<std::uint64_t>(out, trajectory.samples.size());
  put<std::uint64_t>(out, dof);
  put<double>(out, trajectory.duration_s);
  put<double>(out, trajectory.velocity_usage);
  put<double>(out, trajectory.acceleration_usage);
  for (const planning::TimedSample& s : trajectory.samples) {
    put<double>(out, s.t);
    put<double>(out, s.s);
    for (const Eigen::VectorXd* v : {&s.q, &s.qd, &s.qdd}) {
      if (static_cast<std::size_t>(v->size()) != dof) {
        throw std::invalid_argument("encodeTrajectory: samples of different sizes");
      }
      for (Eigen::Index i = 0; i < v->size(); ++i) put<double>(out, (*v)[i]);
    }
  }
  return out;
}

planning::TimedTrajectory decodeTrajectory(std::string_view blob) {
  const bool with_s = blob.substr(0, kTrajectoryMagic.size()) == kTrajectoryMagic;
  Reader in(blob, with_s ? kTrajectoryMagic : kTrajectoryMagic1, "trajectory");
  const auto n = in.get<std::uint64_t>();
  const auto dof = in.get<std::uint64_t>();
  planning::TimedTrajectory trajectory;
  trajectory.duration_s = in.get<double>();
  trajectory.velocity_usage = in.get<double>();
  trajectory.acceleration_usage = in.get<double>();
  const std::uint64_t per_sample = 8 * ((with_s ? 2 : 1) + 3 * dof);
  if (dof > 4096 || n > in.remaining() / per_sample || n * per_sample != in.remaining()) {
    in.fail("sizes do not match");
  }
  trajectory.samples.resize(n);
  for (planning::TimedSample& s : trajectory.samples) {
    s.t = in.get<double>();
    if (with_s) s.s = in.get<double>();
    for (Eigen::VectorXd* v : {&s.q, &s.qd, &s.qdd}) {
      v->resize(static_cast<Eigen::Index>(dof));
      for (Eigen::Index i = 0; i < v->size(); ++i) (*v)[i] = in.get<double>();
    }
  }
  return trajectory;
}

std::string encodeVector(const Eigen::VectorXd& q) {
  std::string out(kVectorMagic);
  putVector(out, q);
  return out;
}

Eigen::VectorXd decodeVector(std::string_view blob) {
  Reader in(blob, kVectorMagic, "configuration");
  Eigen::VectorXd q = in.vector();
  if (in.remaining() != 0) in.fail("sizes do not match");
  return q;
}

namespace {

void putClearance(std::string& out, const planning::MeshClearance& c) {
  put<double>(out, c.distance_m);
  put<double>(out, c.time_s);
  putString(out, c.link);
  putString(out, c.other);
  put<std::int32_t>(out, c.branch);
}

planning::MeshClearance getClearance(Reader& in) {
  planning::MeshClearance c;
  c.distance_m = in.get<double>();
  c.time_s = in.get<double>();
  c.link = in.string();
  c.other = in.string();
  c.branch = in.get<std::int32_t>();
  return c;
}

void putCosts(std::string& out, const planning::CostReport& costs) {
  put<std::uint64_t>(out, costs.byTerm().size());
  for (const auto& [term, error] : costs.byTerm()) {
    putString(out, term);
    put<double>(out, error);
  }
}

planning::CostReport getCosts(Reader& in) {
  planning::CostReport costs;
  for (std::uint64_t n = in.count(16); n > 0; --n) {
    const std::string term = in.string();
    costs.add(term, in.get<double>());
  }
  return costs;
}

}  // namespace

std::string encodePlanResult(const planning::PlanResult& r) {
  std::string out(kPlanMagic);
  put<std::int32_t>(out, static_cast<std::int32_t>(r.status));
  putString(out, r.message);
  putString(out, encodeTrajectory(r.trajectory));
  putVector(out, r.goal);
  for (double v : {r.sphere_clearance.obstacle_m, r.sphere_clearance.obstacle_time_s,
                   r.sphere_clearance.self_m, r.sphere_clearance.self_time_s}) {
    put<double>(out, v);
  }
  const planning::Certificate& c = r.certificate;
  put<std::uint8_t>(out, c.collision_free ? 1 : 0);
  put<std::uint8_t>(out, c.within_limits ? 1 : 0);
  for (const planning::MeshClearance* m : {&c.obstacle, &c.self, &c.arm, &c.cable, &c.envelope}) {
    putClearance(out, *m);
  }
  put<std::int32_t>(out, c.loop_simulations);
  putString(out, c.cable_contact);
  putString(out, c.violation);
  put<std::uint64_t>(out, c.configurations);
  put<std::uint64_t>(out, c.exact_queries);
  put<double>(out, c.tolerance_m);
  put<std::int32_t>(out, static_cast<std::int32_t>(c.ended));
  put<std::int32_t>(out, r.iterations);
  put<double>(out, r.seed_length);
  putCosts(out, r.initial_costs);
  putCosts(out, r.final_costs);
  put<std::uint64_t>(out, r.warnings.size());
  for (const std::string& w : r.warnings) putString(out, w);
  put<std::uint64_t>(out, r.optimized.states.size());
  for (const Eigen::VectorXd& state : r.optimized.states) putVector(out, state);
  const std::vector<planning::CostTerm>& terms = planning::costTerms();
  put<std::uint64_t>(out, terms.size());
  for (std::size_t k = 0; k < terms.size(); ++k) {
    putString(out, terms[k].name);
    put<double>(out, r.optimized.sigmas.values()[k]);
  }
  put<std::uint64_t>(out, r.optimized.fixed_joints.size());
  for (int j : r.optimized.fixed_joints) put<std::int32_t>(out, j);
  const planning::PlanResult::Timing& t = r.timing;
  for (double v : {t.ik_ms, t.seed_ms, t.optimize_ms, t.certify_ms, t.total_ms, t.search_ms}) {
    put<double>(out, v);
  }
  return out;
}

planning::PlanResult decodePlanResult(std::string_view blob) {
  Reader in(blob, kPlanMagic, "plan result");
  planning::PlanResult r;
  const auto status = in.get<std::int32_t>();
  if (status < 0 || status > static_cast<std::int32_t>(planning::PlanStatus::kNoIkSolution)) {
    in.fail("unknown status");
  }
  r.status = static_cast<planning::PlanStatus>(status);
  r.message = in.string();
  r.trajectory = decodeTrajectory(in.string());
  r.goal = in.vector();
  r.sphere_clearance.obstacle_m = in.get<double>();
  r.sphere_clearance.obstacle_time_s = in.get<double>();
  r.sphere_clearance.self_m = in.get<double>();
  r.sphere_clearance.self_time_s = in.get<double>();
  planning::Certificate& c = r.certificate;
  c.collision_free = in.get<std::uint8_t>() != 0;
  c.within_limits = in.get<std::uint8_t>() != 0;
  for (planning::MeshClearance* m : {&c.obstacle, &c.self, &c.arm, &c.cable, &c.envelope}) {
    *m = getClearance(in);
  }
  c.loop_simulations = in.get<std::int32_t>();
  c.cable_contact = in.string();
  c.violation = in.string();
  c.configurations = in.get<std::uint64_t>();
  c.exact_queries = in.get<std::uint64_t>();
  c.tolerance_m = in.get<double>();
  const auto ended = in.get<std::int32_t>();
  if (ended < 0 || ended > static_cast<std::int32_t>(planning::Certificate::Ended::kCancelled)) {
    in.fail("unknown certificate end");
  }
  c.ended = static_cast<planning::Certificate::Ended>(ended);
  r.iterations = in.get<std::int32_t>();
  r.seed_length = in.get<double>();
  r.initial_costs = getCosts(in);
  r.final_costs = getCosts(in);
  for (std::uint64_t n = in.count(8); n > 0; --n) r.warnings.push_back(in.string());
  for (std::uint64_t n = in.count(8); n > 0; --n) r.optimized.states.push_back(in.vector());
  for (std::uint64_t n = in.count(16); n > 0; --n) {
    const std::string term = in.string();
    const double sigma = in.get<double>();
    try {
      r.optimized.sigmas.set(term, sigma);
    } catch (const std::invalid_argument&) {
      in.fail("unknown cost term or sigma");
    }
  }
  for (std::uint64_t n = in.count(4); n > 0; --n) {
    r.optimized.fixed_joints.push_back(in.get<std::int32_t>());
  }
  planning::PlanResult::Timing& t = r.timing;
  for (double* v :
       {&t.ik_ms, &t.seed_ms, &t.optimize_ms, &t.certify_ms, &t.total_ms, &t.search_ms}) {
    *v = in.get<double>();
  }
  if (in.remaining() != 0) in.fail("sizes do not match");
  return r;
}

}  // namespace cast::server
