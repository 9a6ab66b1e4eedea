#pragma once
// Connections before cpp-httplib parses them (RELIABILITY.md, "Connections"). cpp-httplib 0.11.4
// gives every accepted connection a pool thread that then waits for the request with a timeout per
// read, so a client sending a byte a second holds a thread forever, and it listens with a backlog
// of 5. GuardedHttpServer keeps that library for parsing and routing but:
// - collects each request's header block on one gate thread (poll over every waiting connection):
//   a connection gets a pool thread only once its headers are complete, within a deadline and
//   under limits on their size and line count (408 / 431 otherwise, 503 when too many wait);
// - reads the body with a deadline for the whole body, not per read;
// - listens with the system's largest backlog.
// Included by http_server.cpp only: it brings in <httplib.h>.

#include <httplib.h>
#include <poll.h>

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace cast::server {

struct ConnectionLimits {
  /// The whole header block (request line included) must arrive within this.
  std::chrono::milliseconds header_timeout{10'000};
  /// The whole body must arrive within this once the headers are in.
  std::chrono::milliseconds body_timeout{60'000};
  /// Each write of the answer must make progress within this.
  std::chrono::milliseconds write_timeout{5'000};
  std::size_t max_header_bytes = 64 * 1024;
  /// Header lines, the request line not counted.
  int max_header_lines = 100;
  /// Connections waiting for their headers; one more is answered 503 and closed.
  int max_waiting = 1024;
};

class GuardedHttpServer : public httplib::Server {
 public:
  /// `threads`: the pool that serves complete requests.
  GuardedHttpServer(ConnectionLimits limits, int threads);
  ~GuardedHttpServer() override;
  GuardedHttpServer(const GuardedHttpServer&) = delete;
  GuardedHttpServer& operator=(const GuardedHttpServer&) = delete;

  /// After bind_to_port: listens again on the bound socket with SOMAXCONN.
  void widenBacklog();
  /// Closes the waiting connections and stops the gate, then the server.
  void shutdown();

  /// For the connection this thread serves (in a handler or a content provider): true once the
  /// client has closed its side or the connection failed.
  static bool peerClosed();
  /// For the request this thread serves: true when its body did not arrive within the deadline
  /// (cpp-httplib then answers 400; the error handler says what happened instead).
  static bool bodyTimedOut();

 private:
  struct Waiting;

  // Called by cpp-httplib on a pool thread for every accepted connection.
  bool process_and_close_socket(socket_t sock) override;
  void serve(const std::shared_ptr<Waiting>& connection);
  // The gate thread: takes arrivals, polls the waiting connections, advances each.
  void gateLoop();
  /// Moves new connections into `waiting` (503 beyond max_waiting); false once stopping.
  bool takeArrivals(std::vector<std::shared_ptr<Waiting>>& waiting);
  /// Waits until a waiting connection is readable, a deadline passes, the gate is woken or a
  /// second passes; `polled[i + 1]` is waiting[i]'s result. False when poll failed (try again).
  bool pollWaiting(const std::vector<std::shared_ptr<Waiting>>& waiting,
                   std::vector<pollfd>& polled);
  /// One waiting connection after a poll: reads what arrived, hands a complete request to the
  /// pool, refuses one over a limit or its deadline. True while it still waits (or lingers).
  bool advance(const std::shared_ptr<Waiting>& waiting, bool readable,
               std::chrono::steady_clock::time_point now);
  void wakeGate();

  ConnectionLimits limits_;
  std::mutex mutex_;
  httplib::TaskQueue* pool_ = nullptr;  // owned by cpp-httplib's listen loop
  std::vector<std::shared_ptr<Waiting>> arrivals_;
  bool stopping_ = false;
  int wake_fd_ = -1;
  std::thread gate_;
};

}  // namespace cast::server
