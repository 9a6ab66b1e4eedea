#pragma once
// Parsing untrusted JSON text: malformed input and nesting deeper than a limit become an
// ApiError (INVALID_REQUEST) instead of an exception from the parser or a stack overflow.

#include <nlohmann/json_fwd.hpp>

#include <string_view>

namespace cast::api {

inline constexpr int kMaxJsonDepth = 64;

/// @throws ApiError kInvalidRequest ("malformed JSON at byte 17: ...", "JSON nested deeper than
///   64 levels").
nlohmann::json parseJson(std::string_view text, int max_depth = kMaxJsonDepth);

}  // namespace cast::api
