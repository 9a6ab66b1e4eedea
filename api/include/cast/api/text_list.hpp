#pragma once
// Comma-separated values as the CLI's flags and the server's query parameters take them
// ("--joints 0,0.1,...", "?joint_values=0,0.1,..."): split once here, checked where they are used
// (each caller names its own flag or JSON pointer in its errors).

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace cast::api {

/// The items between commas, empty ones included: "a,,b" -> {"a", "", "b"}, "" -> {""}.
std::vector<std::string> splitCommas(std::string_view text);

/// The whole of `item` as a finite number ("1.5", "-2e-3"), or nothing ("", "1.5x", "nan").
std::optional<double> finiteNumber(std::string_view item);

}  // namespace cast::api
