// File helpers shared by every layer: whole-file reads with errors that name the file, and
// atomic writes (temp file in the same directory + fsync + rename) so that a run directory never
// holds a half-written file, even after kill -9.
#pragma once

#include <span>
#include <string>
#include <string_view>

namespace curricullm {

// Throws std::runtime_error("cannot read PATH: <reason>").
std::string read_file(const std::string& path);
// For files a user names (reward snippets, goal files): only a regular file of at most `limit`
// bytes; checked before reading, and at most limit + 1 bytes are ever read (a FIFO, /dev/zero or
// a file growing meanwhile cannot block or exhaust memory). Throws std::runtime_error:
// "cannot read PATH: not a regular file", "cannot read PATH: N bytes, more than the L allowed".
std::string read_file_limited(const std::string& path, size_t limit);
// Why `path` cannot be read as a file a user named: "" when it is a regular file that opens for
// reading, else "no such file", "is a directory, not a file", "not a regular file" (a device,
// FIFO or socket: never opened), "permission denied" or the system's message.
std::string input_file_problem(const std::string& path);
// Writes `data` to PATH atomically; creates parent directories. Throws std::runtime_error.
void write_file_atomic(const std::string& path, std::string_view data);
// The same for the concatenation of `pieces`, written one after another (never joined in memory).
void write_file_atomic(const std::string& path, std::span<const std::string_view> pieces);
// Appends one line (a '\n' is added) and flushes it to disk before returning.
void append_line_durable(const std::string& path, std::string_view line);
bool file_exists(const std::string& path);
// Creates the directory and its parents; throws std::runtime_error naming it on failure.
void make_directories(const std::string& path);

}  // namespace curricullm
