#include "blobs.hpp"

#include <cstdint>
#include <cstring>
#include <memory>

namespace cast::server {

namespace {

constexpr std::string_view kMeshMagic = "CASTMSH1";
// Version 2 adds each sample's GP time s; version 1 blobs (schema 1 plans) still decode (s = 0).
constexpr std::string_view kTrajectoryMagic1 = "CASTTRJ1";
constexpr std::string_view kTrajectoryMagic = "CASTTRJ2";

template <typename T>
void put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out.append(bytes, sizeof(T));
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

}  // namespace cast::server
