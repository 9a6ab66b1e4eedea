#pragma once
// Parsing untrusted JSON text: malformed input and nesting deeper than a limit become an
// ApiError (INVALID_REQUEST) instead of an exception from the parser or a stack overflow.

#include <nlohmann/json_fwd.hpp>

#include <string>
#include <string_view>
#include <vector>

namespace cast::api {

inline constexpr int kMaxJsonDepth = 64;

/// @throws ApiError kInvalidRequest ("malformed JSON at byte 17: ...", "JSON nested deeper than
///   64 levels").
nlohmann::json parseJson(std::string_view text, int max_depth = kMaxJsonDepth);

/// Request objects are closed: a key outside `known` is a typo or a feature this server lacks,
/// not something to ignore. @throws ApiError kInvalidRequest at `path`/key ("unknown field 'x'
/// (expected one of: a, b)") for the first such key. `object` must be a JSON object.
void rejectUnknownFields(const nlohmann::json& object, const std::string& path,
                         const std::vector<std::string_view>& known);

}  // namespace cast::api
