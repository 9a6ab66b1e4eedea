#pragma once
// The CAST HTTP/JSON server (API.md): routes, bearer auth, body limits, error bodies and
// metrics over cpp-httplib, which stays an implementation detail of this module's .cpp files.
//
// Call order: construct, bind(), then serve() on one thread; stop() from any other thread makes
// serve() return.

#include "cast/server/server_options.hpp"

#include <memory>

namespace cast::server {

class HttpServer {
 public:
  explicit HttpServer(ServerOptions options);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  /// Binds options.host:options.port and returns the bound port (the ephemeral one for port 0).
  /// @throws std::runtime_error when the address cannot be bound.
  int bind();

  /// Serves until stop(). @pre bind() succeeded.
  void serve();

  /// Cancels the planning jobs, stops accepting and makes serve() return; safe to call from
  /// another thread. Returns once serve() has returned. @pre serve() runs or is about to (on a
  /// thread already started).
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cast::server
