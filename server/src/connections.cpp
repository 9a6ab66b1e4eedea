#include "connections.hpp"

#include "reply.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <stdexcept>
#include <string>

namespace cast::server {

namespace {

using Clock = std::chrono::steady_clock;

// The connection this thread serves, for peerClosed() and bodyTimedOut().
thread_local int t_socket = -1;
thread_local bool t_body_timed_out = false;

// Waits until `fd` is ready for `events` or `deadline` passes; true when ready (a hang-up or an
// error counts as ready: the next read or write reports it).
bool waitUntil(int fd, short events, Clock::time_point deadline) {
  while (true) {
    const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) return false;
    pollfd p{fd, events, 0};
    const int n = ::poll(&p, 1, static_cast<int>(std::min<long long>(left.count(), 1'000'000)));
    if (n > 0) return true;
    if (n < 0 && errno != EINTR) return true;
  }
}

void addressOf(const sockaddr_storage& address, std::string& ip, int& port) {
  char text[INET6_ADDRSTRLEN] = {};
  if (address.ss_family == AF_INET) {
    const auto& v4 = reinterpret_cast<const sockaddr_in&>(address);
    ::inet_ntop(AF_INET, &v4.sin_addr, text, sizeof text);
    port = ntohs(v4.sin_port);
  } else if (address.ss_family == AF_INET6) {
    const auto& v6 = reinterpret_cast<const sockaddr_in6&>(address);
    ::inet_ntop(AF_INET6, &v6.sin6_addr, text, sizeof text);
    port = ntohs(v6.sin6_port);
  }
  ip = text;
}

// A request whose header block (and maybe the start of its body) is already read: cpp-httplib
// reads those bytes first, then the rest of the body from the socket until one deadline.
class GatedStream final : public httplib::Stream {
 public:
  GatedStream(int fd, std::string head, Clock::time_point read_deadline,
              std::chrono::milliseconds write_timeout)
      : fd_(fd),
        head_(std::move(head)),
        read_deadline_(read_deadline),
        write_timeout_(write_timeout) {}

  using httplib::Stream::write;

  bool is_readable() const override {
    return offset_ < head_.size() || waitUntil(fd_, POLLIN, read_deadline_);
  }

  bool is_writable() const override {
    return waitUntil(fd_, POLLOUT, Clock::now() + write_timeout_);
  }

  ssize_t read(char* ptr, size_t size) override {
    if (offset_ < head_.size()) {
      const std::size_t n = std::min(size, head_.size() - offset_);
      std::copy_n(head_.data() + offset_, n, ptr);
      offset_ += n;
      return static_cast<ssize_t>(n);
    }
    while (true) {
      const ssize_t n = ::recv(fd_, ptr, size, 0);
      if (n >= 0) return n;
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) return -1;
      if (!waitUntil(fd_, POLLIN, read_deadline_)) {
        t_body_timed_out = true;
        return -1;
      }
    }
  }

  ssize_t write(const char* ptr, size_t size) override {
    std::size_t done = 0;
    while (done < size) {
      const ssize_t n = ::send(fd_, ptr + done, size - done, MSG_NOSIGNAL);
      if (n > 0) {
        done += static_cast<std::size_t>(n);
      } else if (n < 0 && errno == EINTR) {
        continue;
      } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
        if (!waitUntil(fd_, POLLOUT, Clock::now() + write_timeout_)) return -1;
      } else {
        return -1;
      }
    }
    return static_cast<ssize_t>(size);
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage address{};
    socklen_t length = sizeof address;
    if (::getpeername(fd_, reinterpret_cast<sockaddr*>(&address), &length) == 0) {
      addressOf(address, ip, port);
    }
  }

  void get_local_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage address{};
    socklen_t length = sizeof address;
    if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length) == 0) {
      addressOf(address, ip, port);
    }
  }

  socket_t socket() const override { return fd_; }

 private:
  int fd_;
  std::string head_;
  std::size_t offset_ = 0;
  Clock::time_point read_deadline_;
  std::chrono::milliseconds write_timeout_;
};

void closeSocket(int fd) {
  ::shutdown(fd, SHUT_RDWR);
  ::close(fd);
}

const char* reasonPhrase(int status) {
  switch (status) {
    case 408: return "Request Timeout";
    case 431: return "Request Header Fields Too Large";
    default: return "Service Unavailable";
  }
}

// A whole answer in one non-blocking send: it is small, and a client that cannot take it gets
// nothing more.
void sendRefusal(int fd, int status, api::ErrorCode code, const std::string& message) {
  const std::string body = errorBody(code, message, kSourceServer).dump();
  const std::string answer =
      "HTTP/1.1 " + std::to_string(status) + " " + reasonPhrase(status) +
      "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
      "\r\nConnection: close\r\n\r\n" + body;
  (void)::send(fd, answer.data(), answer.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
}

}  // namespace

// A connection on the gate: reading its header block, or (refused) draining what the client still
// sends until it closes, so the refusal is not lost to a reset.
struct GuardedHttpServer::Waiting {
  enum class Head { kIncomplete, kComplete, kTooLarge, kTooManyLines };

  int fd;
  Clock::time_point deadline;
  std::string head;
  bool refused = false;

  // Reads what has arrived, up to the end of the header block or a broken limit (a refused
  // connection's bytes are dropped); false when the client closed or the connection failed.
  bool readAvailable(const ConnectionLimits& limits) {
    char buffer[4096];
    while (true) {
      const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
      if (n > 0) {
        if (refused) continue;
        head.append(buffer, static_cast<std::size_t>(n));
        if (evaluate(limits) != Head::kIncomplete) return true;
        continue;
      }
      if (n == 0) return false;
      if (errno == EINTR) continue;
      return errno == EAGAIN || errno == EWOULDBLOCK;
    }
  }

  Head evaluate(const ConnectionLimits& limits) const {
    std::size_t end = head.find("\r\n\r\n");
    if (end != std::string::npos) {
      end += 4;
    } else if ((end = head.find("\n\n")) != std::string::npos) {
      end += 2;
    }
    const std::size_t scanned = end == std::string::npos ? head.size() : end;
    // Lines seen less the request line and the blank line that ends the block.
    const auto newlines = std::count(head.begin(), head.begin() + static_cast<long>(scanned), '\n');
    const long header_lines = newlines - 1 - (end == std::string::npos ? 0 : 1);
    if (header_lines > limits.max_header_lines) return Head::kTooManyLines;
    if (scanned > limits.max_header_bytes) return Head::kTooLarge;
    return end == std::string::npos ? Head::kIncomplete : Head::kComplete;
  }
};

GuardedHttpServer::GuardedHttpServer(ConnectionLimits limits, int threads) : limits_(limits) {
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) throw std::runtime_error("eventfd failed");
  new_task_queue = [this, threads] {
    auto* pool = new httplib::ThreadPool(static_cast<std::size_t>(threads));
    std::lock_guard lock(mutex_);
    pool_ = pool;
    return pool;
  };
  gate_ = std::thread([this] { gateLoop(); });
}

GuardedHttpServer::~GuardedHttpServer() {
  shutdown();
  ::close(wake_fd_);
}

void GuardedHttpServer::widenBacklog() {
  if (svr_sock_ == INVALID_SOCKET || ::listen(svr_sock_, SOMAXCONN) != 0) {
    throw std::runtime_error("cannot widen the listen backlog");
  }
}

void GuardedHttpServer::shutdown() {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return;
    stopping_ = true;
    pool_ = nullptr;
  }
  wakeGate();
  if (gate_.joinable()) gate_.join();
  stop();
}

bool GuardedHttpServer::peerClosed() {
  if (t_socket < 0) return false;
  pollfd p{t_socket, POLLIN | POLLRDHUP, 0};
  if (::poll(&p, 1, 0) <= 0) return false;
  return (p.revents & (POLLRDHUP | POLLHUP | POLLERR)) != 0;
}

bool GuardedHttpServer::bodyTimedOut() {
  return t_body_timed_out;
}

bool GuardedHttpServer::process_and_close_socket(socket_t sock) {
  const int flags = ::fcntl(sock, F_GETFL, 0);
  ::fcntl(sock, F_SETFL, flags | O_NONBLOCK);
  auto connection =
      std::make_shared<Waiting>(Waiting{sock, Clock::now() + limits_.header_timeout, {}, false});
  // Most clients send the request with the connect: served here, without a trip to the gate.
  const bool open = connection->readAvailable(limits_);
  if (open && connection->evaluate(limits_) == Waiting::Head::kComplete) {
    serve(connection);
    return true;
  }
  std::unique_lock lock(mutex_);
  if (stopping_ || !open) {
    lock.unlock();
    closeSocket(sock);
    return true;
  }
  arrivals_.push_back(std::move(connection));
  lock.unlock();
  wakeGate();
  return true;
}

void GuardedHttpServer::serve(const std::shared_ptr<Waiting>& connection) {
  t_socket = connection->fd;
  t_body_timed_out = false;
  GatedStream stream(connection->fd, std::move(connection->head),
                     Clock::now() + limits_.body_timeout, limits_.write_timeout);
  bool closed = false;
  process_request(stream, /*close_connection=*/true, closed, nullptr);
  t_socket = -1;
  closeSocket(connection->fd);
}

void GuardedHttpServer::wakeGate() {
  const std::uint64_t one = 1;
  (void)::write(wake_fd_, &one, sizeof one);
}

namespace {

// A refused connection lingers this long (its answer on its way, its side shut) before it closes.
constexpr auto kLinger = std::chrono::seconds(2);

}  // namespace

bool GuardedHttpServer::takeArrivals(std::vector<std::shared_ptr<Waiting>>& waiting) {
  std::lock_guard lock(mutex_);
  if (stopping_) return false;
  for (auto& arrival : arrivals_) {
    if (static_cast<int>(waiting.size()) >= limits_.max_waiting) {
      sendRefusal(arrival->fd, 503, api::ErrorCode::kOverloaded,
                  "too many connections are waiting for their request headers (" +
                      std::to_string(limits_.max_waiting) + "); retry later");
      closeSocket(arrival->fd);
      continue;
    }
    waiting.push_back(std::move(arrival));
  }
  arrivals_.clear();
  return true;
}

bool GuardedHttpServer::pollWaiting(const std::vector<std::shared_ptr<Waiting>>& waiting,
                                    std::vector<pollfd>& polled) {
  auto next = Clock::now() + std::chrono::seconds(1);
  polled.assign(1, pollfd{wake_fd_, POLLIN, 0});
  for (const auto& connection : waiting) {
    polled.push_back(pollfd{connection->fd, POLLIN, 0});
    next = std::min(next, connection->deadline);
  }
  const auto wait = std::chrono::ceil<std::chrono::milliseconds>(next - Clock::now());
  const int ready =
      ::poll(polled.data(), polled.size(), static_cast<int>(std::max<long long>(0, wait.count())));
  if (ready < 0 && errno != EINTR) return false;
  std::uint64_t wakes = 0;
  (void)::read(wake_fd_, &wakes, sizeof wakes);
  return true;
}

bool GuardedHttpServer::advance(const std::shared_ptr<Waiting>& waiting, bool readable,
                                std::chrono::steady_clock::time_point now) {
  using api::ErrorCode;
  Waiting& connection = *waiting;
  const auto refuse = [&](int status, ErrorCode code, const std::string& message) {
    sendRefusal(connection.fd, status, code, message);
    ::shutdown(connection.fd, SHUT_WR);
    connection.refused = true;
    connection.deadline = Clock::now() + kLinger;
  };
  const bool open = !readable || connection.readAvailable(limits_);
  if (connection.refused) {
    if (open && now < connection.deadline) return true;
    ::close(connection.fd);
    return false;
  }
  if (!open) {
    closeSocket(connection.fd);
    return false;
  }
  switch (connection.evaluate(limits_)) {
    case Waiting::Head::kComplete: {
      std::lock_guard lock(mutex_);
      if (pool_ == nullptr) {
        closeSocket(connection.fd);
      } else {
        pool_->enqueue([this, ready_connection = waiting] { serve(ready_connection); });
      }
      return false;
    }
    case Waiting::Head::kTooManyLines:
      refuse(431, ErrorCode::kInvalidRequest,
             "more than " + std::to_string(limits_.max_header_lines) + " header lines");
      break;
    case Waiting::Head::kTooLarge:
      refuse(431, ErrorCode::kInvalidRequest,
             "request headers larger than " + std::to_string(limits_.max_header_bytes) + " bytes");
      break;
    case Waiting::Head::kIncomplete:
      if (now >= connection.deadline) {
        refuse(408, ErrorCode::kInvalidRequest,
               "request headers not complete within " +
                   std::to_string(limits_.header_timeout.count()) + " ms");
      }
      break;
  }
  return true;
}

void GuardedHttpServer::gateLoop() {
  std::vector<std::shared_ptr<Waiting>> waiting;
  std::vector<pollfd> polled;
  while (takeArrivals(waiting)) {
    if (!pollWaiting(waiting, polled)) continue;
    const auto now = Clock::now();
    std::vector<std::shared_ptr<Waiting>> still;
    for (std::size_t i = 0; i < waiting.size(); ++i) {
      const bool readable = (polled[i + 1].revents & (POLLIN | POLLHUP | POLLERR)) != 0;
      if (advance(waiting[i], readable, now)) still.push_back(std::move(waiting[i]));
    }
    waiting = std::move(still);
  }
  for (const auto& connection : waiting) closeSocket(connection->fd);
  std::lock_guard lock(mutex_);
  for (const auto& arrival : arrivals_) closeSocket(arrival->fd);
  arrivals_.clear();
}

}  // namespace cast::server
