#include "text_file.hpp"

#include <fstream>
#include <system_error>

namespace cast::cable::text_file {

void LineReader::fail(const std::string& what) const {
  throw CableFileError(file_.string() + ":" + std::to_string(line_) + ": " + what);
}

std::istringstream LineReader::next(const std::string& key) {
  std::string text;
  ++line_;
  if (!std::getline(in_, text)) fail("missing '" + key + "' line");
  std::istringstream fields(text);
  std::string found;
  fields >> found;
  if (found != key) fail("expected '" + key + "', found '" + found + "'");
  return fields;
}

std::istringstream LineReader::plain() {
  std::string text;
  ++line_;
  if (!std::getline(in_, text)) fail("unexpected end of file");
  return std::istringstream(text);
}

void writeAtomically(const std::filesystem::path& file,
                     const std::function<void(std::ostream&)>& write) {
  const std::filesystem::path temporary = file.string() + ".tmp";
  std::error_code ignored;
  {
    std::ofstream out(temporary);
    if (out) write(out);
    out.flush();
    if (!out) {
      std::filesystem::remove(temporary, ignored);
      throw CableFileError("cannot write " + file.string());
    }
  }
  std::error_code error;
  std::filesystem::rename(temporary, file, error);
  if (error) {
    std::filesystem::remove(temporary, ignored);
    throw CableFileError("cannot write " + file.string());
  }
}

}  // namespace cast::cable::text_file
