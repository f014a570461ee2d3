#include "learners/checkpoint.h"

#include "core/io.h"
#include "core/schema.h"

namespace curricullm {

namespace {

constexpr char kMagic[8] = {'C', 'L', 'L', 'M', 'C', 'K', 'P', 'T'};
constexpr size_t kHeaderBytes = 8 + 4 + 4 + 8 + 8;

template <class T>
void append(std::string& s, T v) {
  s.append(reinterpret_cast<const char*>(&v), sizeof(T));
}

template <class T>
T load(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

}  // namespace

void CheckpointWriter::put_bytes(const std::string& name, const void* data, size_t bytes) {
  std::string record;
  record.reserve(4 + name.size() + 8 + bytes);
  append<uint32_t>(record, static_cast<uint32_t>(name.size()));
  record.append(name);
  append<uint64_t>(record, bytes);
  record.append(static_cast<const char*>(data), bytes);
  payload_bytes_ += record.size();
  records_.push_back(std::move(record));
}

std::string CheckpointWriter::header() const {
  uint64_t sum = fnv1a64("");  // the hash of nothing, chained over the records
  for (const std::string& record : records_) sum = fnv1a64(record, sum);
  std::string out(kMagic, sizeof(kMagic));
  append<uint32_t>(out, kCheckpointVersion);
  append<uint32_t>(out, 0);
  append<uint64_t>(out, payload_bytes_);
  append<uint64_t>(out, sum);
  return out;
}

std::string CheckpointWriter::bytes() const {
  std::string out = header();
  out.reserve(out.size() + payload_bytes_);
  for (const std::string& record : records_) out += record;
  return out;
}

void CheckpointWriter::save(const std::string& path) const {
  const std::string head = header();
  std::vector<std::string_view> pieces = {head};
  for (const std::string& record : records_) pieces.push_back(record);
  write_file_atomic(path, pieces);
}

CheckpointReader::CheckpointReader(const std::string& path) : path_(path) {
  try {
    data_ = read_file(path);
  } catch (const std::exception& e) {
    throw CheckpointError(e.what());
  }
  parse();
}

CheckpointReader::CheckpointReader(const std::string& path, std::string bytes)
    : path_(path), data_(std::move(bytes)) {
  parse();
}

void CheckpointReader::fail(const std::string& what) const {
  throw CheckpointError(path_ + ": " + what);
}

void CheckpointReader::size_error(const std::string& name, size_t got, size_t expected) const {
  fail("field '" + name + "' has " + std::to_string(got) + " bytes, expected " +
       std::to_string(expected));
}

void CheckpointReader::parse() {
  if (data_.size() < sizeof(kMagic) || std::memcmp(data_.data(), kMagic, sizeof(kMagic)) != 0)
    fail("not a CurricuLLM checkpoint");
  if (data_.size() < kHeaderBytes)
    fail("truncated (" + std::to_string(data_.size()) + " bytes, header needs " +
         std::to_string(kHeaderBytes) + ")");
  uint32_t version = load<uint32_t>(data_.data() + 8);
  if (version != kCheckpointVersion)
    fail("version " + std::to_string(version) + " not supported (this build reads version " +
         std::to_string(kCheckpointVersion) + ")");
  uint64_t size = load<uint64_t>(data_.data() + 16);
  uint64_t sum = load<uint64_t>(data_.data() + 24);
  if (data_.size() - kHeaderBytes < size)
    fail("truncated (" + std::to_string(data_.size()) + " bytes, expected " +
         std::to_string(kHeaderBytes + size) + ")");
  if (data_.size() - kHeaderBytes > size) fail("trailing bytes after the payload");
  std::string_view payload(data_.data() + kHeaderBytes, size);
  if (fnv1a64(payload) != sum) fail("checksum mismatch");
  size_t p = 0;
  while (p < payload.size()) {
    if (payload.size() - p < 4) fail("corrupt field table");
    uint32_t name_len = load<uint32_t>(payload.data() + p);
    p += 4;
    if (payload.size() - p < name_len + 8ull) fail("corrupt field table");
    std::string name(payload.substr(p, name_len));
    p += name_len;
    uint64_t n = load<uint64_t>(payload.data() + p);
    p += 8;
    if (payload.size() - p < n) fail("corrupt field '" + name + "'");
    fields_[name] = payload.substr(p, n);
    p += n;
  }
}

std::string_view CheckpointReader::bytes(const std::string& name) const {
  auto it = fields_.find(name);
  if (it == fields_.end()) fail("missing field '" + name + "'");
  return it->second;
}

void CheckpointFields::fail(const std::string& what) const {
  if (reader_) reader_->fail(what);
  throw CheckpointError(what);
}

}  // namespace curricullm
