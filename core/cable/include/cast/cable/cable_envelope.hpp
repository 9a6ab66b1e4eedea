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
// tool points down; one union over a whole turn of q6 puts the loop on every side of the tool,
// where at a given q6 it lies on one (measured at the example's pre-grasp: 0.30 m from the
// column it picks, while the turn's union touched it). So the envelope holds S x B bins: q6
// sector s (S equal sectors of one turn, s = 0 starting at -pi) and gravity bin b, with a
// direction d_b (a Fibonacci set shared by the sectors). Bin (s, b) has spheres covering the
// rest shapes for every q6 in the sector and every gravity direction within the cone of
// half-angle `cone_half_angle_rad` about d_b, at least the covering radius of {d_b} (the largest
// angle from a unit vector to its nearest d_b). So the bin of q6's sector and the direction
// nearest the actual gravity (spheresFor) always holds the actual shape. q6 is known at every
// configuration; which side the hose was wound to before is not, which is why every start is kept.
//
// Building (buildCableEnvelope): the rod (xpbd_rod.hpp) is relaxed from the arch bowed along
// gravity (as CableSimulator does) at every (q6, direction) of a grid: `q6_samples` equally
// spaced values times `directions` Fibonacci-sphere directions, shared by the bins. Bin (s, b)
// covers the shapes of every grid q6 within half a grid step of sector s or of its
// `sector_overlap` neighbours on either side, and of every grid direction within cone + c of
// d_b, c the grid's covering radius, so that every (q6, direction) of the bin has a grid sample
// within half a q6 step and c that the bin holds; the margin covers the shapes between the
// samples (in q6 and in direction). The neighbours are there because the loop has several rest
// shapes and which one a start reaches changes with q6: on bar_lab's robot1 a start at a
// held-out q6 reached a shape that the grid's starts reached only one or two sectors away
// (0.15 m outside its own sector's bins; docs/cable.md). The covering radii are measured on
// 20000 probe directions and padded by sqrt(4 pi / 20000), more than the probes' own covering
// radius. Each bin's points are covered by `spheres` spheres: farthest-point clustering
// (Gonzalez 1985, a 2-approximation of the smallest largest cluster radius), every particle to
// its nearest centre, each centre moved to its cluster's minimum enclosing ball (Badoiu &
// Clarkson 2003, 200 steps), and each radius set to its cluster's farthest particle plus the
// housing radius plus `margin_m`. Checked (envelopeCoverage) on held-out shapes at q6 and
// directions not on the grid (q6 half a step of its own grid off, another Fibonacci set), each
// against the bin spheresFor picks for its q6 and direction.
//
// File format (text, versioned), <robots dir>/<robot>/<cable name>.envelope:
//   cast-cable-envelope 3
//   robot <id> / cable <name> / link <frame link> / radius_m <housing> / rest_length_m <m>
//   q6_samples <n> / directions <n> / starts <n> / particles <n> / margin_m <m> / not_rested <n>
//   cone_half_angle_rad <a> / build_min_slack_m <m> / heldout <q6 samples> <directions>
//   heldout_min_slack_m <m> / heldout_uncovered <particles> / jammed <grid> <held out> <taut>
//   sectors <S> <overlap> / bins <B> (gravity bins per sector), then S x B bins, sector-major: "bin x y z"
//   (its unit direction in F; sector s's b-th bin has the direction of sector 0's b-th),
//   "spheres <K>", then K lines "x y z r" (F's frame, metres, 6 decimals: the built spheres lie
//   on the 1e-6 m lattice, centres rounded and radii rounded up past that move).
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
  /// Grid shapes left out because the rod jammed (see envelopeRestShapes): a start that passed
  /// through the wrist; the sample's other starts are kept.
  int jammed = 0;
  int sector_overlap = 0;  ///< EnvelopeOptions::sector_overlap
  /// Grid and held-out samples jammed from every start (the hose pulled over the wrist there):
  /// their least stretched shape is covered.
  int taut = 0;
  /// The least slack of any grid particle in a bin that covers it: min over particles of
  /// (r_s - |p - c_s| - radius) for its best sphere s of the bin; >= margin_m by construction.
  double build_min_slack_m = 0.0;
  int heldout_q6_samples = 0;
  int heldout_directions = 0;
  /// As build_min_slack_m on the held-out shapes, each against the bin spheresFor picks.
  double heldout_min_slack_m = 0.0;
  int heldout_uncovered = 0;  ///< held-out particles whose hose is not inside their bin
  int heldout_jammed = 0;     ///< held-out shapes left out because the rod jammed
};

/// The spheres covering the rest shapes for gravity directions within the cone about
/// `direction` (unit, in F).
struct EnvelopeBin {
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
  std::vector<geometry::Sphere> spheres;  ///< in F
};

/// The q6 sector (0..sectors-1) of a q6 value of any winding: sector s holds
/// [-pi + 2 pi s / sectors, -pi + 2 pi (s + 1) / sectors) modulo 2 pi. @pre sectors >= 1.
int q6Sector(double q6, int sectors);

struct CableEnvelope {
  std::string robot;
  std::string cable;
  std::string link;  ///< the frame link F the spheres are fixed to
  double radius_m = 0.0;
  double rest_length_m = 0.0;
  int sectors = 1;  ///< q6 sectors over one turn
  /// sectors x (gravity bins per sector), sector-major; at least one.
  std::vector<EnvelopeBin> bins;
  CableEnvelopeFigures figures;

  /// The spheres (in F) that contain the housing's rest shapes when gravity points along
  /// `gravity_F` (in F) and the cable's last input joint is at `q6`: those of q6's sector
  /// (q6Sector) whose direction is nearest (largest dot product; the first of equals). Depends
  /// on the direction only, not its length; piecewise constant in both. @pre bins is not empty.
  const std::vector<geometry::Sphere>& spheresFor(const Eigen::Vector3d& gravity_F,
                                                  double q6) const;
  /// The index of that bin in `bins`.
  int binFor(const Eigen::Vector3d& gravity_F, double q6) const;
};

struct EnvelopeOptions {
  int q6_samples = 24;
  int directions = 192;  ///< the grid's gravity directions, shared by the bins
  int sectors = 12;      ///< q6 sectors of one turn
  /// Each sector's bins hold the grid shapes of this many neighbouring sectors on either side
  /// too (plus half a q6 step): the loop has several rest shapes, and which one a start finds
  /// changes over q6 (see the file comment).
  int sector_overlap = 2;
  int bins = 48;         ///< gravity bins per sector
  int starts = 3;
  int spheres = 16;  ///< per bin
  double margin_m = 0.03;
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

/// How many rest shapes envelopeRestShapes could not find.
struct RestShapeCounts {
  int not_rested = 0;  ///< stopped by XpbdSettings::max_frames (returned as they are)
  int jammed = 0;      ///< the rod ended more than kJamStretch over its length
  int taut = 0;        ///< (q6, direction) samples jammed from every start
};

/// A relaxed rod longer than (1 + kJamStretch) times its length is jammed, not at rest: its
/// start shape passed through the tool or the wrist, and the contacts, pushing it out on the
/// wrong side, hold it stretched over them, which the rest test does not see (a free rod keeps
/// its length within 0.05 %). Measured on bar_lab's tool loops (docs/cable.md): 3.5 % of robot1's
/// held-out shapes, stretched up to 23 %; a hose too short to go round the wrist jams from every
/// start.
inline constexpr double kJamStretch = 0.02;

/// The rest shapes of envelope cable `cable` of `model` at every (q6, gravity direction in F)
/// of the grid (start outer, then q6, direction inner), each 3 x particles in F, relaxed from
/// `starts` (1-3) start shapes: the arch hanging below the chord, then bowed to either side.
/// A jammed shape is returned with no columns, unless every start of its sample jammed (taut):
/// then the least stretched of them is returned as it is, the hose pulled over the wrist.
/// `directions` are unit vectors; `q6` are values of the cable's last input joint. With `from`
/// (one shape per result), shape k starts from (*from)[k] instead of its arch, its ends moved to
/// the brackets (following a motion: a nearby configuration's rest shapes), unless that is empty.
/// Deterministic for any thread count.
/// @throws EnvelopeError for a cable that is not an envelope cable, or one whose last input
///   is not the joint between F and the link of its second attachment.
std::vector<Eigen::Matrix3Xd> envelopeRestShapes(const robot::RobotModel& model,
                                                 const robot::RobotSpheres& spheres, int cable,
                                                 const std::vector<double>& q6,
                                                 const std::vector<Eigen::Vector3d>& directions,
                                                 const XpbdSettings& settings, int starts,
                                                 int threads, RestShapeCounts* counts = nullptr,
                                                 const std::vector<Eigen::Matrix3Xd>* from =
                                                     nullptr);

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
