#pragma once
// `cast plan` and `cast assemble`: one motion, or a whole assembly sequence, planned offline
// (no server) from the JSON bodies of API.md. Progress goes to stderr, results to stdout.
// Exit status: 0 succeeded, 3 planning failed (the answer says why), 2 bad input, 1 internal.

#include <span>
#include <string>

namespace cast::cli {

/// cast plan REQUEST.json
int runPlan(std::span<const std::string> args);

/// cast assemble ASSEMBLY.json [--format json|table] [--out DIR]
int runAssemble(std::span<const std::string> args);

/// `cast assembly from-timber MODEL.json [--units mm|m] [--robot ...] [--cell CELL.json]
/// [--out FILE]`: the assembly file that builds a compas_timber model (docs/timber.md).
int runAssemblyFromTimber(std::span<const std::string> args);

}  // namespace cast::cli
