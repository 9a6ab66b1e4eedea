#include "cast/geometry/triangle_tree.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <utility>

namespace cast::geometry {

Eigen::Vector3d closestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a;
  const Eigen::Vector3d ac = c - a;
  const Eigen::Vector3d ap = p - a;
  const double d1 = ab.dot(ap);
  const double d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;  // vertex region a

  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp);
  const double d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;  // vertex region b

  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + (d1 / (d1 - d3)) * ab;  // edge ab

  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp);
  const double d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;  // vertex region c

  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + (d2 / (d2 - d6)) * ac;  // edge ac

  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {  // edge bc
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);  // inside the face
  return a + ab * (vb * denom) + ac * (vc * denom);
}

double solidAngle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                  const Eigen::Vector3d& c) {
  const Eigen::Vector3d x = a - p;
  const Eigen::Vector3d y = b - p;
  const Eigen::Vector3d z = c - p;
  const double lx = x.norm();
  const double ly = y.norm();
  const double lz = z.norm();
  const double numerator = x.dot(y.cross(z));
  const double denominator = lx * ly * lz + x.dot(y) * lz + y.dot(z) * lx + z.dot(x) * ly;
  return 2.0 * std::atan2(numerator, denominator);
}

TriangleTree::TriangleTree(TriangleMesh mesh) : mesh_(std::move(mesh)) {
  const int n = static_cast<int>(mesh_.triangles.size());
  order_.resize(static_cast<std::size_t>(n));
  std::iota(order_.begin(), order_.end(), 0);
  std::vector<Eigen::Vector3d> centroids;
  centroids.reserve(order_.size());
  for (const auto& t : mesh_.triangles) {
    centroids.push_back((mesh_.vertices[t[0]] + mesh_.vertices[t[1]] + mesh_.vertices[t[2]]) / 3.0);
  }
  nodes_.reserve(static_cast<std::size_t>(2 * n / 4 + 2));
  nodes_.emplace_back();
  buildNode(0, 0, n, centroids);
}

void TriangleTree::buildNode(int index, int first, int count,
                             std::vector<Eigen::Vector3d>& centroids) {
  Eigen::AlignedBox3d box;
  for (int i = first; i < first + count; ++i) {
    for (int v : mesh_.triangles[order_[i]]) box.extend(mesh_.vertices[v]);
  }
  nodes_[index].box = box;
  double area_sum = 0.0;
  Eigen::Vector3d weighted = Eigen::Vector3d::Zero();
  Eigen::Vector3d area_normal = Eigen::Vector3d::Zero();
  for (int i = first; i < first + count; ++i) {
    const auto& t = mesh_.triangles[order_[i]];
    const Eigen::Vector3d n = 0.5 * (mesh_.vertices[t[1]] - mesh_.vertices[t[0]])
                                        .cross(mesh_.vertices[t[2]] - mesh_.vertices[t[0]]);
    area_normal += n;
    area_sum += n.norm();
    weighted += n.norm() * centroids[order_[i]];
  }
  const Eigen::Vector3d center =
      area_sum > 0.0 ? Eigen::Vector3d(weighted / area_sum) : box.center();
  double radius = 0.0;
  for (int i = first; i < first + count; ++i) {
    for (int v : mesh_.triangles[order_[i]]) {
      radius = std::max(radius, (mesh_.vertices[v] - center).norm());
    }
  }
  nodes_[index].area_normal = area_normal;
  nodes_[index].center = center;
  nodes_[index].radius = radius;
  constexpr int kLeafSize = 4;
  if (count <= kLeafSize) {
    nodes_[index].first = first;
    nodes_[index].count = count;
    return;
  }
  Eigen::Index axis = 0;
  box.sizes().maxCoeff(&axis);
  const int half = count / 2;
  std::nth_element(order_.begin() + first, order_.begin() + first + half,
                   order_.begin() + first + count, [&](int l, int r) {
                     return centroids[l][axis] < centroids[r][axis] ||
                            (centroids[l][axis] == centroids[r][axis] && l < r);
                   });
  // Both children are allocated before either subtree, so the right one is left + 1.
  const int left = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  nodes_.emplace_back();
  nodes_[index].first = left;
  nodes_[index].count = 0;
  buildNode(left, first, half, centroids);
  buildNode(left + 1, first + half, count - half, centroids);
}

double TriangleTree::distance(const Eigen::Vector3d& p, double bound) const {
  double best_sq = bound * bound;
  int stack[64];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (node.box.squaredExteriorDistance(p) >= best_sq) continue;
    if (node.count > 0) {
      for (int i = node.first; i < node.first + node.count; ++i) {
        const auto& t = mesh_.triangles[order_[i]];
        const Eigen::Vector3d q = closestPointOnTriangle(
            p, mesh_.vertices[t[0]], mesh_.vertices[t[1]], mesh_.vertices[t[2]]);
        best_sq = std::min(best_sq, (q - p).squaredNorm());
      }
      continue;
    }
    // Visit the nearer child first (pushed last).
    const int left = node.first;
    const double dl = nodes_[left].box.squaredExteriorDistance(p);
    const double dr = nodes_[left + 1].box.squaredExteriorDistance(p);
    if (dl < dr) {
      stack[top++] = left + 1;
      stack[top++] = left;
    } else {
      stack[top++] = left;
      stack[top++] = left + 1;
    }
  }
  return std::min(std::sqrt(best_sq), bound);
}

double TriangleTree::windingNumber(const Eigen::Vector3d& p) const {
  constexpr double kFarFactor = 2.0;
  double total = 0.0;
  int stack[64];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    const Eigen::Vector3d offset = node.center - p;
    const double distance = offset.norm();
    if (distance > kFarFactor * node.radius) {
      // A far patch of area vector A at x subtends about A . (x - p) / |x - p|^3.
      total += node.area_normal.dot(offset) / (distance * distance * distance);
      continue;
    }
    if (node.count > 0) {
      for (int i = node.first; i < node.first + node.count; ++i) {
        const auto& t = mesh_.triangles[order_[i]];
        total += solidAngle(p, mesh_.vertices[t[0]], mesh_.vertices[t[1]], mesh_.vertices[t[2]]);
      }
      continue;
    }
    stack[top++] = node.first;
    stack[top++] = node.first + 1;
  }
  return total / (4.0 * std::numbers::pi);
}

}  // namespace cast::geometry
