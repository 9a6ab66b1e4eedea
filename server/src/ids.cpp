#include "ids.hpp"

#include <mutex>
#include <random>

namespace cast::server {

std::string newId(const char* prefix) {
  static std::mutex mutex;
  static std::mt19937_64 generator{std::random_device{}()};
  std::uint64_t bits = 0;
  {
    const std::lock_guard lock(mutex);
    bits = generator();
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string id = prefix;
  for (int i = 60; i >= 0; i -= 4) id += kHex[(bits >> i) & 15];
  return id;
}

}  // namespace cast::server
