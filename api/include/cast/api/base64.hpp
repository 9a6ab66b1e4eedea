#pragma once
// Strict base64 (RFC 4648 section 4, the standard alphabet) for mesh files embedded in requests
// ("data_base64"). Strict because the input is untrusted and a lenient decoder silently turns
// typos into different bytes: the length must be a multiple of 4, "=" padding only at the end,
// no whitespace or line breaks, and the unused bits before the padding must be zero.

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace cast::api {

/// The number of bytes `text` decodes to if it is valid base64 (for a size cap before
/// decoding): 3 per 4 characters, less the padding.
std::size_t base64DecodedSize(std::string_view text);

/// @throws ApiError kInvalidRequest at `path`, naming the offset of the first bad character
///   ("invalid base64: character '#' at offset 17").
std::vector<std::byte> decodeBase64(std::string_view text, const std::string& path);

}  // namespace cast::api
