#include "cast/api/plots_svg.hpp"

#include "cast/api/trajectory_formats.hpp"
#include "cast/robot/kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>

namespace cast::api {
namespace {

constexpr const char* kColors[] = {"#1f77b4", "#d62728", "#2ca02c",
                                   "#9467bd", "#ff7f0e", "#8c564b"};

std::string number(double x) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", x);
  return text;
}

std::string escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else
      out += c;
  }
  return out;
}

// Maps a data box onto a pixel box (y up in data, down in SVG).
struct Axes {
  double x0, y0, width, height;   // pixels
  double xmin, xmax, ymin, ymax;  // data
  double px(double x) const { return x0 + (x - xmin) / (xmax - xmin) * width; }
  double py(double y) const { return y0 + height - (y - ymin) / (ymax - ymin) * height; }
};

Axes padded(double x0, double y0, double width, double height, double xmin, double xmax,
            double ymin, double ymax) {
  if (!(xmax > xmin)) xmax = xmin + 1.0;
  if (!(ymax > ymin)) {
    ymin -= 0.5;
    ymax += 0.5;
  }
  const double pad = 0.05 * (ymax - ymin);
  return {x0, y0, width, height, xmin, xmax, ymin - pad, ymax + pad};
}

void frame(std::ostringstream& svg, const Axes& a, const std::string& title) {
  svg << "<rect x=\"" << a.x0 << "\" y=\"" << a.y0 << "\" width=\"" << a.width << "\" height=\""
      << a.height << "\" fill=\"none\" stroke=\"#999\"/>\n"
      << "<text x=\"" << a.x0 + 4 << "\" y=\"" << a.y0 + 12 << "\">" << escape(title)
      << "</text>\n";
}

void dashed(std::ostringstream& svg, double x1, double y1, double x2, double y2,
            const char* color) {
  svg << "<line x1=\"" << number(x1) << "\" y1=\"" << number(y1) << "\" x2=\"" << number(x2)
      << "\" y2=\"" << number(y2) << "\" stroke=\"" << color
      << "\" stroke-dasharray=\"4 3\" class=\"limit\"/>\n";
}

std::string header(double width, double height, const std::string& title) {
  std::ostringstream svg;
  svg << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
      << "\" font-family=\"sans-serif\" font-size=\"10\">\n<title>" << escape(title)
      << "</title>\n";
  return svg.str();
}

void checkSizes(const robot::RobotModel& model, std::span<const PlotManeuver> maneuvers) {
  for (const PlotManeuver& m : maneuvers) {
    if (m.trajectory == nullptr) throw std::invalid_argument("plot maneuver without a trajectory");
    for (const planning::TimedSample& s : m.trajectory->samples) {
      if (s.q.size() != model.dof()) {
        throw std::invalid_argument("plot maneuver '" + m.label + "' has samples of " +
                                    std::to_string(s.q.size()) + " joints, expected " +
                                    std::to_string(model.dof()));
      }
    }
  }
}

double totalDuration(std::span<const PlotManeuver> maneuvers) {
  double total = 0.0;
  for (const PlotManeuver& m : maneuvers) {
    if (!m.trajectory->samples.empty()) total += m.trajectory->samples.back().t;
  }
  return total;
}

}  // namespace

std::string jointPlotSvg(const robot::RobotModel& model, std::span<const PlotManeuver> maneuvers,
                         JointQuantity quantity) {
  checkSizes(model, maneuvers);
  const int dof = model.dof();
  constexpr int kColumns = 3;
  constexpr double kPanelW = 300.0, kPanelH = 110.0, kGap = 12.0;
  const int rows = (dof + kColumns - 1) / kColumns;
  const double width = kColumns * (kPanelW + kGap) + kGap;
  const double height = rows * (kPanelH + kGap) + kGap + 20.0;
  const bool positions = quantity == JointQuantity::kPosition;
  std::ostringstream svg;
  svg << header(width, height, positions ? "joint positions" : "joint velocities");
  svg << "<text x=\"" << kGap << "\" y=\"14\">"
      << (positions ? "Joint positions (m, rad) over the build's time (s), limits dashed"
                    : "Joint velocities (m/s, rad/s) over the build's time (s), limits dashed")
      << "</text>\n";
  const double duration = totalDuration(maneuvers);
  for (int j = 0; j < dof; ++j) {
    const robot::JointLimits& limits = model.actuatedJoint(j).limits;
    const double lo = positions ? limits.lower : -limits.velocity;
    const double hi = positions ? limits.upper : limits.velocity;
    const Axes a = padded(kGap + (j % kColumns) * (kPanelW + kGap),
                          20.0 + kGap + (j / kColumns) * (kPanelH + kGap), kPanelW, kPanelH, 0.0,
                          duration, lo, hi);
    frame(svg, a, model.actuatedJoint(j).name);
    dashed(svg, a.px(0.0), a.py(lo), a.px(duration), a.py(lo), "#d62728");
    dashed(svg, a.px(0.0), a.py(hi), a.px(duration), a.py(hi), "#d62728");
    svg << "<polyline fill=\"none\" stroke=\"#1f77b4\" class=\"joint\" points=\"";
    double offset = 0.0;
    for (const PlotManeuver& m : maneuvers) {
      for (const planning::TimedSample& s : m.trajectory->samples) {
        const double v = positions ? s.q[j] : s.qd[j];
        svg << number(a.px(offset + s.t)) << "," << number(a.py(std::clamp(v, a.ymin, a.ymax)))
            << " ";
      }
      if (!m.trajectory->samples.empty()) offset += m.trajectory->samples.back().t;
    }
    svg << "\"/>\n";
  }
  svg << "</svg>\n";
  return svg.str();
}

std::vector<PlotClearance> maneuverClearances(const planning::MotionScene& scene,
                                              const planning::TimedTrajectory& trajectory,
                                              std::size_t times) {
  if (times < 2 || trajectory.samples.empty() || !scene.certifier || !scene.robot) {
    throw std::invalid_argument(
        "maneuverClearances: needs 2 or more times, samples, a certifier and a collision model");
  }
  const double start = trajectory.samples.front().t;
  const double duration = trajectory.samples.back().t - start;
  std::vector<double> at;
  std::vector<Eigen::VectorXd> configurations;
  for (std::size_t k = 0; k < times; ++k) {
    const double t =
        k + 1 == times ? trajectory.samples.back().t
                       : start + duration * static_cast<double>(k) / static_cast<double>(times - 1);
    at.push_back(t - start);
    configurations.push_back(trajectorySampleAt(trajectory, t).q);
  }
  const std::vector<planning::ConfigurationClearance> clearances =
      scene.certifier->clearances(*scene.robot, scene.certify, trajectory, configurations);
  std::vector<PlotClearance> out;
  for (std::size_t k = 0; k < times; ++k) {
    out.push_back({at[k], clearances[k].obstacle.distance_m, clearances[k].self.distance_m,
                   clearances[k].arm.distance_m});
  }
  return out;
}

std::string clearancePlotSvg(std::span<const PlotManeuver> maneuvers, double target_m) {
  constexpr double kW = 900.0, kH = 320.0, kLeft = 50.0, kTop = 30.0;
  double duration = 0.0, highest = target_m;
  for (const PlotManeuver& m : maneuvers) {
    if (m.trajectory == nullptr) throw std::invalid_argument("plot maneuver without a trajectory");
    if (!m.trajectory->samples.empty()) duration += m.trajectory->samples.back().t;
    for (const PlotClearance& c : m.clearance) {
      highest = std::max({highest, c.obstacle_m, c.self_m, c.arm_m});
    }
  }
  const Axes a = padded(kLeft, kTop, kW - kLeft - 20.0, kH - kTop - 30.0, 0.0, duration, 0.0,
                        std::min(highest, 1.0));
  std::ostringstream svg;
  svg << header(kW, kH, "clearance");
  svg << "<text x=\"" << kLeft << "\" y=\"16\">Exact mesh clearance of each planned maneuver (m) "
      << "over the build's time (s): obstacle blue, self green, arm purple; target "
      << number(target_m) << " m dashed; cable: in the tables, not plotted</text>\n";
  frame(svg, a, "");
  dashed(svg, a.px(0.0), a.py(target_m), a.px(duration), a.py(target_m), "#d62728");
  for (const double value : {0.0, target_m, a.ymax}) {
    svg << "<text x=\"" << kLeft - 4 << "\" y=\"" << number(a.py(value) + 3)
        << "\" text-anchor=\"end\">" << number(value) << "</text>\n";
  }
  svg << "<text x=\"" << number(a.px(duration)) << "\" y=\"" << number(a.y0 + a.height + 14)
      << "\" text-anchor=\"end\">" << number(duration) << " s</text>\n";
  double offset = 0.0;
  for (const PlotManeuver& m : maneuvers) {
    if (m.planned && !m.clearance.empty()) {
      struct Curve {
        double PlotClearance::*value;
        const char* color;
        const char* name;
        std::optional<double> certified;  // the certificate's minimum, when the maneuver has it
      };
      for (const Curve& curve :
           {Curve{&PlotClearance::obstacle_m, "#1f77b4", "obstacle", m.obstacle_m},
            Curve{&PlotClearance::self_m, "#2ca02c", "self", m.self_m},
            Curve{&PlotClearance::arm_m, "#9467bd", "arm", std::nullopt}}) {
        svg << "<polyline fill=\"none\" stroke=\"" << curve.color
            << "\" stroke-width=\"1.5\" class=\"clearance\" points=\"";
        for (const PlotClearance& c : m.clearance) {
          svg << number(a.px(offset + c.t)) << ","
              << number(a.py(std::clamp(c.*curve.value, a.ymin, a.ymax))) << " ";
        }
        svg << "\"><title>" << escape(m.label) << ": " << curve.name;
        if (curve.certified) svg << ", certified minimum " << number(*curve.certified) << " m";
        svg << "</title></polyline>\n";
      }
    }
    if (!m.trajectory->samples.empty()) offset += m.trajectory->samples.back().t;
  }
  svg << "</svg>\n";
  return svg.str();
}

std::string toolPathsSvg(const robot::RobotModel& model, std::span<const PlotManeuver> maneuvers) {
  checkSizes(model, maneuvers);
  robot::KinematicsWorkspace ws(model);
  const std::size_t tools = model.tools().size();
  std::vector<std::vector<Eigen::Vector3d>> paths(tools);
  Eigen::AlignedBox3d box;
  for (const PlotManeuver& m : maneuvers) {
    for (const planning::TimedSample& s : m.trajectory->samples) {
      robot::forwardKinematics(model, ws, s.q);
      for (std::size_t k = 0; k < tools; ++k) {
        const robot::Tool& tool = model.tools()[k];
        paths[k].push_back((ws.X_WL(tool.link) * tool.X_LT).translation());
        box.extend(paths[k].back());
      }
    }
  }
  constexpr double kW = 700.0, kTop = 30.0;
  if (box.isEmpty()) box = Eigen::AlignedBox3d(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones());
  const double span = std::max({box.sizes().x(), box.sizes().y(), 1e-3});
  const double scale = (kW - 40.0) / span;
  const double height = std::max(box.sizes().y(), 1e-3) * scale + kTop + 40.0;
  // Equal scales on x and y: the paths keep their shape.
  const double y_span = std::max(box.sizes().y(), 1e-3);
  const Axes a{20.0,          kTop,
               span * scale,  y_span * scale,
               box.min().x(), box.min().x() + span,
               box.min().y(), box.min().y() + y_span};
  std::ostringstream svg;
  svg << header(kW, height, "tool paths");
  svg << "<text x=\"20\" y=\"16\">Tool-centre paths seen from above (x right, y up, m)</text>\n";
  for (std::size_t k = 0; k < tools; ++k) {
    svg << "<polyline fill=\"none\" stroke=\"" << kColors[k % 6] << "\" class=\"tool\" points=\"";
    for (const Eigen::Vector3d& p : paths[k]) {
      svg << number(a.px(p.x())) << "," << number(a.py(p.y())) << " ";
    }
    svg << "\"><title>" << escape(model.tools()[k].name) << "</title></polyline>\n";
  }
  for (std::size_t k = 0; k < tools; ++k) {
    svg << "<text x=\"" << 20 + 160 * k << "\" y=\"" << height - 10 << "\" fill=\""
        << kColors[k % 6] << "\">" << escape(model.tools()[k].name) << "</text>\n";
  }
  svg << "</svg>\n";
  return svg.str();
}

std::vector<std::filesystem::path> writeAssemblyPlots(const robot::RobotModel& model,
                                                      std::span<const PlotManeuver> maneuvers,
                                                      double target_m,
                                                      const std::filesystem::path& dir) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) throw std::runtime_error("cannot create '" + dir.string() + "'");
  const std::vector<std::pair<std::string, std::string>> files = {
      {"joints.svg", jointPlotSvg(model, maneuvers, JointQuantity::kPosition)},
      {"velocities.svg", jointPlotSvg(model, maneuvers, JointQuantity::kVelocity)},
      {"clearance.svg", clearancePlotSvg(maneuvers, target_m)},
      {"tool_paths.svg", toolPathsSvg(model, maneuvers)}};
  std::vector<std::filesystem::path> written;
  for (const auto& [name, content] : files) {
    const std::filesystem::path file = dir / name;
    std::ofstream out(file);
    out << content;
    if (!out) throw std::runtime_error("cannot write '" + file.string() + "'");
    written.push_back(file);
  }
  return written;
}

}  // namespace cast::api
