#pragma once
// A shell command run to its end, as a user runs a CAST binary: its exit status, stdout and
// stderr (the CLI tests, and `cast execute` against the server).

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace cast::testing {

struct CommandRun {
  int status = -1;  ///< the exit status; -1 when it did not exit normally
  std::string out, err;
};

inline CommandRun runCommand(const std::string& command) {
  const auto dir = std::filesystem::temp_directory_path();
  const std::string tag = std::to_string(::getpid());
  const auto out = dir / ("cast_command_out_" + tag);
  const auto err = dir / ("cast_command_err_" + tag);
  CommandRun run;
  const int raw = std::system((command + " >" + out.string() + " 2>" + err.string()).c_str());
  run.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  for (const auto& [file, text] : {std::pair{out, &run.out}, std::pair{err, &run.err}}) {
    std::ifstream in(file);
    std::ostringstream read;
    read << in.rdbuf();
    *text = read.str();
    std::filesystem::remove(file);
  }
  return run;
}

}  // namespace cast::testing
