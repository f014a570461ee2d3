#include "curriculum/tfevents.h"

#include <array>
#include <cstring>
#include <stdexcept>

#include "core/io.h"

namespace curricullm {

namespace {

std::array<uint32_t, 256> make_crc_table() {
  std::array<uint32_t, 256> t{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ 0x82F63B78u : c >> 1;
    t[i] = c;
  }
  return t;
}

void put_fixed32(std::string& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}

void put_fixed64(std::string& out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}

void put_varint(std::string& out, uint64_t v) {
  while (v >= 0x80) {
    out.push_back(static_cast<char>((v & 0x7F) | 0x80));
    v >>= 7;
  }
  out.push_back(static_cast<char>(v));
}

// Field key: (field number << 3) | wire type (0 varint, 1 fixed64, 2 length-delimited, 5
// fixed32).
void put_key(std::string& out, int field, int wire) {
  put_varint(out, static_cast<uint64_t>(field) << 3 | static_cast<uint64_t>(wire));
}

void put_bytes_field(std::string& out, int field, std::string_view bytes) {
  put_key(out, field, 2);
  put_varint(out, bytes.size());
  out.append(bytes);
}

void put_double_field(std::string& out, int field, double v) {
  uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  put_key(out, field, 1);
  put_fixed64(out, bits);
}

std::string event_head(double wall_time, int64_t step) {
  std::string e;
  put_double_field(e, 1, wall_time);
  if (step != 0) {
    put_key(e, 2, 0);
    put_varint(e, static_cast<uint64_t>(step));  // int64: two's complement, 10 bytes if < 0
  }
  return e;
}

// A cursor over protobuf bytes; every read checks bounds.
struct Cursor {
  std::string_view data;
  size_t pos = 0;
  const std::string& where;

  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(where + ": " + what + " at byte " + std::to_string(pos));
  }
  bool done() const { return pos >= data.size(); }
  uint64_t varint() {
    uint64_t v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (pos >= data.size()) fail("truncated varint");
      uint8_t b = static_cast<uint8_t>(data[pos++]);
      v |= static_cast<uint64_t>(b & 0x7F) << shift;
      if (!(b & 0x80)) return v;
    }
    fail("varint longer than 10 bytes");
  }
  uint64_t fixed(int bytes) {
    if (data.size() - pos < static_cast<size_t>(bytes)) fail("truncated fixed-width field");
    uint64_t v = 0;
    for (int i = 0; i < bytes; ++i)
      v |= static_cast<uint64_t>(static_cast<uint8_t>(data[pos + i])) << (8 * i);
    pos += bytes;
    return v;
  }
  std::string_view bytes() {
    uint64_t n = varint();
    if (n > data.size() - pos) fail("length-delimited field runs past the end");
    std::string_view v = data.substr(pos, n);
    pos += n;
    return v;
  }
  void skip(int wire) {
    switch (wire) {
      case 0:
        varint();
        break;
      case 1:
        fixed(8);
        break;
      case 2:
        bytes();
        break;
      case 5:
        fixed(4);
        break;
      default:
        fail("unsupported wire type " + std::to_string(wire));
    }
  }
};

ScalarValue decode_value(std::string_view data, const std::string& where) {
  Cursor c{data, 0, where};
  ScalarValue v;
  while (!c.done()) {
    uint64_t key = c.varint();
    int field = static_cast<int>(key >> 3), wire = static_cast<int>(key & 7);
    if (field == 1 && wire == 2) {
      v.tag = std::string(c.bytes());
    } else if (field == 2 && wire == 5) {
      uint32_t bits = static_cast<uint32_t>(c.fixed(4));
      std::memcpy(&v.value, &bits, sizeof bits);
    } else {
      c.skip(wire);
    }
  }
  return v;
}

}  // namespace

uint32_t crc32c(const void* data, size_t size, uint32_t crc) {
  static const std::array<uint32_t, 256> table = make_crc_table();
  const auto* p = static_cast<const uint8_t*>(data);
  uint32_t c = ~crc;
  for (size_t i = 0; i < size; ++i) c = table[(c ^ p[i]) & 0xFF] ^ (c >> 8);
  return ~c;
}

uint32_t masked_crc32c(const void* data, size_t size) {
  uint32_t c = crc32c(data, size);
  return ((c >> 15) | (c << 17)) + 0xa282ead8u;
}

std::string tfrecord(std::string_view data) {
  std::string out;
  out.reserve(data.size() + 16);
  put_fixed64(out, data.size());
  put_fixed32(out, masked_crc32c(out.data(), 8));
  out.append(data);
  put_fixed32(out, masked_crc32c(data.data(), data.size()));
  return out;
}

std::string encode_file_version_event(double wall_time, const std::string& version) {
  std::string e = event_head(wall_time, 0);
  put_bytes_field(e, 3, version);
  return e;
}

std::string encode_scalars_event(double wall_time, int64_t step,
                                 const std::vector<ScalarValue>& values) {
  std::string summary;
  for (const ScalarValue& v : values) {
    std::string value;
    put_bytes_field(value, 1, v.tag);
    uint32_t bits;
    std::memcpy(&bits, &v.value, sizeof bits);
    put_key(value, 2, 5);
    put_fixed32(value, bits);
    put_bytes_field(summary, 1, value);
  }
  std::string e = event_head(wall_time, step);
  put_bytes_field(e, 5, summary);
  return e;
}

DecodedEvent decode_event(std::string_view data, const std::string& where) {
  Cursor c{data, 0, where};
  DecodedEvent ev;
  while (!c.done()) {
    uint64_t key = c.varint();
    int field = static_cast<int>(key >> 3), wire = static_cast<int>(key & 7);
    if (field == 1 && wire == 1) {
      uint64_t bits = c.fixed(8);
      std::memcpy(&ev.wall_time, &bits, sizeof bits);
    } else if (field == 2 && wire == 0) {
      ev.step = static_cast<int64_t>(c.varint());
    } else if (field == 3 && wire == 2) {
      ev.file_version = std::string(c.bytes());
    } else if (field == 5 && wire == 2) {
      Cursor s{c.bytes(), 0, where};
      while (!s.done()) {
        uint64_t k = s.varint();
        if ((k >> 3) == 1 && (k & 7) == 2)
          ev.values.push_back(decode_value(s.bytes(), where));
        else
          s.skip(static_cast<int>(k & 7));
      }
    } else {
      c.skip(wire);
    }
  }
  return ev;
}

std::vector<DecodedEvent> decode_event_file(std::string_view bytes, const std::string& where) {
  std::vector<DecodedEvent> out;
  size_t pos = 0;
  auto read_u32 = [&](size_t at) {
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i)
      v |= static_cast<uint32_t>(static_cast<uint8_t>(bytes[at + i])) << (8 * i);
    return v;
  };
  while (pos < bytes.size()) {
    const std::string at = where + ": record at byte " + std::to_string(pos);
    if (bytes.size() - pos < 12) throw std::runtime_error(at + ": truncated header");
    uint64_t length = 0;
    for (int i = 0; i < 8; ++i)
      length |= static_cast<uint64_t>(static_cast<uint8_t>(bytes[pos + i])) << (8 * i);
    if (read_u32(pos + 8) != masked_crc32c(bytes.data() + pos, 8))
      throw std::runtime_error(at + ": length CRC mismatch");
    if (length > bytes.size() - pos - 12 || bytes.size() - pos - 12 - length < 4)
      throw std::runtime_error(at + ": truncated data");
    std::string_view data = bytes.substr(pos + 12, length);
    if (read_u32(pos + 12 + length) != masked_crc32c(data.data(), data.size()))
      throw std::runtime_error(at + ": data CRC mismatch");
    out.push_back(decode_event(data, at));
    pos += 12 + length + 4;
  }
  return out;
}

std::vector<DecodedEvent> read_event_file(const std::string& path) {
  return decode_event_file(read_file(path), path);
}

std::string event_file_name(int64_t unix_seconds, const std::string& host) {
  return "events.out.tfevents." + std::to_string(unix_seconds) + "." + host;
}

EventFileBuilder::EventFileBuilder(double wall_time) {
  bytes_ = tfrecord(encode_file_version_event(wall_time, "brain.Event:2"));
  records_ = 1;
}

void EventFileBuilder::add(double wall_time, int64_t step, const std::vector<ScalarValue>& values) {
  bytes_ += tfrecord(encode_scalars_event(wall_time, step, values));
  ++records_;
}

}  // namespace curricullm
