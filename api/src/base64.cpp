#include "cast/api/base64.hpp"

#include "cast/api/api_error.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <string>

namespace cast::api {
namespace {

constexpr std::uint8_t kInvalid = 0xff;

constexpr std::array<std::uint8_t, 256> decodeTable() {
  std::array<std::uint8_t, 256> table{};
  table.fill(kInvalid);
  constexpr std::string_view kAlphabet =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  for (std::size_t i = 0; i < kAlphabet.size(); ++i) {
    table[static_cast<unsigned char>(kAlphabet[i])] = static_cast<std::uint8_t>(i);
  }
  return table;
}

constexpr std::array<std::uint8_t, 256> kDecode = decodeTable();

std::string describe(char c) {
  const auto byte = static_cast<unsigned char>(c);
  if (byte >= 0x21 && byte < 0x7f) return std::string("character '") + c + "'";
  std::array<char, 8> hex{};
  std::snprintf(hex.data(), hex.size(), "0x%02x", byte);
  return std::string("byte ") + hex.data();
}

std::size_t padding(std::string_view text) {
  if (text.size() >= 2 && text.substr(text.size() - 2) == "==") return 2;
  if (!text.empty() && text.back() == '=') return 1;
  return 0;
}

}  // namespace

std::size_t base64DecodedSize(std::string_view text) {
  return text.size() / 4 * 3 - std::min(padding(text), text.size() / 4 * 3);
}

std::vector<std::byte> decodeBase64(std::string_view text, const std::string& path) {
  const auto fail = [&](const std::string& message) {
    throw ApiError(ErrorCode::kInvalidRequest, path, "invalid base64: " + message);
  };
  if (text.size() % 4 != 0) {
    fail("length " + std::to_string(text.size()) +
         " is not a multiple of 4 (standard base64 with '=' padding, no line breaks)");
  }
  const std::size_t pad = padding(text);
  const std::size_t data_end = text.size() - pad;
  std::vector<std::byte> out;
  out.reserve(base64DecodedSize(text));
  std::uint32_t bits = 0;
  int bit_count = 0;
  for (std::size_t i = 0; i < data_end; ++i) {
    const std::uint8_t value = kDecode[static_cast<unsigned char>(text[i])];
    if (value == kInvalid) {
      fail(describe(text[i]) + " at offset " + std::to_string(i) +
           (text[i] == '=' ? " (padding is only allowed at the end)" : ""));
    }
    bits = (bits << 6) | value;
    bit_count += 6;
    if (bit_count >= 8) {
      bit_count -= 8;
      out.push_back(static_cast<std::byte>((bits >> bit_count) & 0xffu));
    }
  }
  // The bits left over before the padding must be zero: otherwise two different texts would
  // decode to the same bytes.
  if (bit_count > 0 && (bits & ((1u << bit_count) - 1u)) != 0) {
    fail("non-zero padding bits in the character at offset " + std::to_string(data_end - 1));
  }
  return out;
}

}  // namespace cast::api
