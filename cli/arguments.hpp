#pragma once
// Command-line parsing for the `cast` tool: options of the form --name VALUE (repeatable where a
// command allows it), positional arguments, and the typed UsageError that main() turns into
// exit status 2 with one line on stderr.

#include "cast/cable/cable_models.hpp"
#include "cast/robot/robot_model.hpp"

#include <Eigen/Core>

#include <map>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace cast::cli {

/// Bad arguments: main() prints "cast: <what()>" and exits with status 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Arguments {
 public:
  /// Splits `args` into options and positionals. Only options in `allowed` (without the leading
  /// dashes) are accepted; each takes one value. @throws UsageError.
  Arguments(std::span<const std::string> args, const std::vector<std::string>& allowed);

  std::optional<std::string> value(const std::string& option) const;
  std::vector<std::string> values(const std::string& option) const;
  const std::vector<std::string>& positionals() const { return positionals_; }

 private:
  std::multimap<std::string, std::string> options_;
  std::vector<std::string> positionals_;
};

/// "bar_lab" (a built-in id) or a path to a .urdf file, its package:// folders given as
/// --package-dir NAME=DIR values (else looked for by name beside the URDF, urdf_loader.hpp) and
/// its groups also from an SRDF file (--srdf).
/// @throws UsageError naming the robot, or the --package-dir value that is not NAME=DIR.
std::shared_ptr<const robot::RobotModel> loadRobotArgument(
    const std::optional<std::string>& robot, const std::vector<std::string>& package_dirs = {},
    const std::optional<std::string>& srdf = {});

/// The folder of a --robot argument's files (cable models, envelopes): a URDF's own folder, or
/// the built-in robot's.
std::filesystem::path robotFolder(const std::string& robot);

/// The learned cable models of the robot named as loadRobotArgument takes it: from the built-in
/// robot's folder, or the folder of the .urdf file (cable::findCableModels; null when it has
/// none). @throws UsageError naming the robot for a broken or partial set of model files.
std::shared_ptr<const cable::CableModels> cableModelsArgument(const std::string& robot,
                                                              const robot::RobotModel& model);

/// The plan options' "cable": true needs cable models. @throws UsageError ("FILE: /options/cable:
/// ...") when `required` and there are none.
void checkCableOption(bool required, const std::shared_ptr<const cable::CableModels>& cables,
                      const robot::RobotModel& model, const std::string& file);

/// "v1,...,vN" with exactly `dof` finite numbers. @throws UsageError ("--joints: expected 18
/// joint values, got 17").
Eigen::VectorXd parseJointValues(const std::string& text, int dof);

/// A rate in Hz within 1-1000. @throws UsageError ("--rate: expected a rate in Hz within 1-1000,
/// got 'fast'").
double parseRate(const std::string& text, const std::string& option);

/// The value of --`option` as a non-negative integer, or `fallback` when it is not given.
/// @throws UsageError naming the option for anything else.
int nonNegativeInteger(const Arguments& arguments, const std::string& option, int fallback);

}  // namespace cast::cli
