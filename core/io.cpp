#include "core/io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace curricullm {

namespace {

std::runtime_error io_error(const std::string& what, const std::string& path, int err) {
  return std::runtime_error(what + " " + path + ": " + std::strerror(err));
}

void write_all(int fd, std::string_view data, const std::string& path) {
  const char* p = data.data();
  size_t left = data.size();
  while (left > 0) {
    ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      int err = errno;
      ::close(fd);
      throw io_error("cannot write", path, err);
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
}

}  // namespace

std::string read_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw std::runtime_error("cannot read " + path + ": is a directory, not a file");
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw io_error("cannot read", path, errno);
  // Sized by fstat and read in place: a stream copy of a 300 MB checkpoint took seconds.
  auto read_some = [&](char* to, size_t capacity) {
    for (;;) {
      const ssize_t n = ::read(fd, to, capacity);
      if (n >= 0) return static_cast<size_t>(n);
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      throw io_error("cannot read", path, err);
    }
  };
  struct stat st {};
  std::string out(::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) ? st.st_size : 0, '\0');
  size_t got = 0;
  while (got < out.size()) {
    const size_t n = read_some(out.data() + got, out.size() - got);
    if (n == 0) break;
    got += n;
  }
  out.resize(got);
  // What fstat did not count: a file that grew meanwhile, or one without a size (a pipe).
  char more[65536];
  while (const size_t n = read_some(more, sizeof more)) out.append(more, n);
  ::close(fd);
  return out;
}

std::string input_file_problem(const std::string& path) {
  auto reason = [](int err) {
    return err == ENOENT   ? std::string("no such file")
           : err == EACCES ? std::string("permission denied")
                           : std::string(std::strerror(err));
  };
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return reason(errno);
  if (S_ISDIR(st.st_mode)) return "is a directory, not a file";
  if (!S_ISREG(st.st_mode)) return "not a regular file";
  // O_NONBLOCK: a file swapped for a FIFO since the stat cannot block the open.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) return reason(errno);
  ::close(fd);
  return "";
}

std::string read_file_limited(const std::string& path, size_t limit) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw io_error("cannot read", path, errno);
  if (S_ISDIR(st.st_mode))
    throw std::runtime_error("cannot read " + path + ": is a directory, not a file");
  if (!S_ISREG(st.st_mode))
    throw std::runtime_error("cannot read " + path + ": not a regular file");
  auto too_big = [&](size_t n) {
    return std::runtime_error("cannot read " + path + ": " + std::to_string(n) +
                              " bytes, more than the " + std::to_string(limit) + " allowed");
  };
  if (static_cast<size_t>(st.st_size) > limit) throw too_big(static_cast<size_t>(st.st_size));
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw io_error("cannot read", path, errno);
  std::string out(limit + 1, '\0');
  size_t got = 0;
  while (got < out.size()) {
    ssize_t n = ::read(fd, out.data() + got, out.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      int err = errno;
      ::close(fd);
      throw io_error("cannot read", path, err);
    }
    if (n == 0) break;
    got += static_cast<size_t>(n);
  }
  ::close(fd);
  if (got > limit) throw too_big(got);
  out.resize(got);
  return out;
}

void make_directories(const std::string& path) {
  if (path.empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) throw std::runtime_error("cannot create directory " + path + ": " + ec.message());
}

void write_file_atomic(const std::string& path, std::string_view data) {
  write_file_atomic(path, std::span<const std::string_view>(&data, 1));
}

void write_file_atomic(const std::string& path, std::span<const std::string_view> pieces) {
  std::filesystem::path target(path);
  if (target.has_parent_path()) make_directories(target.parent_path().string());
  std::string tmp = path + ".tmp." + std::to_string(::getpid());
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw io_error("cannot create", tmp, errno);
  for (std::string_view piece : pieces) write_all(fd, piece, tmp);
  if (::fsync(fd) != 0) {
    int err = errno;
    ::close(fd);
    throw io_error("cannot sync", tmp, err);
  }
  ::close(fd);
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    int err = errno;
    ::unlink(tmp.c_str());
    throw io_error("cannot rename onto", path, err);
  }
}

void append_line_durable(const std::string& path, std::string_view line) {
  std::filesystem::path target(path);
  if (target.has_parent_path()) make_directories(target.parent_path().string());
  int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) throw io_error("cannot open", path, errno);
  std::string buf(line);
  buf.push_back('\n');
  write_all(fd, buf, path);
  ::fdatasync(fd);
  ::close(fd);
}

bool file_exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

}  // namespace curricullm
