// cast: the command-line front of CAST. Every command prints JSON (or a table) on stdout; bad
// arguments exit with status 2 and one line on stderr, a failed plan with status 3, internal
// failures with status 1. See docs/CLI.md.

#include "arguments.hpp"
#include "cable_commands.hpp"
#include "cast/api/plan_options.hpp"
#include "execute_command.hpp"
#include "geometry_commands.hpp"
#include "plan_commands.hpp"
#include "robot_commands.hpp"

#include <exception>
#include <iostream>
#include <span>
#include <string>
#include <vector>

namespace {

constexpr const char* kUsage = R"(usage: cast COMMAND [OPTIONS]

commands:
  robot show [--robot bar_lab|PATH.urdf] [--package-dir NAME=DIR]... [--srdf PATH]
                                              the robot model as JSON
  fk [--robot ...] --joints v1,...,vN [--link NAME]...
                                              link poses (world frame, metres)
  spheres [--robot ...] [--package-dir ...] [--srdf ...] [--joints v1,...,vN]  the sphere model (world frame) and its quality
  field SCENE.json [--cell 0.02] --query x,y,z [--query ...]
                                              a scene's signed distance field at points
  plan REQUEST.json                           plan one motion (API.md's plan request, inline
                                              scene); prints the plan answer
  assemble ASSEMBLY.json [--format json|table] [--out DIR] [--plots DIR] [--execute HZ]
                                              run an assembly sequence; --out writes each
                                              maneuver's compas_fab trajectory to DIR, --plots
                                              the SVG plots (joints, velocities, clearance,
                                              tool paths) to DIR, --execute executes every
                                              planned maneuver on the simulated cell with
                                              measurements at HZ (tables: --format table)
  assembly from-timber MODEL.json [--units mm|m] [--robot ...] [--cell CELL.json] [--out FILE]
                                              the assembly file (for assemble) that builds a
                                              compas_timber TimberModel in the cell: beams from
                                              a rack, held and nailed (docs/timber.md)
  execute --url URL (--assembly ID | PLAN...) [--rate 10] [--format json|table]
          [--token T] [--robot ...]
                                              execute stored plans of a running cast-server on
                                              the simulated cell, streaming its measurements
    the simulated cell (execute, assemble --execute): [--seed 1] [--following-error 0.02]
          [--bumps 0.1] [--bump 0.03] [--drop 0.02]  (servo lag per speed in s, bumps per s,
                                              bump size in m, fraction of readings dropped)
  cable simulate [--robot ...] --arm GROUP [--samples 4096] [--seed 1] [--nodes 10] --out FILE
                 [--out-up FILE] [--setting model|paper]
                                              rest shapes of an arm's cable housing (XPBD), from
                                              a hanging start and optionally a standing one;
                                              paper: the seed paper's housing (link_3 to link_6,
                                              1.25 m, EI 0.6) without contacts
  cable train DATA [DATA_UP] [--hidden 32,32] [--seed 1] [--out FILE]
                                              train the housing's network on simulated data
                                              (one branch per data file)
  cable envelope [--robot ...] --arm GROUP [--q6 24] [--directions 192] [--sectors 12]
                 [--overlap 2] [--bins 48] [--starts 3] [--spheres 16] [--margin 0.03]
                 [--threads 0] [--out FILE]
                                              the conservative sphere volume of an arm's
                                              enveloped housing (the wrist-to-tool loop), one
                                              set of spheres per joint-6 sector and bin of
                                              gravity directions
  options                                     the plan options (name, type, default, accepted
                                              values, unit, meaning) as docs/API.md's table
  help                                        this text

See docs/CLI.md for the output formats.
)";

int dispatch(const std::vector<std::string>& args) {
  using cast::cli::UsageError;
  if (args.empty()) throw UsageError("missing command (try 'cast help')");
  const std::string& command = args[0];
  const std::span<const std::string> rest(args.begin() + 1, args.end());
  if (command == "help" || command == "--help" || command == "-h") {
    std::cout << kUsage;
    return 0;
  }
  if (command == "robot") {
    if (rest.empty() || rest[0] != "show") {
      throw UsageError("robot: expected 'robot show' (try 'cast help')");
    }
    return cast::cli::runRobotShow(rest.subspan(1));
  }
  if (command == "cable") {
    if (!rest.empty() && rest[0] == "simulate") return cast::cli::runCableSimulate(rest.subspan(1));
    if (!rest.empty() && rest[0] == "train") return cast::cli::runCableTrain(rest.subspan(1));
    if (!rest.empty() && rest[0] == "envelope") return cast::cli::runCableEnvelope(rest.subspan(1));
    throw UsageError(
        "cable: expected 'cable simulate', 'cable train' or 'cable envelope' (try 'cast help')");
  }
  if (command == "options") {
    if (!rest.empty()) throw UsageError("options: takes no arguments, got '" + rest[0] + "'");
    std::cout << cast::api::planOptionsMarkdown();
    return 0;
  }
  if (command == "fk") return cast::cli::runForwardKinematics(rest);
  if (command == "spheres") return cast::cli::runSpheres(rest);
  if (command == "field") return cast::cli::runField(rest);
  if (command == "plan") return cast::cli::runPlan(rest);
  if (command == "assemble") return cast::cli::runAssemble(rest);
  if (command == "assembly") {
    if (rest.empty() || rest[0] != "from-timber") {
      throw UsageError("assembly: expected 'assembly from-timber' (try 'cast help')");
    }
    return cast::cli::runAssemblyFromTimber(rest.subspan(1));
  }
  if (command == "execute") return cast::cli::runExecute(rest);
  throw UsageError("unknown command '" + command + "' (try 'cast help')");
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return dispatch(std::vector<std::string>(argv + 1, argv + argc));
  } catch (const cast::cli::UsageError& e) {
    std::cerr << "cast: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "cast: internal error: " << e.what() << "\n";
    return 1;
  }
}
