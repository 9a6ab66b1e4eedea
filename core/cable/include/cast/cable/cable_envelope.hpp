#pragma once
// The conservative envelope of a cable housing whose shape no single curve describes
// (robot::Cable::Model::kEnvelope: bar_lab's wrist-to-tool loop, which joint 6 winds round the
// tool): spheres fixed in the cable's frame link F, binned by the direction of gravity seen from
// F, whose union contains every rest shape of the housing, inflated by its radius, over joint 6
// and over the gravity directions of the bin.
//
// What the rest shape depends on. The loop runs from a bracket on F (link_5) to the tool's inlet
// on link_6. Its obstacles are the spheres of F and of every link below it (link_6 and the tool,
// the links the loop can lie on), so in F the shape is a function of the last joint q6 (which
// turns link_6 and the inlet) and of the direction of gravity seen from F (which joints 2-5 set).
// Joints 2-4 alone reach every direction: in F, gravity is R_y(-q5) R_x(-q4) R_y(-(q2 + q3))
// (0, 0, -1); q2 + q3 spans more than pi (so the x component takes every value in [-1, 1]) and
// q4 turns through more than 2 pi about x. q6 is sampled over one turn [-pi, pi): q6 and
// q6 + 2 pi put the inlet in the same place, so their rest shapes agree. Links above F (link_4
// and up) are not obstacles: they move against F with q5, and a hose lying on them is pushed
// aside rather than a collision of the planner's concern.
//
// Why bins. One union over every direction of gravity reaches ~0.2 m past the gripper's jaws
// (the loop hanging towards the tool when the tool points up), where the loop never is when the
// tool points down. So the envelope holds B bins: bin b has a direction d_b (a Fibonacci set)
// and spheres covering the rest shapes over the whole turn of q6 and over every gravity
// direction within the cone of half-angle `cone_half_angle_rad` about d_b, at least the covering
// radius of {d_b} (the largest angle from a unit vector to its nearest d_b). So the bin of the
// direction nearest the actual gravity (spheresFor) always holds the actual shape.
//
// Building (buildCableEnvelope): the rod (xpbd_rod.hpp) is relaxed from the arch bowed along
// gravity (as CableSimulator does) at every (q6, direction) of a grid: `q6_samples` equally
// spaced values times `directions` Fibonacci-sphere directions, shared by the bins. Bin b covers
// the shapes of every grid direction within cone + c of d_b, c the grid's covering radius, so
// that every direction in the cone has a grid direction within c that the bin holds; the margin
// covers the shapes between the samples (in q6 and in direction). The covering radii are
// measured on 20000 probe directions and padded by sqrt(4 pi / 20000), more than the probes' own
// covering radius. Each bin's points are covered by `spheres` spheres: farthest-point clustering
// (Gonzalez 1985, a 2-approximation of the smallest largest cluster radius), every particle to
// its nearest centre, each centre moved to its cluster's minimum enclosing ball (Badoiu &
// Clarkson 2003, 200 steps), and each radius set to its cluster's farthest particle plus the
// housing radius plus `margin_m`. Checked (envelopeCoverage) on held-out shapes at q6 and
// directions not on the grid (q6 half a step off, another Fibonacci set), each against the bin
// spheresFor picks for its direction.
//
// File format (text, versioned), <robots dir>/<robot>/<cable name>.envelope:
//   cast-cable-envelope 2
//   robot <id> / cable <name> / link <frame link> / radius_m <housing> / rest_length_m <m>
//   q6_samples <n> / directions <n> / starts <n> / particles <n> / margin_m <m> / not_rested <n>
//   cone_half_angle_rad <a> / build_min_slack_m <m> / heldout <q6 samples> <directions>
//   heldout_min_slack_m <m> / heldout_uncovered <particles>
//   bins <B>, then per bin: "bin x y z" (its unit direction in F), "spheres <K>", then K lines
//   "x y z r" (F's frame, metres).
//
// Thread-safety: a CableEnvelope is an immutable value.

#include "cast/cable/xpbd_rod.hpp"
#include "cast/geometry/sphere_model.hpp"
#include "cast/robot/robot_model.hpp"
#include "cast/robot/robot_spheres.hpp"

#include <Eigen/Core>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace cast::cable {

/// How an envelope was built and how well it covers the shapes (metres).
struct CableEnvelopeFigures {
  int q6_samples = 0;
  /// Half-angle of each bin's cone of gravity directions (>= the bins' covering radius).
  double cone_half_angle_rad = 0.0;
  int directions = 0;
  int starts = 0;  ///< start shapes per sample (hanging below the chord, bowed to either side)
  int particles = 0;
  double margin_m = 0.0;
  int not_rested = 0;  ///< grid shapes stopped by XpbdSettings::max_frames (still covered)
  /// The least slack of any grid particle in a bin that covers it: min over particles of
  /// (r_s - |p - c_s| - radius) for its best sphere s of the bin; >= margin_m by construction.
  double build_min_slack_m = 0.0;
  int heldout_q6_samples = 0;
  int heldout_directions = 0;
  /// As build_min_slack_m on the held-out shapes, each against the bin spheresFor picks.
  double heldout_min_slack_m = 0.0;
  int heldout_uncovered = 0;  ///< held-out particles whose hose is not inside their bin
};

/// The spheres covering the rest shapes for gravity directions within the cone about
/// `direction` (unit, in F).
struct EnvelopeBin {
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
  std::vector<geometry::Sphere> spheres;  ///< in F
};

struct CableEnvelope {
  std::string robot;
  std::string cable;
  std::string link;  ///< the frame link F the spheres are fixed to
  double radius_m = 0.0;
  double rest_length_m = 0.0;
  std::vector<EnvelopeBin> bins;  ///< at least one
  CableEnvelopeFigures figures;

  /// The spheres (in F) that contain the housing's rest shapes for every q6 when gravity points
  /// along `gravity_F` (in F): those of the bin whose direction is nearest (largest dot
  /// product; the first of equals). Depends on the direction only, not its length; piecewise
  /// constant in it. @pre bins is not empty.
  const std::vector<geometry::Sphere>& spheresFor(const Eigen::Vector3d& gravity_F) const;
  /// The index of that bin.
  int binFor(const Eigen::Vector3d& gravity_F) const;
};

struct EnvelopeOptions {
  int q6_samples = 24;
  int directions = 96;  ///< the grid's gravity directions, shared by the bins
  int bins = 32;
  int starts = 3;
  int spheres = 16;  ///< per bin
  double margin_m = 0.05;
  int heldout_q6_samples = 12;
  int heldout_directions = 32;
  int threads = 0;  ///< 0: all hardware threads; the result does not depend on it
  XpbdSettings settings;
};

/// A bad envelope option or cable; the message names it.
class EnvelopeError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// The rest shapes of envelope cable `cable` of `model` at every (q6, gravity direction in F)
/// of the grid (start outer, then q6, direction inner), each 3 x particles in F, relaxed from
/// `starts` (1-3) start shapes: the arch hanging below the chord, then bowed to either side.
/// `directions` are unit vectors; `q6` are values of the cable's last input joint. not_rested
/// counts the shapes stopped by the frame cap. Deterministic for any thread count.
/// @throws EnvelopeError for a cable that is not an envelope cable, or one whose last input
///   is not the joint between F and the link of its second attachment.
std::vector<Eigen::Matrix3Xd> envelopeRestShapes(const robot::RobotModel& model,
                                                 const robot::RobotSpheres& spheres, int cable,
                                                 const std::vector<double>& q6,
                                                 const std::vector<Eigen::Vector3d>& directions,
                                                 const XpbdSettings& settings, int starts,
                                                 int threads, int* not_rested = nullptr);

/// `count` directions spread over the unit sphere (the Fibonacci lattice, rotated by `twist`
/// radians about z so that two sets with different twists share no direction).
std::vector<Eigen::Vector3d> sphereDirections(int count, double twist = 0.0);

/// The largest angle (radians) from a unit vector to its nearest direction of `directions`,
/// measured on 20000 probes and padded by sqrt(4 pi / 20000) (more than the probes' own
/// covering radius, so it bounds the true one). @throws EnvelopeError for no directions.
double coveringAngle(const std::vector<Eigen::Vector3d>& directions);

/// Spheres whose union contains every point of `points` inflated by `radius_m` + `margin_m`
/// (see the file comment). @throws EnvelopeError for no points, count < 1 or a negative radius
/// or margin.
std::vector<geometry::Sphere> coverPoints(const std::vector<Eigen::Vector3d>& points,
                                          double radius_m, double margin_m, int count);

struct EnvelopeCoverage {
  double min_slack_m = 0.0;  ///< min over points of the best sphere's r - |p - c| - radius
  int uncovered = 0;         ///< points with negative slack
};

/// How well `spheres` contain the ball of `radius_m` about every column of every shape.
EnvelopeCoverage envelopeCoverage(const std::vector<geometry::Sphere>& spheres,
                                  const std::vector<Eigen::Matrix3Xd>& shapes, double radius_m);

/// Builds the binned envelope of envelope cable `cable` (index into model.cables()), with its
/// held-out check. @throws EnvelopeError for bad options or a cable that is not an envelope.
CableEnvelope buildCableEnvelope(const robot::RobotModel& model, const robot::RobotSpheres& spheres,
                                 int cable, const EnvelopeOptions& options = {});

/// @throws CableFileError (cable_dataset.hpp) when it cannot be written.
void writeCableEnvelope(const std::filesystem::path& file, const CableEnvelope& envelope);

/// @throws CableFileError naming the file and line for another format or version or a bad value.
CableEnvelope readCableEnvelope(const std::filesystem::path& file);

/// The envelopes of the envelope cables of `robot`, in RobotModel::cables() order (curve cables
/// left out), from `dir`/<cable name>.envelope, each checked against its cable (robot, name,
/// frame link, radius and rest length: an envelope of another hose is stale).
/// @throws CableFileError when one is missing, unreadable or does not match its cable.
std::vector<CableEnvelope> loadCableEnvelopes(const robot::RobotModel& robot,
                                              const std::filesystem::path& dir);

}  // namespace cast::cable
