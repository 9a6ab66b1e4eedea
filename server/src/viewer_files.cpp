#include "viewer_files.hpp"

#include <algorithm>
#include <fstream>
#include <iterator>
#include <optional>
#include <sstream>

namespace cast::server {

namespace {

std::optional<std::string> contentType(const std::filesystem::path& file) {
  const std::string extension = file.extension().string();
  if (extension == ".html") return "text/html; charset=utf-8";
  if (extension == ".js" || extension == ".mjs") return "text/javascript; charset=utf-8";
  if (extension == ".css") return "text/css; charset=utf-8";
  if (extension == ".svg") return "image/svg+xml";
  if (extension == ".json") return "application/json";
  if (extension == ".png") return "image/png";
  return std::nullopt;
}

bool plainSegment(const std::string& segment) {
  if (segment.empty() || segment.front() == '.') return false;
  for (const char c : segment) {
    const bool allowed = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                         (c >= '0' && c <= '9') || c == '_' || c == '-' || c == '.';
    if (!allowed) return false;
  }
  return true;
}

api::ApiError notFound(const std::string& relative) {
  return api::ApiError(api::ErrorCode::kNotFound, "",
                       "no viewer file '" + relative.substr(0, 128) + "'");
}

}  // namespace

Reply viewerFile(const std::filesystem::path& root, const std::string& relative) {
  const std::string name = relative.empty() ? "index.html" : relative;
  std::filesystem::path file = root;
  std::stringstream segments(name);
  for (std::string segment; std::getline(segments, segment, '/');) {
    if (!plainSegment(segment)) throw notFound(relative);
    file /= segment;
  }
  if (name.back() == '/') throw notFound(relative);
  const std::optional<std::string> type = contentType(file);
  std::error_code file_error, root_error, type_error;
  const std::filesystem::path real = std::filesystem::canonical(file, file_error);
  const std::filesystem::path real_root = std::filesystem::canonical(root, root_error);
  if (!type || file_error || root_error || !std::filesystem::is_regular_file(real, type_error)) {
    throw notFound(relative);
  }
  // A symlink inside the directory may not lead out of it.
  const auto [root_end, unused] =
      std::mismatch(real_root.begin(), real_root.end(), real.begin(), real.end());
  if (root_end != real_root.end()) throw notFound(relative);
  std::ifstream in(real, std::ios::binary);
  if (!in) throw notFound(relative);
  Reply reply;
  reply.text = std::string(std::istreambuf_iterator<char>(in), {});
  reply.content_type = *type;
  reply.headers.emplace_back("Cache-Control", "no-cache");
  return reply;
}

}  // namespace cast::server
