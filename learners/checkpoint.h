// Checkpoint files: a versioned, checksummed container of named binary fields.
//
// File layout (little-endian):
//   magic "CLLMCKPT" (8) | version u32 | reserved u32 | payload size u64 | FNV-1a 64 of payload
//   payload: fields, each  name length u32 | name | byte count u64 | bytes
// Learners store weights, optimiser moments, normalisers, RNG states and counters as fields
// (see PpoLearner::checkpoint_fields / SacLearner::checkpoint_fields); a reader asks for fields by
// name and size. Every failure throws CheckpointError whose message starts with the file name:
//   "policy.ckpt: not a CurricuLLM checkpoint", "policy.ckpt: version 7 not supported",
//   "policy.ckpt: truncated (...)", "policy.ckpt: checksum mismatch",
//   "policy.ckpt: missing field 'actor.params'", "policy.ckpt: field 'x' has N bytes, expected M".
#pragma once

#include <cstdint>
#include <cstring>
#include <map>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace curricullm {

constexpr uint32_t kCheckpointVersion = 1;

struct CheckpointError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class CheckpointWriter {
 public:
  void put_bytes(const std::string& name, const void* data, size_t bytes);
  template <class T>
  void put(const std::string& name, std::span<const T> values) {
    put_bytes(name, values.data(), values.size_bytes());
  }
  template <class T>
  void put_value(const std::string& name, const T& value) {
    put_bytes(name, &value, sizeof(T));
  }
  void put_string(const std::string& name, const std::string& s) {
    put_bytes(name, s.data(), s.size());
  }
  // The whole file's bytes; save() writes the same bytes atomically (core/io.h) without joining
  // them in memory.
  std::string bytes() const;
  void save(const std::string& path) const;

 private:
  // The file header for the payload so far: magic, version, payload size and checksum.
  std::string header() const;
  // One per field, each its whole payload entry (name length, name, byte count, bytes): one
  // allocation and copy per field, where a single growing payload string re-copied a 300 MB
  // replay buffer as it grew (and bytes() copied it once more).
  std::vector<std::string> records_;
  size_t payload_bytes_ = 0;
};

class CheckpointReader {
 public:
  // Reads and verifies `path`; throws CheckpointError naming it.
  explicit CheckpointReader(const std::string& path);
  // Parses an in-memory file (`path` is used in messages only).
  CheckpointReader(const std::string& path, std::string bytes);

  const std::string& path() const { return path_; }
  bool has(const std::string& name) const { return fields_.count(name) != 0; }
  std::string_view bytes(const std::string& name) const;
  std::string get_string(const std::string& name) const { return std::string(bytes(name)); }
  // Copies field `name` into `out`; its size must match exactly.
  template <class T>
  void get(const std::string& name, std::span<T> out) const {
    std::string_view b = bytes(name);
    if (b.size() != out.size_bytes()) size_error(name, b.size(), out.size_bytes());
    std::memcpy(out.data(), b.data(), b.size());
  }
  template <class T>
  T get_value(const std::string& name) const {
    T v{};
    get(name, std::span<T>(&v, 1));
    return v;
  }
  // Number of T elements in field `name`.
  template <class T>
  size_t count(const std::string& name) const {
    return bytes(name).size() / sizeof(T);
  }
  [[noreturn]] void fail(const std::string& what) const;

 private:
  void parse();
  [[noreturn]] void size_error(const std::string& name, size_t got, size_t expected) const;
  std::string path_;
  std::string data_;
  std::map<std::string, std::string_view> fields_;
};

// One field list for both directions. A type's `persist(CheckpointFields&, name, T&)` names
// each of its fields once: on a writer it stores them, on a reader it loads them (sizes checked
// exactly by the reader), so a type's save and its load cannot drift apart (learners/mlp.h,
// replay.h, ppo.cpp, sac.cpp). Writing never modifies the values it is given.
class CheckpointFields {
 public:
  explicit CheckpointFields(CheckpointWriter& w) : writer_(&w) {}
  explicit CheckpointFields(const CheckpointReader& r) : reader_(&r) {}
  bool loading() const { return reader_ != nullptr; }
  // Whether a field is in the file being read (true when writing): for fields newer files add.
  bool has(const std::string& name) const { return !reader_ || reader_->has(name); }
  // Throws CheckpointError; when loading, the message starts with the file's name
  // ("policy.ckpt: ...").
  [[noreturn]] void fail(const std::string& what) const;

  // A block of trivially copyable values whose count the caller knows.
  template <class T>
  void array(const std::string& name, std::span<T> values) {
    if (reader_)
      reader_->get(name, values);
    else
      writer_->put(name, std::span<const T>(values.data(), values.size()));
  }
  template <class T>
  void value(const std::string& name, T& v) {
    array(name, std::span<T>(&v, 1));
  }
  template <class T, class A>
  void vector(const std::string& name, std::vector<T, A>& v) {
    array(name, std::span<T>(v.data(), v.size()));
  }
  // A vector whose length the file gives: reading resizes `v` to the field's element count.
  template <class T, class A>
  void sized_vector(const std::string& name, std::vector<T, A>& v) {
    if (reader_) v.resize(reader_->count<T>(name));
    vector(name, v);
  }
  void text(const std::string& name, std::string& s) {
    if (reader_)
      s = reader_->get_string(name);
    else
      writer_->put_string(name, s);
  }

 private:
  CheckpointWriter* writer_ = nullptr;
  const CheckpointReader* reader_ = nullptr;
};

}  // namespace curricullm
