#include "arguments.hpp"

#include "cast/api/text_list.hpp"
#include "cast/cable/cable_dataset.hpp"
#include "cast/cable/cable_model.hpp"
#include "cast/robot/builtin_robots.hpp"
#include "cast/robot/urdf_loader.hpp"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>

namespace cast::cli {

Arguments::Arguments(std::span<const std::string> args, const std::vector<std::string>& allowed) {
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (!arg.starts_with("--")) {
      positionals_.push_back(arg);
      continue;
    }
    std::string name = arg.substr(2);
    std::optional<std::string> inline_value;
    if (const std::size_t eq = name.find('='); eq != std::string::npos) {
      inline_value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    if (std::find(allowed.begin(), allowed.end(), name) == allowed.end()) {
      throw UsageError("unknown option '--" + name + "'");
    }
    if (inline_value) {
      options_.emplace(name, *inline_value);
    } else if (i + 1 < args.size()) {
      options_.emplace(name, args[++i]);
    } else {
      throw UsageError("option '--" + name + "' needs a value");
    }
  }
}

std::optional<std::string> Arguments::value(const std::string& option) const {
  const auto count = options_.count(option);
  if (count > 1) throw UsageError("option '--" + option + "' given more than once");
  if (count == 0) return std::nullopt;
  return options_.find(option)->second;
}

std::vector<std::string> Arguments::values(const std::string& option) const {
  std::vector<std::string> out;
  auto [begin, end] = options_.equal_range(option);
  for (auto it = begin; it != end; ++it) out.push_back(it->second);
  return out;
}

std::shared_ptr<const robot::RobotModel> loadRobotArgument(
    const std::optional<std::string>& robot, const std::vector<std::string>& package_dirs,
    const std::optional<std::string>& srdf) {
  const std::string name = robot.value_or(std::string(robot::kDefaultRobot));
  robot::UrdfOptions options;
  for (const std::string& entry : package_dirs) {
    const std::size_t equals = entry.find('=');
    if (equals == 0 || equals == std::string::npos || equals + 1 == entry.size()) {
      throw UsageError("--package-dir: expected NAME=DIR, got '" + entry + "'");
    }
    options.package_dirs[entry.substr(0, equals)] = entry.substr(equals + 1);
  }
  const bool file = name.ends_with(".urdf") || name.find('/') != std::string::npos;
  if (!file && !package_dirs.empty()) {
    throw UsageError("--package-dir: only for a --robot given as a .urdf file");
  }
  if (srdf) {
    if (!file) throw UsageError("--srdf: only for a --robot given as a .urdf file");
    options.srdf_file = *srdf;
  }
  try {
    if (file) {
      std::vector<std::string> warnings;
      auto model = robot::loadRobotModelFile(name, options, &warnings);
      for (const std::string& warning : warnings) {
        std::cerr << "cast: --robot " << name << ": warning: " << warning << "\n";
      }
      return model;
    }
    return robot::loadBuiltinRobot(name);
  } catch (const robot::UrdfError& e) {
    throw UsageError("--robot " + name + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw UsageError("--robot: " + std::string(e.what()));
  }
}

std::filesystem::path robotFolder(const std::string& robot) {
  const bool file = robot.ends_with(".urdf") || robot.find('/') != std::string::npos;
  return file ? std::filesystem::path(robot).parent_path() : robot::builtinRobotsDir() / robot;
}

std::shared_ptr<const cable::CableModels> cableModelsArgument(const std::string& robot,
                                                              const robot::RobotModel& model) {
  try {
    return cable::findCableModels(model, robotFolder(robot));
  } catch (const cable::CableFileError& e) {
    throw UsageError("--robot " + robot + ": " + e.what());
  }
}

void checkCableOption(bool required, const std::shared_ptr<const cable::CableModels>& cables,
                      const robot::RobotModel& model, const std::string& file) {
  if (required && !cables) {
    throw UsageError(file + ": /options/cable: robot '" + model.name() +
                     "' has no cable models, so its cables cannot be kept clear; omit cable or "
                     "set it to false");
  }
}

Eigen::VectorXd parseJointValues(const std::string& text, int dof) {
  const std::vector<std::string> items = api::splitCommas(text);
  if (static_cast<int>(items.size()) != dof) {
    throw UsageError("--joints: expected " + std::to_string(dof) + " joint values, got " +
                     std::to_string(items.size()));
  }
  Eigen::VectorXd q(dof);
  for (int i = 0; i < dof; ++i) {
    const std::optional<double> value = api::finiteNumber(items[i]);
    if (!value) {
      throw UsageError("--joints: value " + std::to_string(i + 1) + " ('" + items[i] +
                       "') is not a finite number");
    }
    q[i] = *value;
  }
  return q;
}

int nonNegativeInteger(const Arguments& arguments, const std::string& option, int fallback) {
  const std::optional<std::string> text = arguments.value(option);
  if (!text) return fallback;
  std::size_t used = 0;
  int value = 0;
  try {
    value = std::stoi(*text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text->size() || value < 0) {
    throw UsageError("--" + option + ": expected a non-negative integer, got '" + *text + "'");
  }
  return value;
}

double parseRate(const std::string& text, const std::string& option) {
  char* end = nullptr;
  const double rate = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !(rate >= 1.0) || rate > 1000.0) {
    throw UsageError(option + ": expected a rate in Hz within 1-1000, got '" + text + "'");
  }
  return rate;
}

}  // namespace cast::cli
