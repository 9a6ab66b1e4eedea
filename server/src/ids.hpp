#pragma once
// Server-generated resource ids: a prefix ("s_", "p_", "j_", "a_") and 16 random hex digits.

#include <string>

namespace cast::server {

std::string newId(const char* prefix);

}  // namespace cast::server
