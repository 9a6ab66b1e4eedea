#pragma once
// The content hash that names what CAST keeps by content: stored meshes, cached fields, fitted
// robot geometry.

#include <string>
#include <string_view>

namespace cast::common {

/// SHA-256 of `bytes` as 64 lower-case hex digits.
std::string sha256Hex(std::string_view bytes);

}  // namespace cast::common
