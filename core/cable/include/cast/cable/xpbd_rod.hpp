#pragma once
// A cable housing as a discretized rod relaxed to rest with extended position-based dynamics
// (XPBD: Macklin, Müller & Chentanez 2016, "XPBD: position-based simulation of compliant
// constrained dynamics", eqs. 17-18 for the multiplier update; small sub-steps with one
// iteration each, as in Macklin et al. 2019, "Small steps in physics simulation").
//
// The rod: n particles at equal arc length, the two end particles pinned (inverse mass 0), the
// interior ones of mass  mass_per_m * length / (n - 1).
//  - Stretch: C = |x_i+1 - x_i| - l for each segment (l = length / (n - 1)), compliance
//    XpbdSettings::stretch_compliance (0: inextensible).
//  - Bending: the vector constraint C = x_i-1 - 2 x_i + x_i+1 at each interior particle. For
//    segments of length l it has |C| = 2 l sin(theta / 2) for a turning angle theta, so the
//    energy |C|^2 / (2 alpha) with alpha = l^3 / EI is the discrete Euler-Bernoulli energy
//    EI theta^2 / (2 l); EI = 0 leaves the chain free to bend (the constraint is skipped).
//  - Contacts: frictionless, each particle kept outside every obstacle sphere inflated by the
//    rod's radius. An attachment usually lies inside its link's spheres, so a sphere that holds an
//    end is ignored by the particles that may still be inside it on their way out (up to its
//    inflated radius plus the end's distance from its centre, along the rod); without this the
//    pinned end and the contact fight, and the rod stretches by 5 % and kinks.
//  - Gravity and viscous damping (velocity scaled by exp(-damping * h) per sub-step).
// Rest: the simulation advances in frames of `substeps` sub-steps (by default 200 of 0.1 ms) and
// stops after the first frame in which no particle moved more than rest_step_m (0.1 mm);
// max_frames caps it (reported). One sweep per 0.1 ms sub-step keeps the length within 0.05 %;
// 1 ms sub-steps let a hanging chain stretch by 2 %.
// Deterministic: the same inputs give bit-identical outputs (no threads, fixed order).
//
// Units: metres, kilograms, seconds; every position in one frame of the caller's choice in which
// `gravity` is given.

#include "cast/geometry/sphere_model.hpp"

#include <Eigen/Core>

#include <span>
#include <stdexcept>
#include <string>

namespace cast::cable {

/// Physical parameters of one housing.
struct RodParameters {
  double length_m = 1.0;
  double radius_m = 0.0;
  double mass_per_m_kg = 1.0;
  double bending_stiffness_Nm2 = 0.0;  ///< EI
};

struct XpbdSettings {
  int particles = 48;
  double substep_s = 1e-4;
  int substeps = 200;  ///< per frame; the rest test looks at whole frames
  double damping_per_s = 8.0;
  double stretch_compliance = 0.0;  ///< m/N; 0 is inextensible
  double rest_step_m = 1e-4;        ///< at rest when no particle moves more per frame
  int max_frames = 3000;
  Eigen::Vector3d gravity = Eigen::Vector3d(0.0, 0.0, -9.81);
};

/// A relaxed rod.
struct RodRest {
  Eigen::Matrix3Xd points;         ///< 3 x particles, from the first attachment to the second
  int frames = 0;                  ///< frames simulated
  bool rested = false;             ///< false: stopped by max_frames
  double last_frame_step_m = 0.0;  ///< the largest particle motion in the last frame
};

/// A rod parameter or setting outside its domain; the message names it and its value.
class RodError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Relaxes a rod pinned at p_a and p_b among `obstacles` from `initial` (3 x particles, ends at
/// p_a and p_b; see initialRodShape).
/// @throws RodError for a bad parameter or setting, when the ends are further apart than the
/// length, or when `initial` has the wrong size or does not start and end at the attachments.
RodRest relaxRod(const RodParameters& rod, const Eigen::Vector3d& p_a, const Eigen::Vector3d& p_b,
                 std::span<const geometry::Sphere> obstacles, const XpbdSettings& settings,
                 const Eigen::Matrix3Xd& initial);

/// A start shape of the rod's length: a parabola-like arch from p_a to p_b bowed towards `bow`
/// (made orthogonal to the chord; any vector orthogonal to the chord when `bow` is parallel to
/// it), its particles at equal arc length.
/// @throws RodError as relaxRod for the length and the particle count.
Eigen::Matrix3Xd initialRodShape(const RodParameters& rod, const Eigen::Vector3d& p_a,
                                 const Eigen::Vector3d& p_b, const Eigen::Vector3d& bow,
                                 int particles);

/// Length of the polyline through the columns of `points`.
double polylineLength(const Eigen::Matrix3Xd& points);

}  // namespace cast::cable
