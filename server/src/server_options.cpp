#include "cast/server/server_options.hpp"

#include <arpa/inet.h>

#include <charconv>

namespace cast::server {

namespace {

long long parseInteger(const std::string& option, const std::string& text, long long lo,
                       long long hi) {
  long long value = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || ptr != end || value < lo || value > hi) {
    throw ServerUsageError(option + ": expected an integer in " + std::to_string(lo) + ".." +
                           std::to_string(hi) + ", got '" + text + "'");
  }
  return value;
}

}  // namespace

bool isLoopbackHost(const std::string& host) {
  if (host == "localhost" || host == "::1") return true;
  in_addr address{};
  if (::inet_pton(AF_INET, host.c_str(), &address) != 1) return false;
  return (ntohl(address.s_addr) >> 24) == 127;
}

ServerOptions parseServerOptions(std::span<const std::string> args,
                                 const std::optional<std::string>& env_token) {
  ServerOptions options;
  if (env_token) options.token = *env_token;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& option = args[i];
    if (option != "--host" && option != "--port" && option != "--token" &&
        option != "--max-body-mb" && option != "--data-dir" && option != "--workers" &&
        option != "--max-queue" && option != "--max-plan-s" && option != "--header-timeout-s" &&
        option != "--body-timeout-s" && option != "--max-event-streams" &&
        option != "--max-cache-mb" && option != "--max-field-mb" && option != "--import-mb" &&
        option != "--import-s" && option != "--viewer-dir") {
      throw ServerUsageError("unknown argument '" + option +
                             "' (usage: cast-server [--host H] [--port P] [--token T] "
                             "[--max-body-mb M] [--data-dir D] [--workers N] [--max-queue Q] "
                             "[--max-plan-s S] [--header-timeout-s S] [--body-timeout-s S] "
                             "[--max-event-streams N] [--max-cache-mb M] [--max-field-mb M] "
                             "[--import-mb M] [--import-s S] [--viewer-dir DIR])");
    }
    if (i + 1 >= args.size()) throw ServerUsageError(option + ": missing value");
    const std::string& value = args[++i];
    if (option == "--host") {
      if (value.empty()) throw ServerUsageError("--host: empty");
      options.host = value;
    } else if (option == "--port") {
      options.port = static_cast<int>(parseInteger(option, value, 0, 65535));
    } else if (option == "--token") {
      options.token = value;
    } else if (option == "--data-dir") {
      if (value.empty()) throw ServerUsageError("--data-dir: empty");
      options.data_dir = value;
    } else if (option == "--workers") {
      options.workers = static_cast<int>(parseInteger(option, value, 0, 256));
    } else if (option == "--max-queue") {
      options.max_queue = static_cast<int>(parseInteger(option, value, 0, 10000));
    } else if (option == "--max-plan-s") {
      options.max_plan_time_s = static_cast<double>(parseInteger(option, value, 1, 3600));
    } else if (option == "--header-timeout-s") {
      options.header_timeout_s = static_cast<int>(parseInteger(option, value, 1, 600));
    } else if (option == "--body-timeout-s") {
      options.body_timeout_s = static_cast<int>(parseInteger(option, value, 1, 3600));
    } else if (option == "--max-event-streams") {
      options.max_event_streams = static_cast<int>(parseInteger(option, value, 1, 1000));
    } else if (option == "--max-cache-mb") {
      options.max_cache_mb = static_cast<std::size_t>(parseInteger(option, value, 0, 1000000));
    } else if (option == "--max-field-mb") {
      options.max_field_mb = static_cast<std::size_t>(parseInteger(option, value, 1, 4096));
    } else if (option == "--import-mb") {
      options.import_mb = static_cast<std::size_t>(parseInteger(option, value, 64, 65536));
    } else if (option == "--viewer-dir") {
      if (value.empty()) throw ServerUsageError("--viewer-dir: empty");
      options.viewer_dir = value;
    } else if (option == "--import-s") {
      options.import_s = static_cast<int>(parseInteger(option, value, 1, 600));
    } else {
      options.max_body_bytes = static_cast<std::size_t>(parseInteger(option, value, 1, 4096)) << 20;
    }
  }
  if (options.token.empty() && !isLoopbackHost(options.host)) {
    throw ServerUsageError("refusing to listen on non-loopback host '" + options.host +
                           "' without a token: pass --token T or set CAST_TOKEN");
  }
  return options;
}

}  // namespace cast::server
