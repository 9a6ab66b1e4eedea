#pragma once
// `cast execute`: executes stored plans of a running cast-server on the simulated cell, streaming
// the cell's measurements to the server over HTTP and following the remainders it offers (what a
// cell controller does; the hardware is the only simulated part). Progress goes to stderr,
// the tables (or JSON) to stdout. Exit status: 0 done, 2 bad arguments, 1 the server failed.

#include <span>
#include <string>

namespace cast::cli {

/// cast execute --url URL [--token T] [--robot bar_lab|PATH.urdf] (--assembly ID | PLAN...)
///              [--rate 10] [--seed 1] [--format json|table]
int runExecute(std::span<const std::string> args);

}  // namespace cast::cli
