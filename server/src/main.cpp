// cast-server: the HTTP/JSON planning server. Prints one line "cast-server: listening on
// http://HOST:PORT" to stdout once bound (tests read the port from it); SIGINT/SIGTERM stop it.

#include "cast/server/http_server.hpp"
#include "cast/server/server_options.hpp"
#include "memory.hpp"

#include <pthread.h>
#include <signal.h>

#include <cstdlib>
#include <exception>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

int main(int argc, char** argv) {
  using namespace cast::server;
  const std::vector<std::string> args(argv + 1, argv + argc);
  ServerOptions options;
  try {
    const char* env_token = std::getenv("CAST_TOKEN");
    options =
        parseServerOptions(args, env_token ? std::optional<std::string>(env_token) : std::nullopt);
  } catch (const ServerUsageError& e) {
    std::cerr << "cast-server: " << e.what() << "\n";
    return 2;
  }

  // Freed memory goes back to a few shared arenas, not one per thread (memory.hpp).
  limitAllocatorArenas(kAllocatorArenas);

  // Block the stop signals in every thread (the server's workers inherit the mask); this thread
  // waits for them with sigwait, so no work happens inside a signal handler.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  try {
    HttpServer server(options);
    const int port = server.bind();
    const std::string shown_host =
        options.host.find(':') != std::string::npos ? "[" + options.host + "]" : options.host;
    std::cout << "cast-server: listening on http://" << shown_host << ":" << port << std::endl;

    std::thread serving([&server] { server.serve(); });
    int received = 0;
    sigwait(&stop_signals, &received);
    std::cerr << "cast-server: signal " << received << ", stopping\n";
    server.stop();
    serving.join();
  } catch (const std::exception& e) {
    std::cerr << "cast-server: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
