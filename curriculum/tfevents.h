// TensorBoard event files (events.out.tfevents.*), encoded by hand: no protobuf or TensorFlow
// dependency.
//
// A file is a sequence of TFRecords, each
//   uint64 length (little-endian) | uint32 masked_crc32c(length bytes) | data | uint32
//   masked_crc32c(data)
// with masked_crc32c(x) = ((c >> 15) | (c << 17)) + 0xa282ead8, c = CRC-32C (Castagnoli) of x.
// Each record's data is a serialised tensorflow.Event protobuf:
//   Event   { double wall_time = 1; int64 step = 2; string file_version = 3; Summary summary = 5 }
//   Summary { repeated Value value = 1 }
//   Value   { string tag = 1; float simple_value = 2 }
// The first record of a file carries file_version "brain.Event:2"; the others one summary of
// scalars. Fields equal to their proto3 default (step 0) are omitted, as protobuf does.
//
// The reader parses what the writer writes (and any file of these message shapes: unknown
// fields are skipped by wire type), verifying both CRCs of every record; errors name the file and
// the byte offset of the bad record.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace curricullm {

// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), continuing from `crc` (0 to start).
uint32_t crc32c(const void* data, size_t size, uint32_t crc = 0);
uint32_t masked_crc32c(const void* data, size_t size);

// One TFRecord around `data`.
std::string tfrecord(std::string_view data);

struct ScalarValue {
  std::string tag;
  float value = 0;
};

// Serialised Event protobufs.
std::string encode_file_version_event(double wall_time, const std::string& version);
std::string encode_scalars_event(double wall_time, int64_t step,
                                 const std::vector<ScalarValue>& values);

struct DecodedEvent {
  double wall_time = 0;
  int64_t step = 0;
  std::string file_version;         // set on the file-version record
  std::vector<ScalarValue> values;  // summary scalars
};
// Parses one Event protobuf; throws std::runtime_error("<where>: ...") when malformed.
DecodedEvent decode_event(std::string_view data, const std::string& where);
// Splits a file's bytes into records (CRCs checked) and decodes each event.
std::vector<DecodedEvent> decode_event_file(std::string_view bytes, const std::string& where);
std::vector<DecodedEvent> read_event_file(const std::string& path);

// "events.out.tfevents.<unix seconds>.<host>", TensorBoard's file name pattern.
std::string event_file_name(int64_t unix_seconds, const std::string& host);

// Builds an event file in memory: the file-version record, then scalar records. The run writes
// the whole file atomically (core/io.h) whenever it is refreshed.
class EventFileBuilder {
 public:
  explicit EventFileBuilder(double wall_time);
  void add(double wall_time, int64_t step, const std::vector<ScalarValue>& values);
  void add(double wall_time, int64_t step, const std::string& tag, float value) {
    add(wall_time, step, {{tag, value}});
  }
  const std::string& bytes() const { return bytes_; }
  size_t records() const { return records_; }

 private:
  std::string bytes_;
  size_t records_ = 0;
};

}  // namespace curricullm
