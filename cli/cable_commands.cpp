#include "cable_commands.hpp"

#include "arguments.hpp"
#include "cast/cable/cable_dataset.hpp"
#include "cast/cable/cable_envelope.hpp"
#include "cast/cable/cable_simulation.hpp"
#include "cast/cable/cable_training.hpp"
#include "cast/robot/builtin_robots.hpp"
#include "cast/robot/robot_spheres.hpp"
#include "cast/robot/self_collision_pairs.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

namespace cast::cli {
namespace {

int cableOfGroup(const robot::RobotModel& model, const std::string& group) {
  std::string known;
  for (std::size_t c = 0; c < model.cables().size(); ++c) {
    const robot::Cable& cable = model.cables()[c];
    if (cable.model != robot::Cable::Model::kCurve) continue;
    if (cable.group == group) return static_cast<int>(c);
    known += (known.empty() ? "" : ", ") + cable.group;
  }
  throw UsageError("--arm: " + model.name() + " has no learned cable on '" + group +
                   "' (learned cables on: " + (known.empty() ? "none" : known) + ")");
}

// The seed paper's setting, for comparing with its Tables I and II: the housing of the old
// routing (link_3 (0.1, 0, 0.05) to link_6 (0, 0, 0.1), rest length 1.25 m, EI 0.6 N m^2) hanging
// free of the arm. A copy of the model carries it; the model planning loads is not touched.
std::shared_ptr<const robot::RobotModel> withPaperCable(const robot::RobotModel& model, int cable) {
  std::vector<robot::Cable> cables(model.cables().begin(), model.cables().end());
  robot::Cable& c = cables[static_cast<std::size_t>(cable)];
  auto link = [&](const std::string& suffix) {
    const std::string name = c.group + "_" + suffix;
    const std::optional<int> index = model.findLink(name);
    if (!index)
      throw UsageError("--setting paper: " + model.name() + " has no link '" + name + "'");
    return *index;
  };
  c.link_a = link("link_3");
  c.p_a = Eigen::Vector3d(0.1, 0.0, 0.05);
  c.link_b = link("link_6");
  c.p_b = Eigen::Vector3d(0.0, 0.0, 0.1);
  c.rest_length_m = 1.25;
  c.bending_stiffness_Nm2 = 0.6;
  return std::make_shared<const robot::RobotModel>(
      model.name(), std::vector<robot::Link>(model.links().begin(), model.links().end()),
      std::vector<robot::Joint>(model.joints().begin(), model.joints().end()),
      std::vector<robot::Group>(model.groups().begin(), model.groups().end()),
      std::vector<robot::Tool>(model.tools().begin(), model.tools().end()), std::move(cables));
}

int envelopeOfGroup(const robot::RobotModel& model, const std::string& group) {
  std::string known;
  for (std::size_t c = 0; c < model.cables().size(); ++c) {
    const robot::Cable& cable = model.cables()[c];
    if (cable.model != robot::Cable::Model::kEnvelope) continue;
    if (cable.group == group) return static_cast<int>(c);
    known += (known.empty() ? "" : ", ") + cable.group;
  }
  throw UsageError("--arm: " + model.name() + " has no enveloped cable on '" + group +
                   "' (enveloped cables on: " + (known.empty() ? "none" : known) + ")");
}

double nonNegativeNumber(const Arguments& arguments, const std::string& option, double fallback) {
  const std::optional<std::string> text = arguments.value(option);
  if (!text) return fallback;
  std::size_t used = 0;
  double value = -1.0;
  try {
    value = std::stod(*text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text->size() || !std::isfinite(value) || value < 0.0) {
    throw UsageError("--" + option + ": expected a finite number >= 0, got '" + *text + "'");
  }
  return value;
}

}  // namespace

int runCableEnvelope(std::span<const std::string> args) {
  const Arguments arguments(args, {"robot", "arm", "q6", "directions", "sectors", "overlap", "bins",
                                   "starts", "spheres", "margin", "threads", "out"});
  if (!arguments.positionals().empty()) {
    throw UsageError("cable envelope: unexpected argument '" + arguments.positionals().front() +
                     "'");
  }
  const std::optional<std::string> arm = arguments.value("arm");
  if (!arm) throw UsageError("cable envelope: --arm GROUP is required (e.g. robot1)");
  const auto model = loadRobotArgument(arguments.value("robot"));
  const int cable = envelopeOfGroup(*model, *arm);
  const std::string& name = model->cables()[static_cast<std::size_t>(cable)].name;
  cable::EnvelopeOptions options;
  options.q6_samples = nonNegativeInteger(arguments, "q6", options.q6_samples);
  options.directions = nonNegativeInteger(arguments, "directions", options.directions);
  options.sectors = nonNegativeInteger(arguments, "sectors", options.sectors);
  options.sector_overlap = nonNegativeInteger(arguments, "overlap", options.sector_overlap);
  options.bins = nonNegativeInteger(arguments, "bins", options.bins);
  options.starts = nonNegativeInteger(arguments, "starts", options.starts);
  options.spheres = nonNegativeInteger(arguments, "spheres", options.spheres);
  options.margin_m = nonNegativeNumber(arguments, "margin", options.margin_m);
  options.threads = nonNegativeInteger(arguments, "threads", 0);
  for (const auto& [option, value] : {std::pair<const char*, int>{"q6", options.q6_samples},
                                      {"directions", options.directions},
                                      {"sectors", options.sectors},
                                      {"bins", options.bins},
                                      {"spheres", options.spheres}}) {
    if (value < 1 || value > 4096)
      throw UsageError(std::string("--") + option + ": expected 1..4096");
  }
  if (options.starts < 1 || options.starts > 3) throw UsageError("--starts: expected 1..3");
  if (2 * options.sector_overlap + 1 > options.sectors) {
    throw UsageError("--overlap: expected 0.." + std::to_string((options.sectors - 1) / 2) +
                     " for " + std::to_string(options.sectors) + " sectors");
  }
  if (options.threads > 1024) throw UsageError("--threads: expected 0..1024");
  if (options.margin_m > 0.5) throw UsageError("--margin: expected 0..0.5 m");
  const std::filesystem::path out = arguments.value("out").value_or(
      (robot::builtinRobotsDir() / model->name() / (name + ".envelope")).string());

  std::cerr << "cast: fitting spheres of " << model->name() << ", simulating " << name << " at "
            << options.starts * options.q6_samples * options.directions << " + "
            << options.starts * options.heldout_q6_samples * options.heldout_directions
            << " held-out shapes...\n";
  const robot::RobotSpheres spheres = robot::fitRobotSpheres(*model);
  const auto start = std::chrono::steady_clock::now();
  const cable::CableEnvelope envelope = cable::buildCableEnvelope(*model, spheres, cable, options);
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  cable::writeCableEnvelope(out, envelope);
  const cable::CableEnvelopeFigures& f = envelope.figures;
  double largest = 0.0;
  std::size_t spheres_per_bin = 0;
  for (const cable::EnvelopeBin& bin : envelope.bins) {
    spheres_per_bin = std::max(spheres_per_bin, bin.spheres.size());
    for (const geometry::Sphere& s : bin.spheres) largest = std::max(largest, s.radius);
  }
  nlohmann::json summary = {
      {"robot", envelope.robot},
      {"cable", envelope.cable},
      {"link", envelope.link},
      {"file", out.string()},
      {"sectors", envelope.sectors},
      {"sector_overlap", f.sector_overlap},
      {"bins", envelope.bins.size()},
      {"cone_half_angle_rad", f.cone_half_angle_rad},
      {"spheres_per_bin", spheres_per_bin},
      {"largest_radius_m", largest},
      {"shapes", f.starts * f.q6_samples * f.directions},
      {"starts", f.starts},
      {"q6_samples", f.q6_samples},
      {"directions", f.directions},
      {"margin_m", f.margin_m},
      {"not_rested", f.not_rested},
      {"jammed", f.jammed},
      {"heldout_jammed", f.heldout_jammed},
      {"taut", f.taut},
      {"build_min_slack_m", f.build_min_slack_m},
      {"heldout_shapes", f.starts * f.heldout_q6_samples * f.heldout_directions},
      {"heldout_min_slack_m", f.heldout_min_slack_m},
      {"heldout_uncovered", f.heldout_uncovered},
      {"wall_s", wall_s},
  };
  std::cout << summary.dump(2) << "\n";
  if (f.taut > 0) {
    std::cerr << "cast: cable envelope: at " << f.taut
              << " samples the hose jammed from every start (pulled over the wrist: a longer "
                 "hose would hang free); their least stretched shapes are covered\n";
  }
  // A volume that leaves a held-out shape outside is not conservative: refuse to call it done.
  if (f.heldout_uncovered > 0) {
    std::cerr
        << "cast: cable envelope: " << f.heldout_uncovered
        << " held-out particles lie outside their bin; raise --margin, --spheres or --directions\n";
    return 1;
  }
  return 0;
}

int runCableSimulate(std::span<const std::string> args) {
  const Arguments arguments(
      args, {"robot", "arm", "samples", "seed", "nodes", "threads", "setting", "out", "out-up"});
  if (!arguments.positionals().empty()) {
    throw UsageError("cable simulate: unexpected argument '" + arguments.positionals().front() +
                     "'");
  }
  const std::optional<std::string> arm = arguments.value("arm");
  if (!arm) throw UsageError("cable simulate: --arm GROUP is required (e.g. robot1)");
  const std::optional<std::string> out = arguments.value("out");
  if (!out) throw UsageError("cable simulate: --out FILE is required");
  const std::optional<std::string> out_up = arguments.value("out-up");
  const auto model = loadRobotArgument(arguments.value("robot"));
  const int cable = cableOfGroup(*model, *arm);
  cable::GenerationOptions options;
  options.samples = nonNegativeInteger(arguments, "samples", options.samples);
  options.seed = static_cast<std::uint64_t>(nonNegativeInteger(arguments, "seed", 1));
  options.nodes = nonNegativeInteger(arguments, "nodes", options.nodes);
  options.threads = nonNegativeInteger(arguments, "threads", 0);
  if (options.samples < 1 || options.samples > 1'000'000) {
    throw UsageError("--samples: expected 1..1000000");
  }
  if (options.threads > 1024) throw UsageError("--threads: expected 0..1024");
  if (options.nodes < 3 || options.nodes > 64) throw UsageError("--nodes: expected 3..64");
  if (out_up) options.starts.push_back(cable::StartBow::kUp);

  const std::string setting = arguments.value("setting").value_or("model");
  if (setting != "model" && setting != "paper") {
    throw UsageError("--setting: expected 'model' or 'paper', got '" + setting + "'");
  }
  // The paper's housing meets no sphere of the arm, so there are no spheres: no contacts, and no
  // self-colliding draw is rejected either.
  std::unique_ptr<cable::CableSimulator> simulator;
  if (setting == "paper") {
    simulator = std::make_unique<cable::CableSimulator>(
        withPaperCable(*model, cable),
        robot::RobotSpheres({}, {}, robot::SphereModelReport{}, robot::SphereModelReport{}),
        std::vector<std::pair<int, int>>{}, cable);
  } else {
    std::cerr << "cast: fitting spheres and self-collision pairs of " << model->name() << "...\n";
    const robot::RobotSpheres spheres = robot::fitRobotSpheres(*model);
    simulator = std::make_unique<cable::CableSimulator>(
        model, spheres, robot::selfCollisionPairs(*model, spheres), cable);
  }
  const auto start = std::chrono::steady_clock::now();
  auto last = start;
  cable::GenerationReport report;
  const std::vector<cable::CableDataset> sets =
      cable::generateDatasets(*simulator, model->name(), options, report, [&](int done) {
        const auto now = std::chrono::steady_clock::now();
        if (done < options.samples && now - last < std::chrono::seconds(1)) return;
        last = now;
        const double elapsed = std::chrono::duration<double>(now - start).count();
        std::fprintf(stderr, "\rcast: cable simulate %s: %d/%d samples (%.0f%%), %.1f s",
                     simulator->cable().name.c_str(), done, options.samples,
                     100.0 * done / options.samples, elapsed);
        if (done == options.samples) std::fprintf(stderr, "\n");
      });
  const cable::CableDataset& data = sets.front();
  cable::writeDataset(*out, data);
  if (out_up) cable::writeDataset(*out_up, sets.back());

  int frames_max = 0;
  double frames_sum = 0.0;
  for (int frames : data.frames) {
    frames_max = std::max(frames_max, frames);
    frames_sum += frames;
  }
  nlohmann::json summary = {
      {"robot", model->name()},
      {"cable", simulator->cable().name},
      {"setting", setting},
      {"file", *out},
      {"fingerprint", cable::fileFingerprint(*out)},
      {"samples", options.samples},
      {"seed", options.seed},
      {"nodes", options.nodes},
      {"particles", data.particles},
      {"rejected_self_colliding", report.rejected_self_colliding},
      {"rejected_attachment_inside", report.rejected_attachment_inside},
      {"rejected_rest_inside", report.rejected_rest_inside},
      {"not_rested", report.not_rested},
      {"branches_apart_over_2cm", out_up ? nlohmann::json(report.branches_apart) : nullptr},
      {"largest_branch_gap_m", out_up ? nlohmann::json(report.largest_branch_gap_m) : nullptr},
      {"frames_mean", frames_sum / options.samples},
      {"frames_max", frames_max},
      {"ms_per_sample", 1e3 * report.simulate_s / options.samples},
      {"wall_s", report.wall_s},
  };
  std::cout << summary.dump(2) << "\n";
  return 0;
}

namespace {

// Each branch's own figures, before combineBranches keeps the worst.
nlohmann::json branchFigures(const std::vector<cable::CableModel>& branches) {
  nlohmann::json out = nlohmann::json::array();
  for (const cable::CableModel& branch : branches) {
    const cable::CableModelFigures& f = branch.figures();
    out.push_back({{"data", f.data_fingerprint},
                   {"epochs", f.epochs},
                   {"best_epoch", f.best_epoch},
                   {"train_rmse_m", f.train_rmse_m},
                   {"test_rmse_m", f.test_rmse_m},
                   {"test_p99_m", f.test_p99_m},
                   {"test_max_m", f.test_max_m}});
  }
  return out;
}

}  // namespace

int runCableTrain(std::span<const std::string> args) {
  const Arguments arguments(args, {"hidden", "seed", "epochs", "patience", "out"});
  const auto files = arguments.positionals();
  if (files.empty() || files.size() > 2) {
    throw UsageError(
        "cable train: expected DATA, or DATA and DATA_UP for two branches (from 'cast cable "
        "simulate --out DATA --out-up DATA_UP')");
  }
  std::vector<cable::CableDataset> sets;
  try {
    for (const std::string& file : files) sets.push_back(cable::readDataset(file));
  } catch (const cable::CableFileError& error) {
    throw UsageError(error.what());
  }
  const cable::CableDataset& data = sets.front();
  const auto model = robot::loadBuiltinRobot(data.robot);
  cable::TrainingOptions options;
  if (const std::optional<std::string> hidden = arguments.value("hidden")) {
    options.hidden.clear();
    std::stringstream widths(*hidden);
    for (std::string width; std::getline(widths, width, ',');) {
      std::size_t used = 0;
      int value = 0;
      try {
        value = std::stoi(width, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != width.size() || value < 1 || value > 1024) {
        throw UsageError("--hidden: expected widths 1..1024 separated by commas, got '" + *hidden +
                         "'");
      }
      options.hidden.push_back(value);
    }
  }
  options.seed = static_cast<std::uint64_t>(nonNegativeInteger(arguments, "seed", 1));
  options.max_epochs = nonNegativeInteger(arguments, "epochs", options.max_epochs);
  options.patience = nonNegativeInteger(arguments, "patience", options.patience);
  if (options.max_epochs < 1 || options.max_epochs > 1'000'000) {
    throw UsageError("--epochs: expected 1..1000000");
  }
  if (options.patience < 1 || options.patience > 1'000'000) {
    throw UsageError("--patience: expected 1..1000000");
  }
  const std::filesystem::path out = arguments.value("out").value_or(
      (robot::builtinRobotsDir() / data.robot / (data.cable + ".cable")).string());

  const auto start = std::chrono::steady_clock::now();
  auto last = start;
  std::vector<cable::CableModel> branches;
  for (std::size_t b = 0; b < sets.size(); ++b) {
    branches.push_back(cable::trainCableModel(
        sets[b], cable::fileFingerprint(files[b]), *model, options,
        [&](const cable::TrainingProgress& p) {
          const auto now = std::chrono::steady_clock::now();
          if (now - last < std::chrono::seconds(1)) return;
          last = now;
          std::fprintf(stderr,
                       "\rcast: cable train %s: epoch %d, training RMSE %.2f cm, validation RMSE "
                       "%.2f cm (best %.2f cm)   ",
                       data.cable.c_str(), p.epoch, 100.0 * std::sqrt(p.train_loss),
                       100.0 * std::sqrt(p.validation_loss),
                       100.0 * std::sqrt(p.best_validation_loss));
        }));
    std::fprintf(stderr, "\n");
  }
  cable::CableModel trained = [&]() {
    try {
      return cable::combineBranches(branches);
    } catch (const std::invalid_argument& error) {
      throw UsageError(std::string("cable train: ") + error.what());
    }
  }();
  cable::writeCableModel(out, trained);
  const cable::CableModelFigures& f = trained.figures();
  nlohmann::json summary = {
      {"cable", trained.cable()},
      {"file", out.string()},
      {"data", f.data_fingerprint},
      {"hidden", trained.network(0).hiddenWidths()},
      {"branches", trained.branches()},
      {"branch_figures", branchFigures(branches)},
      {"nodes", trained.basis().nodes()},
      {"samples",
       {{"train", f.train_samples},
        {"validation", f.validation_samples},
        {"test", f.test_samples}}},
      {"epochs", f.epochs},
      {"best_epoch", f.best_epoch},
      {"train_rmse_m", f.train_rmse_m},
      {"test_rmse_m", f.test_rmse_m},
      {"test_p99_m", f.test_p99_m},
      {"test_max_m", f.test_max_m},
      {"fit_rmse_m", f.fit_rmse_m},
      {"wall_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()},
  };
  std::cout << summary.dump(2) << "\n";
  return 0;
}

}  // namespace cast::cli
