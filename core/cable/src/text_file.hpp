#pragma once
// The cable module's text files (data and models): a reader of "<key> <values...>" lines whose
// errors name the file and line, and writing through a temporary renamed into place.

#include "cast/cable/cable_dataset.hpp"

#include <filesystem>
#include <functional>
#include <istream>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

namespace cast::cable::text_file {

class LineReader {
 public:
  LineReader(std::istream& in, std::filesystem::path file) : in_(in), file_(std::move(file)) {}

  /// @throws CableFileError "<file>:<line>: <what>".
  [[noreturn]] void fail(const std::string& what) const;

  /// The fields after the key of the next line, which must start with `key`.
  std::istringstream next(const std::string& key);
  /// The next line's fields, whatever they are.
  std::istringstream plain();
  int line() const { return line_; }

  /// Exactly `count` values from `fields` (named `key` in errors).
  template <typename T>
  std::vector<T> values(std::istringstream& fields, std::size_t count, const std::string& key) {
    std::vector<T> result(count);
    for (T& value : result) {
      if (!(fields >> value)) fail("'" + key + "' needs " + std::to_string(count) + " values");
    }
    std::string extra;
    if (fields >> extra) fail("'" + key + "' has more than " + std::to_string(count) + " values");
    return result;
  }
  template <typename T>
  T value(const std::string& key) {
    std::istringstream fields = next(key);
    return values<T>(fields, 1, key)[0];
  }

 private:
  std::istream& in_;
  std::filesystem::path file_;
  int line_ = 0;
};

/// Writes `file` through `write` into file.tmp and renames it; nothing is left behind on failure.
/// @throws CableFileError naming the file.
void writeAtomically(const std::filesystem::path& file,
                     const std::function<void(std::ostream&)>& write);

}  // namespace cast::cable::text_file
