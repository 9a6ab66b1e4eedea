#pragma once
// A fresh temporary directory, removed with everything in it when the object goes: a test's
// database file, a server's data directory.

#include <stdlib.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>

namespace cast::testing {

class TempDir {
 public:
  /// A new directory named `prefix` + 6 random characters in the system's temporary directory.
  explicit TempDir(const std::string& prefix = "cast_test_") {
    std::string pattern = (std::filesystem::temp_directory_path() / (prefix + "XXXXXX")).string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace cast::testing
