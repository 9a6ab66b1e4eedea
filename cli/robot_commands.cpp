#include "robot_commands.hpp"

#include "arguments.hpp"
#include "cast/api/robot_json.hpp"
#include "cast/robot/kinematics.hpp"

#include <nlohmann/json.hpp>

#include <iostream>

namespace cast::cli {

int runRobotShow(std::span<const std::string> args) {
  const Arguments arguments(args, {"robot", "package-dir", "srdf"});
  if (!arguments.positionals().empty()) {
    throw UsageError("robot show: unexpected argument '" + arguments.positionals().front() + "'");
  }
  const auto model = loadRobotArgument(arguments.value("robot"), arguments.values("package-dir"),
                                       arguments.value("srdf"));
  std::cout << api::robotJson(*model).dump(2) << "\n";
  return 0;
}

int runForwardKinematics(std::span<const std::string> args) {
  const Arguments arguments(args, {"robot", "package-dir", "srdf", "joints", "link"});
  if (!arguments.positionals().empty()) {
    throw UsageError("fk: unexpected argument '" + arguments.positionals().front() + "'");
  }
  const auto model = loadRobotArgument(arguments.value("robot"), arguments.values("package-dir"),
                                       arguments.value("srdf"));
  const std::optional<std::string> joints = arguments.value("joints");
  if (!joints) throw UsageError("fk: --joints v1,...,vN is required");
  const Eigen::VectorXd q = parseJointValues(*joints, model->dof());

  std::vector<int> links;
  for (const std::string& name : arguments.values("link")) {
    const std::optional<int> link = model->findLink(name);
    if (!link) throw UsageError("--link: unknown link '" + name + "'");
    links.push_back(*link);
  }
  if (links.empty()) {
    for (std::size_t l = 0; l < model->links().size(); ++l) links.push_back(static_cast<int>(l));
  }

  robot::KinematicsWorkspace ws(*model);
  robot::forwardKinematics(*model, ws, q);
  std::cout << api::linkPosesJson(*model, ws, links).dump(2) << "\n";
  return 0;
}

}  // namespace cast::cli
