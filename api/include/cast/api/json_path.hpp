#pragma once
// JSON pointers (RFC 6901) for error paths ("/objects/2/mesh/data/vertex/7"): every ApiError
// names the offending field this way.

#include <cstddef>
#include <string>
#include <string_view>

namespace cast::api {

/// `path` + "/" + `key`, with "~" and "/" in the key escaped as "~0" and "~1".
inline std::string jsonPointerChild(std::string_view path, std::string_view key) {
  std::string out(path);
  out.reserve(out.size() + key.size() + 1);
  out.push_back('/');
  for (char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out.push_back(c);
    }
  }
  return out;
}

/// `path` + "/" + the array index.
inline std::string jsonPointerChild(std::string_view path, std::size_t index) {
  return std::string(path) + "/" + std::to_string(index);
}

}  // namespace cast::api
