#include "jit/subprocess.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace curricullm::jit {

namespace {

constexpr int kChildFd = 3;

// Frames on the pipe: one type byte ('N' note, 'R' reply), an 8-byte length, the bytes.
void write_all(int fd, const char* data, size_t size) {
  while (size > 0) {
    ssize_t n = write(fd, data, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) _exit(121);
    data += n;
    size -= static_cast<size_t>(n);
  }
}

void write_frame(int fd, char type, const std::string& payload) {
  char header[9];
  header[0] = type;
  uint64_t size = payload.size();
  std::memcpy(header + 1, &size, 8);
  write_all(fd, header, 9);
  write_all(fd, payload.data(), payload.size());
}

size_t address_space_in_use() {
  FILE* f = std::fopen("/proc/self/statm", "r");
  if (!f) return 0;
  unsigned long pages = 0;
  if (std::fscanf(f, "%lu", &pages) != 1) pages = 0;
  std::fclose(f);
  return static_cast<size_t>(pages) * static_cast<size_t>(sysconf(_SC_PAGESIZE));
}

[[noreturn]] void child_main(int write_fd, const ChildBody& body, const ChildLimits& limits) {
  if (write_fd != kChildFd) {
    dup2(write_fd, kChildFd);  // also closes a read end that happened to be fd 3
  }
  close_range(kChildFd + 1, ~0U, 0);
  // Whatever a crashing compiler prints must not land in the caller's terminal or logs.
  int null_fd = open("/dev/null", O_RDWR);
  if (null_fd >= 0) {
    dup2(null_fd, STDIN_FILENO);
    dup2(null_fd, STDOUT_FILENO);
    dup2(null_fd, STDERR_FILENO);
    if (null_fd > kChildFd) close(null_fd);
  }
  for (int sig :
       {SIGSEGV, SIGFPE, SIGBUS, SIGILL, SIGABRT, SIGTRAP, SIGPIPE, SIGTERM, SIGINT, SIGXCPU})
    signal(sig, SIG_DFL);
  sigset_t none;
  sigemptyset(&none);
  sigprocmask(SIG_SETMASK, &none, nullptr);
  rlimit core{0, 0};
  setrlimit(RLIMIT_CORE, &core);  // a simulated or real crash leaves no core file
  rlim_t cpu_seconds = static_cast<rlim_t>(limits.timeout_ms / 1000 + 2);
  rlimit cpu{cpu_seconds, cpu_seconds + 1};
  setrlimit(RLIMIT_CPU, &cpu);
  if (limits.extra_address_space_bytes > 0) {
    rlim_t as = address_space_in_use() + limits.extra_address_space_bytes;
    rlimit current{};
    getrlimit(RLIMIT_AS, &current);
    if (current.rlim_cur == RLIM_INFINITY || current.rlim_cur > as) {
      rlimit limit{as, current.rlim_max};
      setrlimit(RLIMIT_AS, &limit);
    }
  }
  std::string reply;
  body(reply, [](const std::string& text) { write_frame(kChildFd, 'N', text); });
  write_frame(kChildFd, 'R', reply);
  _exit(0);
}

// Parses complete frames out of `buffer` into the outcome; returns true once a reply arrived.
bool take_frames(std::string& buffer, ChildOutcome& out) {
  bool replied = false;
  while (buffer.size() >= 9) {
    uint64_t size = 0;
    std::memcpy(&size, buffer.data() + 1, 8);
    if (buffer.size() < 9 + size) break;
    std::string payload = buffer.substr(9, size);
    if (buffer[0] == 'N') out.last_note = std::move(payload);
    if (buffer[0] == 'R') {
      out.reply = std::move(payload);
      replied = true;
    }
    buffer.erase(0, 9 + size);
  }
  return replied;
}

}  // namespace

ChildOutcome run_in_child(const ChildBody& body, const ChildLimits& limits) {
  auto start = std::chrono::steady_clock::now();
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) throw std::runtime_error("pipe: " + std::string(strerror(errno)));
  pid_t pid;
  {
    std::lock_guard<std::mutex> lock(fork_mutex());
    std::fflush(nullptr);  // nothing buffered may be written twice
    pid = fork();
  }
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    throw std::runtime_error("fork: " + std::string(strerror(errno)));
  }
  if (pid == 0) child_main(fds[1], body, limits);
  close(fds[1]);

  ChildOutcome out;
  std::string buffer;
  bool replied = false;
  auto deadline = start + std::chrono::milliseconds(limits.timeout_ms);
  char chunk[65536];
  while (true) {
    auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                    deadline - std::chrono::steady_clock::now())
                    .count();
    if (left <= 0) {
      out.timed_out = true;
      break;
    }
    pollfd p{fds[0], POLLIN, 0};
    int ready = poll(&p, 1, static_cast<int>(left));
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) continue;  // re-check the deadline
    ssize_t n = read(fds[0], chunk, sizeof chunk);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // EOF: the child exited or crashed
    buffer.append(chunk, static_cast<size_t>(n));
    replied = take_frames(buffer, out) || replied;
  }
  close(fds[0]);
  if (out.timed_out) kill(pid, SIGKILL);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFSIGNALED(status)) out.signal = WTERMSIG(status);
  if (WIFEXITED(status)) out.exit_code = WEXITSTATUS(status);
  if (out.timed_out) out.signal = 0;
  out.completed = replied && !out.timed_out && WIFEXITED(status) && out.exit_code == 0;
  out.wall_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return out;
}

std::mutex& fork_mutex() {
  static std::mutex* m = new std::mutex();
  return *m;
}

}  // namespace curricullm::jit
