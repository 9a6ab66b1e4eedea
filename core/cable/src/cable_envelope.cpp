#include "cast/cable/cable_envelope.hpp"

#include "cast/cable/cable_dataset.hpp"
#include "cast/robot/kinematics.hpp"
#include "link_tree.hpp"
#include "text_file.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <numbers>
#include <thread>

namespace cast::cable {
namespace {

constexpr const char* kMagic = "cast-cable-envelope";
constexpr int kVersion = 3;

// The cable, checked to be an envelope whose last input turns its second attachment against F.
const robot::Cable& envelopeCable(const robot::RobotModel& model, int cable) {
  if (cable < 0 || cable >= static_cast<int>(model.cables().size())) {
    throw EnvelopeError("cable index " + std::to_string(cable) + " out of range: " + model.name() +
                        " has " + std::to_string(model.cables().size()) + " cables");
  }
  const robot::Cable& c = model.cables()[static_cast<std::size_t>(cable)];
  if (c.model != robot::Cable::Model::kEnvelope) {
    throw EnvelopeError("cable '" + c.name + "': model=\"curve\", expected an envelope cable");
  }
  const bool ends_on_frame = c.link_a == c.frame_link;
  bool turns_inlet = false;
  if (!c.inputs.empty()) {
    const robot::Joint& j = model.actuatedJoint(c.inputs.back());
    turns_inlet = j.parent_link == c.frame_link && atOrBelow(model, c.link_b, j.child_link);
  }
  if (!ends_on_frame || !turns_inlet) {
    throw EnvelopeError("cable '" + c.name +
                        "': an envelope needs its first attachment on its frame link and its "
                        "last input joint between the frame link and the second attachment");
  }
  return c;
}

int threadCount(int requested, int work) {
  const int hardware = static_cast<int>(std::thread::hardware_concurrency());
  return std::max(1, std::min(work, requested > 0 ? requested : std::max(1, hardware)));
}

// The point's best slack against the union: max over spheres of r - |p - c| - radius.
double slack(const std::vector<geometry::Sphere>& spheres, const Eigen::Vector3d& p,
             double radius) {
  double best = -std::numeric_limits<double>::infinity();
  for (const geometry::Sphere& s : spheres) {
    best = std::max(best, s.radius - (p - s.center).norm() - radius);
  }
  return best;
}

// The sphere on the 1e-6 m lattice that holds `s`: its centre rounded (moved by at most
// 0.87e-6 m), its radius rounded up past that move, so the file's 6 decimals are exact.
geometry::Sphere quantized(const geometry::Sphere& s) {
  const Eigen::Vector3d c = (s.center * 1e6).array().round() / 1e6;
  return {c, std::ceil(s.radius * 1e6 + 1.0) / 1e6};
}

void requireOptions(const EnvelopeOptions& o) {
  auto positive = [](int v, const char* name) {
    if (v < 1) throw EnvelopeError(std::string(name) + ": expected >= 1, got " + std::to_string(v));
  };
  positive(o.q6_samples, "q6_samples");
  positive(o.directions, "directions");
  positive(o.bins, "bins");
  positive(o.sectors, "sectors");
  if (o.sector_overlap < 0 || 2 * o.sector_overlap + 1 > o.sectors) {
    throw EnvelopeError("sector_overlap: expected 0.." + std::to_string((o.sectors - 1) / 2) +
                        " for " + std::to_string(o.sectors) + " sectors, got " +
                        std::to_string(o.sector_overlap));
  }
  positive(o.spheres, "spheres");
  positive(o.heldout_q6_samples, "heldout_q6_samples");
  positive(o.heldout_directions, "heldout_directions");
  if (!(o.margin_m >= 0.0) || !std::isfinite(o.margin_m)) {
    throw EnvelopeError("margin_m: expected a finite value >= 0, got " +
                        std::to_string(o.margin_m));
  }
}

}  // namespace

std::vector<Eigen::Vector3d> sphereDirections(int count, double twist) {
  std::vector<Eigen::Vector3d> out;
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  for (int k = 0; k < count; ++k) {
    const double z = 1.0 - (2.0 * k + 1.0) / count;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = golden * k + twist;
    out.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
  }
  return out;
}

double coveringAngle(const std::vector<Eigen::Vector3d>& directions) {
  if (directions.empty()) throw EnvelopeError("coveringAngle: no directions");
  constexpr int kProbes = 20000;
  double worst = 0.0;  // the largest, over probes, of the least angle to a direction
  for (const Eigen::Vector3d& probe : sphereDirections(kProbes, 0.5)) {
    double best = -1.0;
    for (const Eigen::Vector3d& d : directions) best = std::max(best, probe.dot(d.normalized()));
    worst = std::max(worst, std::acos(std::clamp(best, -1.0, 1.0)));
  }
  return worst + std::sqrt(4.0 * std::numbers::pi / kProbes);
}

std::vector<Eigen::Matrix3Xd> envelopeRestShapes(const robot::RobotModel& model,
                                                 const robot::RobotSpheres& spheres, int cable,
                                                 const std::vector<double>& q6,
                                                 const std::vector<Eigen::Vector3d>& directions,
                                                 const XpbdSettings& settings, int starts,
                                                 int threads, RestShapeCounts* counts,
                                                 const std::vector<Eigen::Matrix3Xd>* from) {
  const robot::Cable& c = envelopeCable(model, cable);
  std::vector<robot::LinkSphere> obstacles;
  for (const robot::LinkSphere& s : spheres.spheres()) {
    if (atOrBelow(model, s.link, c.frame_link)) obstacles.push_back(s);
  }
  const RodParameters rod{c.rest_length_m, c.radius_m, c.mass_per_m_kg, c.bending_stiffness_Nm2};
  const double g = settings.gravity.norm();
  if (starts < 1 || starts > 3) {
    throw EnvelopeError("starts: expected 1..3, got " + std::to_string(starts));
  }
  const int cells = static_cast<int>(q6.size() * directions.size());
  const int count = cells * starts;
  if (from != nullptr && static_cast<int>(from->size()) != count) {
    throw EnvelopeError("from: expected " + std::to_string(count) + " shapes, got " +
                        std::to_string(from->size()));
  }
  std::vector<Eigen::Matrix3Xd> shapes(static_cast<std::size_t>(count));
  std::vector<char> rested(static_cast<std::size_t>(count), 1);
  std::vector<double> stretch(static_cast<std::size_t>(count), 0.0);
  // Each shape is independent: a static partition keeps the result thread-count independent.
  const int workers = threadCount(threads, count);
  auto work = [&](int worker) {
    robot::KinematicsWorkspace ws(model);
    Eigen::VectorXd q(model.dof());
    for (int i = 0; i < model.dof(); ++i) {
      const robot::JointLimits& limits = model.actuatedJoint(i).limits;
      q[i] = std::clamp(0.0, limits.lower, limits.upper);
    }
    std::vector<geometry::Sphere> obstacles_F(obstacles.size());
    for (int k = worker; k < count; k += workers) {
      const std::size_t turn = static_cast<std::size_t>(k % cells) / directions.size();
      const std::size_t direction = static_cast<std::size_t>(k % cells) % directions.size();
      const int start = k / cells;
      q[c.inputs.back()] = q6[turn];
      robot::forwardKinematics(model, ws, q);
      const Eigen::Isometry3d X_FW = ws.X_WL(c.frame_link).inverse();
      for (std::size_t s = 0; s < obstacles.size(); ++s) {
        obstacles_F[s] = {X_FW * ws.X_WL(obstacles[s].link) * obstacles[s].sphere.center,
                          obstacles[s].sphere.radius};
      }
      const Eigen::Vector3d p_a = c.p_a;  // on F
      const Eigen::Vector3d p_b = X_FW * ws.X_WL(c.link_b) * c.p_b;
      XpbdSettings local = settings;
      local.gravity = g * directions[direction].normalized();
      // The first start hangs below the chord; the others are bowed to either side of it, so
      // that a loop with two stable sides is found on both.
      Eigen::Vector3d bow = local.gravity;
      if (start > 0) {
        const Eigen::Vector3d side = (p_b - p_a).cross(local.gravity);
        if (side.norm() > 1e-9) bow = (start == 1 ? 1.0 : -1.0) * side.normalized() * g;
      }
      Eigen::Matrix3Xd initial;
      const Eigen::Matrix3Xd* previous =
          from != nullptr ? &(*from)[static_cast<std::size_t>(k)] : nullptr;
      if (previous != nullptr && previous->cols() == settings.particles) {
        // A nearby configuration's shape: its second end moved to the inlet, the rest along.
        initial = *previous;
        const Eigen::Vector3d d_b = p_b - initial.col(initial.cols() - 1);
        const Eigen::Vector3d d_a = p_a - initial.col(0);
        for (Eigen::Index i = 0; i < initial.cols(); ++i) {
          const double s_i = static_cast<double>(i) / static_cast<double>(initial.cols() - 1);
          initial.col(i) += (1.0 - s_i) * d_a + s_i * d_b;
        }
      } else {
        initial = initialRodShape(rod, p_a, p_b, bow, settings.particles);
      }
      const RodRest rest = relaxRod(rod, p_a, p_b, obstacles_F, local, initial);
      rested[static_cast<std::size_t>(k)] = rest.rested ? 1 : 0;
      stretch[static_cast<std::size_t>(k)] = polylineLength(rest.points) / rod.length_m - 1.0;
      shapes[static_cast<std::size_t>(k)] = rest.points;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < workers; ++t) pool.emplace_back(work, t);
  work(0);
  for (std::thread& thread : pool) thread.join();
  // Jammed starts are emptied, unless every start of the sample jammed (taut): then the least
  // stretched one stays, the hose pulled over the wrist.
  RestShapeCounts out;
  out.not_rested = static_cast<int>(std::count(rested.begin(), rested.end(), 0));
  for (int cell = 0; cell < cells; ++cell) {
    int least = -1;
    int jammed = 0;
    for (int start = 0; start < starts; ++start) {
      const std::size_t k = static_cast<std::size_t>(start * cells + cell);
      if (stretch[k] <= kJamStretch) continue;
      ++jammed;
      if (least < 0 || stretch[k] < stretch[static_cast<std::size_t>(least * cells + cell)]) {
        least = start;
      }
    }
    out.jammed += jammed;
    out.taut += jammed == starts ? 1 : 0;
    for (int start = 0; start < starts; ++start) {
      const std::size_t k = static_cast<std::size_t>(start * cells + cell);
      if (stretch[k] > kJamStretch && !(jammed == starts && start == least)) {
        shapes[k].resize(3, 0);
      }
    }
  }
  if (counts != nullptr) *counts = out;
  return shapes;
}

std::vector<geometry::Sphere> coverPoints(const std::vector<Eigen::Vector3d>& points,
                                          double radius_m, double margin_m, int count) {
  if (points.empty()) throw EnvelopeError("coverPoints: no points to cover");
  if (count < 1)
    throw EnvelopeError("coverPoints: count must be >= 1, got " + std::to_string(count));
  if (!(radius_m >= 0.0) || !(margin_m >= 0.0)) {
    throw EnvelopeError("coverPoints: radius_m and margin_m must be >= 0");
  }
  const std::size_t n = points.size();
  // Farthest-point clustering: each new centre is the point farthest from those chosen.
  std::vector<Eigen::Vector3d> centres{points.front()};
  std::vector<double> nearest(n, std::numeric_limits<double>::infinity());
  std::vector<int> owner(n, 0);
  for (int k = 0;; ++k) {
    const Eigen::Vector3d& c = centres.back();
    for (std::size_t i = 0; i < n; ++i) {
      const double d = (points[i] - c).norm();
      if (d < nearest[i]) {
        nearest[i] = d;
        owner[i] = k;
      }
    }
    if (static_cast<int>(centres.size()) == count) break;
    const std::size_t far = static_cast<std::size_t>(
        std::max_element(nearest.begin(), nearest.end()) - nearest.begin());
    if (nearest[far] == 0.0) break;  // fewer distinct points than spheres
    centres.push_back(points[far]);
  }
  // Each cluster's minimum enclosing ball (Badoiu-Clarkson: step towards the farthest point
  // by 1 / (t + 1); after T steps the radius is within 1 / sqrt(T) of the optimum's).
  std::vector<std::vector<std::size_t>> members(centres.size());
  for (std::size_t i = 0; i < n; ++i) members[static_cast<std::size_t>(owner[i])].push_back(i);
  std::vector<geometry::Sphere> out;
  for (std::size_t k = 0; k < centres.size(); ++k) {
    if (members[k].empty()) continue;
    Eigen::Vector3d c = centres[k];
    for (int t = 1; t <= 200; ++t) {
      std::size_t far = members[k].front();
      double far_d = -1.0;
      for (std::size_t i : members[k]) {
        const double d = (points[i] - c).norm();
        if (d > far_d) {
          far_d = d;
          far = i;
        }
      }
      c += (points[far] - c) / (t + 1.0);
    }
    double reach = 0.0;
    for (std::size_t i : members[k]) reach = std::max(reach, (points[i] - c).norm());
    out.push_back({c, reach + radius_m + margin_m});
  }
  return out;
}

EnvelopeCoverage envelopeCoverage(const std::vector<geometry::Sphere>& spheres,
                                  const std::vector<Eigen::Matrix3Xd>& shapes, double radius_m) {
  EnvelopeCoverage out;
  out.min_slack_m = std::numeric_limits<double>::infinity();
  for (const Eigen::Matrix3Xd& shape : shapes) {
    for (Eigen::Index k = 0; k < shape.cols(); ++k) {
      const double s = slack(spheres, shape.col(k), radius_m);
      out.min_slack_m = std::min(out.min_slack_m, s);
      if (s < 0.0) ++out.uncovered;
    }
  }
  return out;
}

CableEnvelope buildCableEnvelope(const robot::RobotModel& model, const robot::RobotSpheres& spheres,
                                 int cable, const EnvelopeOptions& options) {
  requireOptions(options);
  const robot::Cable& c = envelopeCable(model, cable);
  auto turn = [](int count, double offset) {
    std::vector<double> q6;
    for (int k = 0; k < count; ++k) {
      q6.push_back(-std::numbers::pi + 2.0 * std::numbers::pi * (k + offset) / count);
    }
    return q6;
  };
  CableEnvelope out;
  out.robot = model.name();
  out.cable = c.name;
  out.link = model.links()[static_cast<std::size_t>(c.frame_link)].name;
  out.radius_m = c.radius_m;
  out.rest_length_m = c.rest_length_m;
  CableEnvelopeFigures& f = out.figures;
  f.q6_samples = options.q6_samples;
  f.directions = options.directions;
  f.starts = options.starts;
  f.particles = options.settings.particles;
  f.margin_m = options.margin_m;
  const std::vector<Eigen::Vector3d> centres = sphereDirections(options.bins);
  const std::vector<Eigen::Vector3d> grid = sphereDirections(options.directions);
  f.cone_half_angle_rad = coveringAngle(centres);
  // Every direction of a cone has a grid direction within the grid's covering radius.
  const double reach = f.cone_half_angle_rad + coveringAngle(grid);
  RestShapeCounts counts;
  const std::vector<Eigen::Matrix3Xd> shapes =
      envelopeRestShapes(model, spheres, cable, turn(options.q6_samples, 0.0), grid,
                         options.settings, options.starts, options.threads, &counts);
  f.not_rested = counts.not_rested;
  f.jammed = counts.jammed;
  f.taut = counts.taut;
  const std::vector<double> q6 = turn(options.q6_samples, 0.0);
  out.sectors = options.sectors;
  f.sector_overlap = options.sector_overlap;
  f.build_min_slack_m = std::numeric_limits<double>::infinity();
  const double step = 2.0 * std::numbers::pi / options.q6_samples;
  const double width = 2.0 * std::numbers::pi / options.sectors;
  for (int sector = 0; sector < options.sectors; ++sector) {
    // The grid q6 within half a step of the sector [lo, lo + width) or its neighbours, on the
    // circle.
    const double middle = -std::numbers::pi + width * (sector + 0.5);
    std::vector<char> in_sector(q6.size());
    for (std::size_t k = 0; k < q6.size(); ++k) {
      const double off = std::remainder(q6[k] - middle, 2.0 * std::numbers::pi);
      const double half = (0.5 + options.sector_overlap) * width + 0.5 * step + 1e-12;
      in_sector[k] = std::abs(off) <= half ? 1 : 0;
    }
    for (const Eigen::Vector3d& centre : centres) {
      // Shapes are stored start outer, then q6, then direction (envelopeRestShapes).
      std::vector<Eigen::Matrix3Xd> members;
      std::vector<Eigen::Vector3d> points;
      for (std::size_t k = 0; k < shapes.size(); ++k) {
        const Eigen::Vector3d& d = grid[k % grid.size()];
        const std::size_t turn_index = (k % (q6.size() * grid.size())) / grid.size();
        if (!in_sector[turn_index]) continue;
        if (std::acos(std::clamp(d.dot(centre), -1.0, 1.0)) > reach) continue;
        members.push_back(shapes[k]);
        for (Eigen::Index p = 0; p < shapes[k].cols(); ++p) points.emplace_back(shapes[k].col(p));
      }
      EnvelopeBin bin{centre, coverPoints(points, c.radius_m, options.margin_m, options.spheres)};
      for (geometry::Sphere& sphere : bin.spheres) sphere = quantized(sphere);
      f.build_min_slack_m =
          std::min(f.build_min_slack_m,
                   envelopeCoverage(bin.spheres, members, c.radius_m).min_slack_m);
      out.bins.push_back(std::move(bin));
    }
  }
  // Held out: q6 half a grid step off (of its own grid) and directions twisted off the lattice,
  // each shape against the bin its direction selects.
  f.heldout_q6_samples = options.heldout_q6_samples;
  f.heldout_directions = options.heldout_directions;
  const std::vector<Eigen::Vector3d> unseen = sphereDirections(options.heldout_directions, 1.0);
  const std::vector<double> unseen_q6 = turn(options.heldout_q6_samples, 0.5);
  RestShapeCounts heldout_counts;
  const std::vector<Eigen::Matrix3Xd> heldout =
      envelopeRestShapes(model, spheres, cable, unseen_q6, unseen, options.settings,
                         options.starts, options.threads, &heldout_counts);
  f.heldout_jammed = heldout_counts.jammed;
  f.taut += heldout_counts.taut;
  f.heldout_min_slack_m = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < heldout.size(); ++k) {
    const double at_q6 = unseen_q6[(k % (unseen_q6.size() * unseen.size())) / unseen.size()];
    const EnvelopeCoverage check = envelopeCoverage(
        out.spheresFor(unseen[k % unseen.size()], at_q6), {heldout[k]}, c.radius_m);
    f.heldout_min_slack_m = std::min(f.heldout_min_slack_m, check.min_slack_m);
    f.heldout_uncovered += check.uncovered;
  }
  return out;
}

void writeCableEnvelope(const std::filesystem::path& file, const CableEnvelope& e) {
  text_file::writeAtomically(file, [&](std::ostream& out) {
    const CableEnvelopeFigures& f = e.figures;
    out << kMagic << " " << kVersion << "\nrobot " << e.robot << "\ncable " << e.cable << "\nlink "
        << e.link << std::setprecision(17) << "\nradius_m " << e.radius_m << "\nrest_length_m "
        << e.rest_length_m << "\nq6_samples " << f.q6_samples << "\ndirections " << f.directions
        << "\nstarts " << f.starts << "\nparticles " << f.particles << "\nmargin_m " << f.margin_m
        << "\nnot_rested " << f.not_rested << "\ncone_half_angle_rad " << f.cone_half_angle_rad
        << "\nbuild_min_slack_m " << f.build_min_slack_m << "\nheldout " << f.heldout_q6_samples
        << " " << f.heldout_directions << "\nheldout_min_slack_m " << f.heldout_min_slack_m
        << "\nheldout_uncovered " << f.heldout_uncovered << "\njammed " << f.jammed << " "
        << f.heldout_jammed << " " << f.taut << "\nsectors " << e.sectors
        << " " << f.sector_overlap << "\nbins " << e.bins.size() / static_cast<std::size_t>(e.sectors) << "\n";
    // The spheres are multiples of 1e-6 m (quantized when built), so 6 decimals are exact.
    out << std::fixed;
    for (const EnvelopeBin& bin : e.bins) {
      out << std::setprecision(12) << "bin " << bin.direction.x() << " " << bin.direction.y()
          << " " << bin.direction.z() << std::setprecision(6) << "\nspheres "
          << bin.spheres.size() << "\n";
      for (const geometry::Sphere& s : bin.spheres) {
        out << s.center.x() << " " << s.center.y() << " " << s.center.z() << " " << s.radius
            << "\n";
      }
    }
  });
}

CableEnvelope readCableEnvelope(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw CableFileError("cannot read cable envelope " + file.string());
  text_file::LineReader reader(in, file);
  if (reader.value<int>(kMagic) != kVersion) {
    reader.fail("unsupported cable envelope version (this build reads version 3; rebuild it: cast cable envelope)");
  }
  CableEnvelope e;
  e.robot = reader.value<std::string>("robot");
  e.cable = reader.value<std::string>("cable");
  e.link = reader.value<std::string>("link");
  e.radius_m = reader.value<double>("radius_m");
  e.rest_length_m = reader.value<double>("rest_length_m");
  CableEnvelopeFigures& f = e.figures;
  f.q6_samples = reader.value<int>("q6_samples");
  f.directions = reader.value<int>("directions");
  f.starts = reader.value<int>("starts");
  f.particles = reader.value<int>("particles");
  f.margin_m = reader.value<double>("margin_m");
  f.not_rested = reader.value<int>("not_rested");
  f.cone_half_angle_rad = reader.value<double>("cone_half_angle_rad");
  f.build_min_slack_m = reader.value<double>("build_min_slack_m");
  {
    std::istringstream fields = reader.next("heldout");
    const std::vector<int> counts = reader.values<int>(fields, 2, "heldout");
    f.heldout_q6_samples = counts[0];
    f.heldout_directions = counts[1];
  }
  f.heldout_min_slack_m = reader.value<double>("heldout_min_slack_m");
  f.heldout_uncovered = reader.value<int>("heldout_uncovered");
  {
    std::istringstream fields = reader.next("jammed");
    const std::vector<int> counts = reader.values<int>(fields, 3, "jammed");
    f.jammed = counts[0];
    f.heldout_jammed = counts[1];
    f.taut = counts[2];
  }
  {
    std::istringstream fields = reader.next("sectors");
    const std::vector<int> v = reader.values<int>(fields, 2, "sectors");
    e.sectors = v[0];
    f.sector_overlap = v[1];
  }
  if (e.sectors < 1 || e.sectors > 4096) reader.fail("sectors must be between 1 and 4096");
  if (f.sector_overlap < 0 || 2 * f.sector_overlap + 1 > e.sectors) {
    reader.fail("the sector overlap must be between 0 and (sectors - 1) / 2");
  }
  const int per_sector = reader.value<int>("bins");
  if (per_sector < 1 || per_sector > 4096) reader.fail("bins must be between 1 and 4096");
  const int bins = per_sector * e.sectors;
  for (int b = 0; b < bins; ++b) {
    EnvelopeBin bin;
    std::istringstream fields = reader.next("bin");
    const std::vector<double> d = reader.values<double>(fields, 3, "bin");
    bin.direction = Eigen::Vector3d(d[0], d[1], d[2]);
    if (!bin.direction.allFinite() || std::abs(bin.direction.norm() - 1.0) > 1e-9) {
      reader.fail("a bin's direction must be a unit vector");
    }
    if (b >= per_sector &&
        (bin.direction - e.bins[static_cast<std::size_t>(b % per_sector)].direction).norm() >
            1e-9) {
      reader.fail("a bin's direction must be that of the same bin of sector 0");
    }
    const int count = reader.value<int>("spheres");
    if (count < 1 || count > 4096) reader.fail("spheres must be between 1 and 4096");
    for (int k = 0; k < count; ++k) {
      std::istringstream row = reader.plain();
      const std::vector<double> v = reader.values<double>(row, 4, "sphere");
      const geometry::Sphere s{Eigen::Vector3d(v[0], v[1], v[2]), v[3]};
      if (!s.center.allFinite() || !std::isfinite(s.radius) || !(s.radius > 0.0)) {
        reader.fail("a sphere needs a finite centre and a positive finite radius");
      }
      bin.spheres.push_back(s);
    }
    e.bins.push_back(std::move(bin));
  }
  return e;
}

std::vector<CableEnvelope> loadCableEnvelopes(const robot::RobotModel& robot,
                                              const std::filesystem::path& dir) {
  std::vector<CableEnvelope> out;
  for (const robot::Cable& cable : robot.cables()) {
    if (cable.model != robot::Cable::Model::kEnvelope) continue;
    const std::filesystem::path file = dir / (cable.name + ".envelope");
    CableEnvelope e = readCableEnvelope(file);
    const std::string& link = robot.links()[static_cast<std::size_t>(cable.frame_link)].name;
    if (e.robot != robot.name() || e.cable != cable.name || e.link != link) {
      throw CableFileError(file.string() + ": an envelope of '" + e.robot + "' cable '" + e.cable +
                           "' on '" + e.link + "', expected '" + robot.name() + "' cable '" +
                           cable.name + "' on '" + link + "'");
    }
    if (e.radius_m != cable.radius_m || e.rest_length_m != cable.rest_length_m) {
      throw CableFileError(
          file.string() + ": built for a hose of radius " + std::to_string(e.radius_m) +
          " m and length " + std::to_string(e.rest_length_m) + " m, the URDF's cable '" +
          cable.name + "' has " + std::to_string(cable.radius_m) + " m and " +
          std::to_string(cable.rest_length_m) + " m (rebuild it: cast cable envelope)");
    }
    out.push_back(std::move(e));
  }
  return out;
}

int q6Sector(double q6, int sectors) {
  const double turn = 2.0 * std::numbers::pi;
  double u = std::fmod(q6 + std::numbers::pi, turn);
  if (u < 0.0) u += turn;
  return std::clamp(static_cast<int>(u / turn * sectors), 0, sectors - 1);
}

int CableEnvelope::binFor(const Eigen::Vector3d& gravity_F, double q6) const {
  const int per_sector = static_cast<int>(bins.size()) / sectors;
  const int first = q6Sector(q6, sectors) * per_sector;
  int best = first;
  double best_dot = -std::numeric_limits<double>::infinity();
  for (int b = first; b < first + per_sector; ++b) {
    const double dot = bins[static_cast<std::size_t>(b)].direction.dot(gravity_F);
    if (dot > best_dot) {
      best_dot = dot;
      best = b;
    }
  }
  return best;
}

const std::vector<geometry::Sphere>& CableEnvelope::spheresFor(const Eigen::Vector3d& gravity_F,
                                                               double q6) const {
  return bins[static_cast<std::size_t>(binFor(gravity_F, q6))].spheres;
}

}  // namespace cast::cable
