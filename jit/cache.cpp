#include "jit/cache.h"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>

#include "core/io.h"
#include "core/schema.h"

namespace curricullm::jit {

namespace {

constexpr const char* kMagic = "curricullm-jit-cache 1\n";

std::string entry_path(const std::string& dir, const std::string& key) {
  return dir + "/jit/" + key + ".bin";
}

void put(std::string& out, const std::string& s) {
  uint64_t n = s.size();
  out.append(reinterpret_cast<const char*>(&n), 8);
  out += s;
}

bool get(const std::string& in, size_t& pos, std::string& s) {
  if (pos + 8 > in.size()) return false;
  uint64_t n = 0;
  std::memcpy(&n, in.data() + pos, 8);
  pos += 8;
  if (n > in.size() - pos) return false;
  s = in.substr(pos, n);
  pos += n;
  return true;
}

}  // namespace

std::string cache_key(const std::string& material) {
  char hex[33];
  std::snprintf(hex, sizeof hex, "%016llx%016llx",
                static_cast<unsigned long long>(fnv1a64(material)),
                static_cast<unsigned long long>(fnv1a64(material, 0x84222325cbf29ce4ull)));
  return hex;
}

std::optional<CacheEntry> read_cache_entry(const std::string& dir, const std::string& key,
                                           const std::string& material) {
  std::string path = entry_path(dir, key);
  if (!file_exists(path)) return std::nullopt;
  std::string data;
  try {
    data = read_file(path);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  size_t magic = std::strlen(kMagic);
  if (data.compare(0, magic, kMagic) != 0 || data.size() < magic + 1) return std::nullopt;
  size_t pos = magic;
  std::string stored_material, payload;
  if (!get(data, pos, stored_material) || stored_material != material) return std::nullopt;
  if (pos >= data.size()) return std::nullopt;
  CacheEntry entry;
  entry.ok = data[pos++] == '1';
  if (!get(data, pos, payload) || pos != data.size()) return std::nullopt;
  (entry.ok ? entry.object : entry.diagnostics) = std::move(payload);
  return entry;
}

std::string write_cache_entry(const std::string& dir, const std::string& key,
                              const std::string& material, const CacheEntry& entry) {
  std::string data = kMagic;
  put(data, material);
  data += entry.ok ? '1' : '0';
  put(data, entry.ok ? entry.object : entry.diagnostics);
  try {
    write_file_atomic(entry_path(dir, key), data);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace curricullm::jit
