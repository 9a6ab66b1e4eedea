#include "cast/cable/xpbd_rod.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

namespace cast::cable {
namespace {

void requirePositive(double value, const char* name) {
  if (!std::isfinite(value) || value <= 0.0) {
    std::ostringstream message;
    message << name << " must be a positive finite number, got " << value;
    throw RodError(message.str());
  }
}

void requireNonNegative(double value, const char* name) {
  if (!std::isfinite(value) || value < 0.0) {
    std::ostringstream message;
    message << name << " must be a non-negative finite number, got " << value;
    throw RodError(message.str());
  }
}

void checkRod(const RodParameters& rod, const Eigen::Vector3d& p_a, const Eigen::Vector3d& p_b,
              int particles) {
  requirePositive(rod.length_m, "rod length_m");
  requireNonNegative(rod.radius_m, "rod radius_m");
  requirePositive(rod.mass_per_m_kg, "rod mass_per_m_kg");
  requireNonNegative(rod.bending_stiffness_Nm2, "rod bending_stiffness_Nm2");
  if (particles < 3) {
    throw RodError("particles must be at least 3, got " + std::to_string(particles));
  }
  if (!p_a.allFinite() || !p_b.allFinite()) throw RodError("rod attachment points must be finite");
  const double chord = (p_b - p_a).norm();
  if (chord > rod.length_m) {
    std::ostringstream message;
    message << "rod attachments are " << chord << " m apart, further than its length "
            << rod.length_m << " m";
    throw RodError(message.str());
  }
}

void checkSettings(const XpbdSettings& settings) {
  requirePositive(settings.substep_s, "substep_s");
  if (settings.substeps < 1) throw RodError("substeps must be at least 1");
  requireNonNegative(settings.damping_per_s, "damping_per_s");
  requireNonNegative(settings.stretch_compliance, "stretch_compliance");
  requirePositive(settings.rest_step_m, "rest_step_m");
  if (settings.max_frames < 1) throw RodError("max_frames must be at least 1");
  if (!settings.gravity.allFinite()) throw RodError("gravity must be finite");
}

// Candidate contacts of one frame: for each particle the obstacles near enough to be met within
// the frame, found once per frame so that the sub-steps test only these.
struct ContactCandidates {
  std::vector<int> offsets;  // particles + 1
  std::vector<int> spheres;
};

}  // namespace

double polylineLength(const Eigen::Matrix3Xd& points) {
  double length = 0.0;
  for (Eigen::Index k = 1; k < points.cols(); ++k)
    length += (points.col(k) - points.col(k - 1)).norm();
  return length;
}

Eigen::Matrix3Xd initialRodShape(const RodParameters& rod, const Eigen::Vector3d& p_a,
                                 const Eigen::Vector3d& p_b, const Eigen::Vector3d& bow,
                                 int particles) {
  checkRod(rod, p_a, p_b, particles);
  const double length = rod.length_m;
  const Eigen::Vector3d chord = p_b - p_a;
  const double chord_length = chord.norm();
  const Eigen::Vector3d along =
      chord_length > 1e-12 ? Eigen::Vector3d(chord / chord_length) : Eigen::Vector3d::UnitX();
  Eigen::Vector3d side = bow - bow.dot(along) * along;
  if (side.norm() < 1e-9 * std::max(1.0, bow.norm())) {
    side = along.unitOrthogonal();
  }
  side.normalize();

  // The arch p_a + t chord + 4 h t (1 - t) side, dense; h by bisection so its length matches.
  constexpr int kDense = 2000;
  auto arch = [&](double height, Eigen::Matrix3Xd& out) {
    out.resize(3, kDense + 1);
    for (int k = 0; k <= kDense; ++k) {
      const double t = static_cast<double>(k) / kDense;
      out.col(k) = p_a + t * chord + 4.0 * height * t * (1.0 - t) * side;
    }
  };
  Eigen::Matrix3Xd dense;
  double low = 0.0;
  double high = length;
  for (int iteration = 0; iteration < 100; ++iteration) {
    const double mid = 0.5 * (low + high);
    arch(mid, dense);
    (polylineLength(dense) < length ? low : high) = mid;
  }
  arch(0.5 * (low + high), dense);

  // Resample at equal arc length.
  std::vector<double> arc(kDense + 1, 0.0);
  for (int k = 1; k <= kDense; ++k) arc[k] = arc[k - 1] + (dense.col(k) - dense.col(k - 1)).norm();
  Eigen::Matrix3Xd points(3, particles);
  int segment = 0;
  for (int i = 0; i < particles; ++i) {
    const double target = arc.back() * i / (particles - 1);
    while (segment < kDense - 1 && arc[segment + 1] < target) ++segment;
    const double span = arc[segment + 1] - arc[segment];
    const double f = span > 0.0 ? std::clamp((target - arc[segment]) / span, 0.0, 1.0) : 0.0;
    points.col(i) = (1.0 - f) * dense.col(segment) + f * dense.col(segment + 1);
  }
  points.col(0) = p_a;
  points.col(particles - 1) = p_b;
  return points;
}

RodRest relaxRod(const RodParameters& rod, const Eigen::Vector3d& p_a, const Eigen::Vector3d& p_b,
                 std::span<const geometry::Sphere> obstacles, const XpbdSettings& settings,
                 const Eigen::Matrix3Xd& initial) {
  const int n = settings.particles;
  checkRod(rod, p_a, p_b, n);
  checkSettings(settings);
  if (initial.cols() != n) {
    throw RodError("initial shape has " + std::to_string(initial.cols()) + " particles, expected " +
                   std::to_string(n));
  }
  if (!initial.allFinite() || (initial.col(0) - p_a).norm() > 1e-9 ||
      (initial.col(n - 1) - p_b).norm() > 1e-9) {
    throw RodError("initial shape must be finite and start and end at the attachment points");
  }
  for (const geometry::Sphere& sphere : obstacles) {
    if (!sphere.center.allFinite() || !std::isfinite(sphere.radius) || sphere.radius < 0.0) {
      throw RodError("obstacle spheres must have finite centres and non-negative radii");
    }
  }

  const double h = settings.substep_s;
  const double segment = rod.length_m / (n - 1);
  // The pinned ends have inverse mass 0.
  std::vector<double> w(n, 1.0 / (rod.mass_per_m_kg * segment));
  w.front() = 0.0;
  w.back() = 0.0;
  const double stretch_alpha = settings.stretch_compliance / (h * h);
  const bool bending = rod.bending_stiffness_Nm2 > 0.0;
  const double bend_alpha =
      bending ? segment * segment * segment / rod.bending_stiffness_Nm2 / (h * h) : 0.0;
  const double velocity_scale = std::exp(-settings.damping_per_s * h);
  const Eigen::Vector3d gravity_step = settings.gravity * h * h;

  // A sphere that holds an end: the particles that may still be inside it on their way out, up
  // to reach + distance of the end from the centre along the rod, ignore it.
  std::vector<int> exempt_a(obstacles.size(), 0), exempt_b(obstacles.size(), 0);
  for (std::size_t j = 0; j < obstacles.size(); ++j) {
    const double reach = obstacles[j].radius + rod.radius_m;
    const double from_a = (obstacles[j].center - p_a).norm();
    const double from_b = (obstacles[j].center - p_b).norm();
    if (from_a < reach) exempt_a[j] = static_cast<int>(std::ceil((reach + from_a) / segment));
    if (from_b < reach) exempt_b[j] = static_cast<int>(std::ceil((reach + from_b) / segment));
  }

  Eigen::Matrix3Xd x = initial;
  Eigen::Matrix3Xd previous = initial;  // positions at the start of the sub-step
  Eigen::Matrix3Xd velocity = Eigen::Matrix3Xd::Zero(3, n);
  Eigen::Matrix3Xd frame_start(3, n);
  ContactCandidates candidates;
  candidates.offsets.assign(n + 1, 0);

  RodRest rest;
  for (int frame = 0; frame < settings.max_frames; ++frame) {
    frame_start = x;
    // Broad phase for the frame: a particle moves at most |v| h per sub-step plus what the
    // constraints move it; a generous margin of the frame's reach keeps the test conservative
    // in practice, and contacts found late are still resolved the next frame.
    double max_speed = 0.0;
    for (int i = 0; i < n; ++i) max_speed = std::max(max_speed, velocity.col(i).norm());
    const double margin = 0.02 + 2.0 * max_speed * h * settings.substeps;
    candidates.spheres.clear();
    for (int i = 0; i < n; ++i) {
      candidates.offsets[i] = static_cast<int>(candidates.spheres.size());
      if (i == 0 || i == n - 1) continue;

      for (std::size_t j = 0; j < obstacles.size(); ++j) {
        if (i <= exempt_a[j] || n - 1 - i <= exempt_b[j]) continue;
        const double reach = obstacles[j].radius + rod.radius_m + margin;
        if ((x.col(i) - obstacles[j].center).squaredNorm() < reach * reach) {
          candidates.spheres.push_back(static_cast<int>(j));
        }
      }
    }
    candidates.offsets[n] = static_cast<int>(candidates.spheres.size());

    for (int sub = 0; sub < settings.substeps; ++sub) {
      previous = x;
      for (int i = 1; i < n - 1; ++i) x.col(i) += h * velocity.col(i) + gravity_step;

      // Stretch.
      for (int i = 0; i + 1 < n; ++i) {
        const double w_i = w[i];
        const double w_j = w[i + 1];
        const Eigen::Vector3d d = x.col(i + 1) - x.col(i);
        const double distance = d.norm();
        if (distance < 1e-12) continue;
        const double c = distance - segment;
        const double dlambda = -c / (w_i + w_j + stretch_alpha);
        const Eigen::Vector3d n_ij = d / distance;
        x.col(i) -= w_i * dlambda * n_ij;
        x.col(i + 1) += w_j * dlambda * n_ij;
      }
      // Bending: gradients (1, -2, 1) I, so the denominator is w_a + 4 w_b + w_c + alpha~.
      if (bending) {
        for (int i = 1; i + 1 < n; ++i) {
          const double w_a = w[i - 1], w_b = w[i], w_c = w[i + 1];
          if (w_a + w_b + w_c == 0.0) continue;
          const Eigen::Vector3d c = x.col(i - 1) - 2.0 * x.col(i) + x.col(i + 1);
          const Eigen::Vector3d dlambda = -c / (w_a + 4.0 * w_b + w_c + bend_alpha);
          x.col(i - 1) += w_a * dlambda;
          x.col(i) -= 2.0 * w_b * dlambda;
          x.col(i + 1) += w_c * dlambda;
        }
      }
      // Contacts: project out of each inflated sphere.
      for (int i = 1; i < n - 1; ++i) {
        for (int k = candidates.offsets[i]; k < candidates.offsets[i + 1]; ++k) {
          const geometry::Sphere& sphere = obstacles[candidates.spheres[k]];
          const double reach = sphere.radius + rod.radius_m;
          const Eigen::Vector3d d = x.col(i) - sphere.center;
          const double distance_sq = d.squaredNorm();
          if (distance_sq >= reach * reach) continue;
          const double distance = std::sqrt(distance_sq);
          const Eigen::Vector3d normal =
              distance > 1e-12 ? Eigen::Vector3d(d / distance) : Eigen::Vector3d::UnitZ();
          x.col(i) = sphere.center + reach * normal;
        }
      }
      velocity = (x - previous) * (velocity_scale / h);
      velocity.col(0).setZero();
      velocity.col(n - 1).setZero();
    }

    double step = 0.0;
    for (int i = 0; i < n; ++i) step = std::max(step, (x.col(i) - frame_start.col(i)).norm());
    rest.frames = frame + 1;
    rest.last_frame_step_m = step;
    if (step < settings.rest_step_m) {
      rest.rested = true;
      break;
    }
  }
  rest.points = std::move(x);
  return rest;
}

}  // namespace cast::cable
