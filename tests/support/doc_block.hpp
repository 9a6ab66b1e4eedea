#pragma once
// The generated blocks of the docs: the text between "<!-- NAME:begin ... -->" and
// "<!-- NAME:end -->" in a Markdown file, so that a test can compare a table the code renders
// with the one a page shows (and print the block to paste when they differ).

#include <fstream>
#include <optional>
#include <sstream>
#include <string>

namespace cast::testing {

/// The lines between the two markers of `name` in `file` (each line with its newline), or
/// nothing when the file or a marker is missing.
inline std::optional<std::string> docBlock(const std::string& file, const std::string& name) {
  std::ifstream in(file);
  if (!in) return std::nullopt;
  std::stringstream text;
  text << in.rdbuf();
  const std::string all = text.str();
  const std::size_t begin = all.find("<!-- " + name + ":begin");
  const std::size_t end = all.find("<!-- " + name + ":end -->");
  if (begin == std::string::npos || end == std::string::npos || end < begin) return std::nullopt;
  const std::size_t first = all.find('\n', begin);
  if (first == std::string::npos || first + 1 > end) return std::nullopt;
  return all.substr(first + 1, end - first - 1);
}

}  // namespace cast::testing
