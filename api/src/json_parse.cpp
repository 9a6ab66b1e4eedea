#include "cast/api/json_parse.hpp"

#include "cast/api/api_error.hpp"
#include "cast/api/json_path.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <string>

namespace cast::api {

nlohmann::json parseJson(std::string_view text, int max_depth) {
  // The callback sees every value with its depth before it is stored; refusing deep ones keeps
  // the parser from building (and later destroying) unbounded nesting.
  const nlohmann::json::parser_callback_t limit_depth =
      [&](int depth, nlohmann::json::parse_event_t event, nlohmann::json&) {
        if (depth > max_depth && (event == nlohmann::json::parse_event_t::object_start ||
                                  event == nlohmann::json::parse_event_t::array_start)) {
          throw ApiError(ErrorCode::kInvalidRequest, "",
                         "JSON nested deeper than " + std::to_string(max_depth) + " levels");
        }
        return true;
      };
  try {
    return nlohmann::json::parse(text.begin(), text.end(), limit_depth);
  } catch (const nlohmann::json::parse_error& e) {
    throw ApiError(ErrorCode::kInvalidRequest, "",
                   "malformed JSON at byte " + std::to_string(e.byte) + ": " +
                       std::string(e.what()).substr(std::string(e.what()).find(':') + 2));
  } catch (const nlohmann::json::exception&) {  // e.g. a number too large for a double
    throw ApiError(ErrorCode::kInvalidRequest, "", "malformed JSON: a number is out of range");
  }
}

void rejectUnknownFields(const nlohmann::json& object, const std::string& path,
                         const std::vector<std::string_view>& known) {
  for (const auto& [key, value] : object.items()) {
    if (std::find(known.begin(), known.end(), key) != known.end()) continue;
    std::string expected;
    for (const std::string_view name : known) {
      expected += (expected.empty() ? "" : ", ") + std::string(name);
    }
    throw ApiError(ErrorCode::kInvalidRequest, jsonPointerChild(path, key),
                   "unknown field '" + key + "' (expected one of: " + expected + ")");
  }
}

}  // namespace cast::api
