#pragma once
// Base64 for the tests and benchmarks that send mesh files as API.md's {"format", "data_base64"}.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

namespace cast::testing {

/// Standard base64 with padding (RFC 4648).
inline std::string base64Encode(std::span<const std::byte> bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const auto v = std::to_integer<std::uint32_t>(bytes[i]) << 16 |
                   std::to_integer<std::uint32_t>(bytes[i + 1]) << 8 |
                   std::to_integer<std::uint32_t>(bytes[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out.push_back(kAlphabet[(v >> s) & 63u]);
  }
  if (i + 1 == bytes.size()) {
    const auto v = std::to_integer<std::uint32_t>(bytes[i]) << 16;
    out += {kAlphabet[(v >> 18) & 63u], kAlphabet[(v >> 12) & 63u], '=', '='};
  } else if (i + 2 == bytes.size()) {
    const auto v = std::to_integer<std::uint32_t>(bytes[i]) << 16 |
                   std::to_integer<std::uint32_t>(bytes[i + 1]) << 8;
    out += {kAlphabet[(v >> 18) & 63u], kAlphabet[(v >> 12) & 63u], kAlphabet[(v >> 6) & 63u], '='};
  }
  return out;
}

}  // namespace cast::testing
