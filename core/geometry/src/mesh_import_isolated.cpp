// Isolated mesh import (mesh_import.hpp, ImportIsolation): the parent spawns the helper with its
// limits, streams the bytes in, reads the answer back, and re-validates it; the child imports in
// its own address space. The answer on the child's stdout:
//   "CMI1", u8 0, u64 vertices, u64 triangles, doubles x y z per vertex, i32 a b c per triangle,
//       u64 degenerate triangles dropped, u64 non-triangles dropped;
//   "CMI1", u8 1, i32 MeshError::Kind, u64 length, the error's detail (its what() without the
//       "mesh '<object>': " prefix).

#include "mesh_import_isolated.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <new>
#include <sstream>
#include <string>

extern char** environ;

namespace cast::geometry {

namespace {

using Kind = MeshError::Kind;
constexpr char kMagic[4] = {'C', 'M', 'I', '1'};

template <typename T>
void put(std::string& out, T value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof value);
}

class AnswerReader {
 public:
  explicit AnswerReader(const std::string& data) : data_(data) {}
  template <typename T>
  bool get(T& value) {
    if (data_.size() - at_ < sizeof value) return false;
    std::memcpy(&value, data_.data() + at_, sizeof value);
    at_ += sizeof value;
    return true;
  }
  std::size_t left() const { return data_.size() - at_; }
  std::string take(std::size_t n) {
    std::string out = data_.substr(at_, n);
    at_ += n;
    return out;
  }

 private:
  const std::string& data_;
  std::size_t at_ = 0;
};

std::string meshAnswer(const ImportedMesh& imported) {
  std::string out(kMagic, sizeof kMagic);
  put<std::uint8_t>(out, 0);
  put<std::uint64_t>(out, imported.mesh.vertices.size());
  put<std::uint64_t>(out, imported.mesh.triangles.size());
  for (const Eigen::Vector3d& v : imported.mesh.vertices) {
    for (int a = 0; a < 3; ++a) put<double>(out, v[a]);
  }
  for (const auto& t : imported.mesh.triangles) {
    for (int k = 0; k < 3; ++k) put<std::int32_t>(out, t[static_cast<std::size_t>(k)]);
  }
  put<std::uint64_t>(out, imported.cleanup.degenerate_dropped);
  put<std::uint64_t>(out, imported.non_triangles_dropped);
  return out;
}

std::string errorAnswer(Kind kind, const std::string& detail) {
  std::string out(kMagic, sizeof kMagic);
  put<std::uint8_t>(out, 1);
  put<std::int32_t>(out, static_cast<std::int32_t>(kind));
  put<std::uint64_t>(out, detail.size());
  out += detail;
  return out;
}

[[noreturn]] void childFailed(const std::string& object, const std::string& what) {
  throw MeshError(Kind::kParseFailed, object, "the isolated importer " + what);
}

ImportedMesh decodeAnswer(const std::string& data, const std::string& object,
                          const ImportOptions& options) {
  AnswerReader in(data);
  char magic[4] = {};
  std::uint8_t status = 0;
  if (!in.get(magic) || std::memcmp(magic, kMagic, sizeof kMagic) != 0 || !in.get(status)) {
    childFailed(object, "gave no answer");
  }
  if (status == 1) {
    std::int32_t kind = 0;
    std::uint64_t length = 0;
    if (!in.get(kind) || !in.get(length) || length != in.left() || kind < 0 ||
        kind > static_cast<std::int32_t>(Kind::kOutOfBounds)) {
      childFailed(object, "gave a malformed error");
    }
    throw MeshError(static_cast<Kind>(kind), object, in.take(length));
  }
  std::uint64_t vertices = 0;
  std::uint64_t triangles = 0;
  if (status != 0 || !in.get(vertices) || !in.get(triangles) ||
      triangles > options.limits.max_triangles || vertices > 3 * triangles ||
      in.left() != vertices * 24 + triangles * 12 + 16) {
    childFailed(object, "gave a malformed mesh");
  }
  ImportedMesh result;
  result.mesh.vertices.resize(vertices);
  for (Eigen::Vector3d& v : result.mesh.vertices) {
    for (int a = 0; a < 3; ++a) in.get(v[a]);
  }
  result.mesh.triangles.resize(triangles);
  for (auto& t : result.mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      std::int32_t index = 0;
      in.get(index);
      t[static_cast<std::size_t>(k)] = index;
    }
  }
  std::uint64_t degenerate = 0;
  std::uint64_t non_triangles = 0;
  in.get(degenerate);
  in.get(non_triangles);
  // Nothing from the child is trusted: the same validation as in this process (it drops
  // nothing from a well-behaved child).
  result.cleanup = validateMesh(result.mesh, object, options.limits);
  result.cleanup.degenerate_dropped += degenerate;
  result.non_triangles_dropped = non_triangles;
  return result;
}

// SIGPIPE for this thread is held while writing to a child that may be gone, then discarded.
class NoSigpipe {
 public:
  NoSigpipe() {
    sigemptyset(&pipe_);
    sigaddset(&pipe_, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &pipe_, &old_);
  }
  ~NoSigpipe() {
    const timespec zero{0, 0};
    while (sigtimedwait(&pipe_, nullptr, &zero) > 0) {
    }
    pthread_sigmask(SIG_SETMASK, &old_, nullptr);
  }
  NoSigpipe(const NoSigpipe&) = delete;
  NoSigpipe& operator=(const NoSigpipe&) = delete;

 private:
  sigset_t pipe_;
  sigset_t old_;
};

std::string signalName(int signal) {
  const char* name = ::strsignal(signal);
  return std::to_string(signal) + (name ? std::string(", ") + name : std::string());
}

struct Pipe {
  int read = -1;
  int write = -1;
  Pipe() {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0) throw std::runtime_error("pipe2 failed");
    read = fds[0];
    write = fds[1];
  }
  ~Pipe() {
    closeRead();
    closeWrite();
  }
  void closeRead() {
    if (read >= 0) ::close(read);
    read = -1;
  }
  void closeWrite() {
    if (write >= 0) ::close(write);
    write = -1;
  }
};

std::size_t parseSize(const char* text) {
  std::size_t value = 0;
  const char* end = text + std::strlen(text);
  const auto [ptr, ec] = std::from_chars(text, end, value);
  if (ec != std::errc() || ptr != end) throw std::invalid_argument(text);
  return value;
}

// The child's command line: the helper, then what it needs to know (cast_mesh_import.cpp).
std::vector<std::string> childArguments(MeshFormat format, const std::string& object,
                                        const ImportOptions& options, double cpu_s) {
  std::ostringstream scale;
  scale.precision(17);
  scale << options.scale;
  return {options.isolation.helper.string(),
          std::string(meshFormatName(format)),
          object,
          std::to_string(options.max_bytes),
          std::to_string(options.limits.max_triangles),
          std::to_string(options.isolation.memory_mb),
          std::to_string(static_cast<long long>(cpu_s)),
          scale.str()};
}

// Starts the child with `input` as its stdin and `output` as its stdout (the parent keeps the
// other ends, non-blocking).
pid_t spawnChild(std::vector<std::string> args, Pipe& input, Pipe& output,
                 const std::string& object) {
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, input.read, STDIN_FILENO);
  posix_spawn_file_actions_adddup2(&actions, output.write, STDOUT_FILENO);
  posix_spawn_file_actions_addclosefrom_np(&actions, STDERR_FILENO + 1);  // sockets, databases
  pid_t pid = -1;
  const int spawned = ::posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) {
    childFailed(object, "'" + args.front() + "' cannot run: " + std::strerror(spawned));
  }
  input.closeRead();
  output.closeWrite();
  ::fcntl(input.write, F_SETFL, O_NONBLOCK);
  ::fcntl(output.read, F_SETFL, O_NONBLOCK);
  return pid;
}

// Writes `bytes` to the child and reads its answer until it closes its stdout, checking the
// termination and the answer's size every 50 ms at most. Returns why the child was killed
// ("cancel", "time", "answer"), or empty if it was not.
std::string exchange(pid_t pid, std::span<const std::byte> bytes, Pipe& input, Pipe& output,
                     const Termination& termination, std::size_t max_answer, std::string& answer) {
  std::size_t written = 0;
  std::string stopped;
  if (bytes.empty()) input.closeWrite();
  while (output.read >= 0) {
    const StopReason reason = termination.reason();
    if (reason == StopReason::kCancelled) {
      stopped = "cancel";
    } else if (reason == StopReason::kDeadline) {
      stopped = "time";
    } else if (answer.size() > max_answer) {
      stopped = "answer";
    }
    if (!stopped.empty()) {
      ::kill(pid, SIGKILL);
      break;
    }
    pollfd fds[2] = {{output.read, POLLIN, 0}, {input.write, POLLOUT, 0}};
    const nfds_t count = input.write >= 0 ? 2 : 1;
    if (::poll(fds, count, 50) < 0 && errno != EINTR) break;
    if (count == 2 && (fds[1].revents & (POLLOUT | POLLERR | POLLHUP)) != 0) {
      const ssize_t n = ::write(input.write, bytes.data() + written,
                                std::min<std::size_t>(bytes.size() - written, 1 << 16));
      if (n > 0) written += static_cast<std::size_t>(n);
      if ((n < 0 && errno != EAGAIN && errno != EINTR) || written == bytes.size()) {
        input.closeWrite();  // done, or the child stopped reading (its answer says why)
      }
    }
    if ((fds[0].revents & (POLLIN | POLLERR | POLLHUP)) != 0) {
      char buffer[1 << 16];
      const ssize_t n = ::read(output.read, buffer, sizeof buffer);
      if (n > 0) {
        answer.append(buffer, static_cast<std::size_t>(n));
      } else if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
        output.closeRead();
      }
    }
  }
  return stopped;
}

// Throws the MeshError of a child that was killed (`stopped`) or ended badly (`status`).
void checkChildEnded(const std::string& stopped, int status, const std::string& object,
                     double budget_s, double cpu_s) {
  if (stopped == "cancel") throw MeshError(Kind::kParseFailed, object, "import cancelled");
  if (stopped == "time") {
    std::ostringstream text;
    text.precision(3);
    text << "importing took longer than the limit of " << budget_s << " s";
    throw MeshError(Kind::kTooLarge, object, text.str());
  }
  if (stopped == "answer") childFailed(object, "answered more than the triangle cap allows");
  if (WIFSIGNALED(status)) {
    const int signal = WTERMSIG(status);
    if (signal == SIGXCPU) {
      throw MeshError(Kind::kTooLarge, object,
                      "importing used more than the CPU limit of " +
                          std::to_string(static_cast<long long>(cpu_s)) + " s");
    }
    childFailed(object, "crashed on this file (signal " + signalName(signal) + ")");
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    childFailed(object, "failed (exit status " + std::to_string(WEXITSTATUS(status)) + ")");
  }
}

}  // namespace

namespace internal {

ImportedMesh importIsolated(std::span<const std::byte> bytes, MeshFormat format,
                            const std::string& object, const ImportOptions& options) {
  const ImportIsolation& isolation = options.isolation;
  // The budget at the start, for the child's CPU limit and the message.
  const double budget_s =
      isolation.termination.secondsLeft(ImportIsolation::kCpuLimitWithoutDeadline_s);
  const double cpu_s = std::ceil(std::max(budget_s, 1.0));
  Pipe input;
  Pipe output;
  const pid_t pid =
      spawnChild(childArguments(format, object, options, cpu_s), input, output, object);
  const NoSigpipe no_sigpipe;
  // The largest well-formed answer for the triangle cap (vertices at most 3 per triangle).
  const std::size_t max_answer = 64 + options.limits.max_triangles * (3 * 24 + 12) + 16;
  std::string answer;
  const std::string stopped =
      exchange(pid, bytes, input, output, isolation.termination, max_answer, answer);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  checkChildEnded(stopped, status, object, budget_s, cpu_s);
  return decodeAnswer(answer, object, options);
}

}  // namespace internal

int runMeshImportChild(int argc, char** argv) {
  if (argc != 8) {
    std::cerr << "usage: cast-mesh-import FORMAT OBJECT MAX_BYTES MAX_TRIANGLES MEMORY_MB CPU_S "
                 "SCALE < mesh-file > answer (run by cast-server, see mesh_import.hpp)\n";
    return 2;
  }
  const std::string object = argv[2];
  const std::optional<MeshFormat> format = meshFormatFromName(argv[1]);
  ImportOptions options;
  std::size_t memory_mb = 0;
  std::size_t cpu_s = 0;
  try {
    options.max_bytes = parseSize(argv[3]);
    options.limits.max_triangles = parseSize(argv[4]);
    memory_mb = parseSize(argv[5]);
    cpu_s = parseSize(argv[6]);
    options.scale = std::stod(argv[7]);
  } catch (const std::exception&) {
    std::cerr << "cast-mesh-import: malformed arguments\n";
    return 2;
  }
  if (!format) {
    std::cerr << "cast-mesh-import: unknown format '" << argv[1] << "'\n";
    return 2;
  }
  const rlimit memory{memory_mb << 20, memory_mb << 20};
  const rlimit cpu{cpu_s, cpu_s + 1};
  if (::setrlimit(RLIMIT_AS, &memory) != 0 || ::setrlimit(RLIMIT_CPU, &cpu) != 0) {
    std::cerr << "cast-mesh-import: cannot set its limits\n";
    return 2;
  }
  std::string answer;
  try {
    std::string data;
    char buffer[1 << 16];
    ssize_t n = 0;
    while ((n = ::read(STDIN_FILENO, buffer, sizeof buffer)) > 0 || (n < 0 && errno == EINTR)) {
      if (n > 0) data.append(buffer, static_cast<std::size_t>(n));
      if (data.size() > options.max_bytes) break;  // importMesh names the limit
    }
    const ImportedMesh imported =
        importMesh(std::as_bytes(std::span(data.data(), data.size())), *format, object, options);
    answer = meshAnswer(imported);
  } catch (const MeshError& e) {
    const std::string prefix = "mesh '" + object + "': ";
    std::string detail = e.what();
    if (detail.rfind(prefix, 0) == 0) detail.erase(0, prefix.size());
    answer = errorAnswer(e.kind(), detail);
  } catch (const std::bad_alloc&) {
    answer = errorAnswer(Kind::kTooLarge, "importing needed more than the memory limit of " +
                                              std::to_string(memory_mb) + " MB");
  } catch (const std::exception& e) {
    answer = errorAnswer(Kind::kParseFailed, e.what());
  }
  std::size_t done = 0;
  while (done < answer.size()) {
    const ssize_t n = ::write(STDOUT_FILENO, answer.data() + done, answer.size() - done);
    if (n <= 0 && errno != EINTR) return 1;
    if (n > 0) done += static_cast<std::size_t>(n);
  }
  return 0;
}

}  // namespace cast::geometry
