// Geometry of any size fails closed: boxes scaled over 1e-3 .. 1e15 m across robot1's way are
// either refused (beyond the world bound) or planned around; no plan is certified whose start or
// goal touches the box by an independent check here, in double precision on the box's own
// planes and the link meshes' triangles.

#include "cast/planning/pipeline.hpp"
#include "cast/robot/robot_spheres.hpp"
#include "support/workspace_fixture.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace cast::planning {
namespace {

struct Box {
  Eigen::Vector3d centre, half;  // axis-aligned, world
};

bool inside(const Box& box, const Eigen::Vector3d& p) {
  return ((p - box.centre).cwiseAbs().array() <= box.half.array()).all();
}

// Whether segment a-b meets the box (slab test).
bool segmentMeetsBox(const Box& box, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  double lo = 0.0, hi = 1.0;
  const Eigen::Vector3d d = b - a;
  for (int i = 0; i < 3; ++i) {
    const double min = box.centre[i] - box.half[i], max = box.centre[i] + box.half[i];
    if (d[i] == 0.0) {
      if (a[i] < min || a[i] > max) return false;
      continue;
    }
    double t0 = (min - a[i]) / d[i], t1 = (max - a[i]) / d[i];
    if (t0 > t1) std::swap(t0, t1);
    lo = std::max(lo, t0);
    hi = std::min(hi, t1);
    if (lo > hi) return false;
  }
  return true;
}

// Whether segment a-b meets triangle (p, q, r) (Moller-Trumbore, closed).
bool segmentMeetsTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                          const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                          const Eigen::Vector3d& r) {
  const Eigen::Vector3d d = b - a, e1 = q - p, e2 = r - p;
  const Eigen::Vector3d h = d.cross(e2);
  const double det = e1.dot(h);
  if (std::abs(det) < 1e-300) return false;
  const Eigen::Vector3d s = a - p;
  const double u = s.dot(h) / det;
  if (u < 0.0 || u > 1.0) return false;
  const Eigen::Vector3d k = s.cross(e1);
  const double v = d.dot(k) / det;
  if (v < 0.0 || u + v > 1.0) return false;
  const double t = e2.dot(k) / det;
  return t >= 0.0 && t <= 1.0;
}

// The first link whose mesh touches the box at q ("" if none).
std::string touching(const Box& box, const Eigen::VectorXd& q) {
  const robot::RobotModel& model = *testing::barLab();
  static const std::vector<std::pair<int, geometry::TriangleMesh>> meshes = [&] {
    std::vector<std::pair<int, geometry::TriangleMesh>> out;
    for (int l = 0; l < static_cast<int>(model.links().size()); ++l) {
      if (!model.links()[l].collision_meshes.empty()) {
        out.emplace_back(l, robot::linkCollisionMesh(model, l));
      }
    }
    return out;
  }();
  robot::KinematicsWorkspace ws(model);
  robot::forwardKinematics(model, ws, q);
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> box_edges;
  for (int corner = 0; corner < 8; ++corner) {
    for (int axis = 0; axis < 3; ++axis) {
      if (corner & (1 << axis)) continue;
      Eigen::Vector3d a, b;
      for (int i = 0; i < 3; ++i) {
        const double sign = (corner & (1 << i)) ? 1.0 : -1.0;
        a[i] = box.centre[i] + sign * box.half[i];
      }
      b = a;
      b[axis] = box.centre[axis] + box.half[axis];
      box_edges.emplace_back(a, b);
    }
  }
  for (const auto& [link, mesh] : meshes) {
    std::vector<Eigen::Vector3d> v_W;
    for (const Eigen::Vector3d& v : mesh.vertices) v_W.push_back(ws.X_WL(link) * v);
    for (const Eigen::Vector3d& v : v_W) {
      if (inside(box, v)) return model.links()[link].name;
    }
    for (const auto& t : mesh.triangles) {
      const Eigen::Vector3d &p = v_W[t[0]], &r = v_W[t[1]], &s = v_W[t[2]];
      if (segmentMeetsBox(box, p, r) || segmentMeetsBox(box, r, s) || segmentMeetsBox(box, s, p)) {
        return model.links()[link].name;
      }
      for (const auto& [a, b] : box_edges) {
        if (segmentMeetsTriangle(a, b, p, r, s)) return model.links()[link].name;
      }
    }
  }
  return "";
}

TEST(WorldBound, NoPlanIsCertifiedThroughABoxOfAnySize) {
  std::mt19937 rng(17);
  int refused = 0, planned = 0, certified = 0;
  for (int trial = 0; trial < 24; ++trial) {
    // A bar with one long side of 10^u m, u in [-3, 15], crossing robot1's way near its goal.
    const double length = std::pow(10.0, std::uniform_real_distribution<double>(-3.0, 15.0)(rng));
    const int axis = trial % 3;
    Box box;
    box.half = Eigen::Vector3d::Constant(0.1);
    box.half[axis] = 0.5 * length;
    box.centre = Eigen::Vector3d(std::uniform_real_distribution<double>(5.0, 6.0)(rng),
                                 std::uniform_real_distribution<double>(1.6, 2.4)(rng),
                                 std::uniform_real_distribution<double>(1.0, 1.9)(rng));
    geometry::TriangleMesh mesh = geometry::boxMesh(2.0 * box.half);
    for (Eigen::Vector3d& v : mesh.vertices) v += box.centre;
    std::unique_ptr<Workspace> workspace;
    try {
      workspace = std::make_unique<Workspace>(testing::barLabWorkspace({{"bar", mesh}}));
    } catch (const geometry::MeshError& e) {
      EXPECT_EQ(e.kind(), geometry::MeshError::Kind::kOutOfBounds) << e.what();
      EXPECT_GT(0.5 * length, geometry::kWorldBound_m) << "refused at " << length << " m";
      ++refused;
      continue;
    }
    EXPECT_LE(0.5 * length, geometry::kWorldBound_m + 0.2) << "accepted at " << length << " m";
    const MotionScene scene = workspace->motionScene({}, {"robot1"}, {});
    Eigen::VectorXd start = testing::reachingDown();
    start[0] = 3.0;
    start[2] = 1.7;  // high above the bar
    Eigen::VectorXd goal = testing::reachingDown();  // the TCP near (5.47, 2.0, 1.56)
    PlanOptions options;
    options.time_limit_s = 5.0;
    const PlanResult result = planMotion(
        scene, start, {{"robot1", GroupGoal::toConfiguration(goal.head(9))}}, options);
    ++planned;
    if (result.status != PlanStatus::kSucceeded) continue;
    ++certified;
    EXPECT_EQ(touching(box, start), "") << "certified from a start touching a " << length << " m bar";
    EXPECT_EQ(touching(box, goal), "") << "certified to a goal touching a " << length << " m bar";
  }
  EXPECT_GT(refused, 4);
  EXPECT_GT(planned, 4);
  EXPECT_GT(certified, 0);
}

}  // namespace
}  // namespace cast::planning
