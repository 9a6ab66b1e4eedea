#pragma once
// The browser viewer's static files (docs/viewer.md): GET /viewer/<path> answers a file under
// one directory, read on every request (the files are small and a rebuild restages them).
// Only paths of plain segments ([A-Za-z0-9_.-], not starting with '.') name a file: "..",
// "." and hidden segments, empty segments, absolute paths and anything that resolves outside
// the directory (a symlink out of it) are 404, as is a file type not in the table below.
// Stateless and thread-safe.

#include "reply.hpp"

#include <filesystem>
#include <string>

namespace cast::server {

/// The file `relative` ("" is index.html) of `root` with its Content-Type (.html, .js, .mjs,
/// .css, .svg, .json, .png). @throws api::ApiError kNotFound for a refused or missing path.
Reply viewerFile(const std::filesystem::path& root, const std::string& relative);

}  // namespace cast::server
