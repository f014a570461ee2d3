#include "jit/cache.h"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>

#include "core/io.h"
#include "core/schema.h"
#include "jit/framing.h"

namespace curricullm::jit {

namespace {

constexpr const char* kMagic = "curricullm-jit-cache 1\n";

std::string entry_path(const std::string& dir, const std::string& key) {
  return dir + "/jit/" + key + ".bin";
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
  if (!get_string(data, pos, stored_material) || stored_material != material) return std::nullopt;
  if (pos >= data.size()) return std::nullopt;
  CacheEntry entry;
  entry.ok = data[pos++] == '1';
  if (!get_string(data, pos, payload) || pos != data.size()) return std::nullopt;
  (entry.ok ? entry.object : entry.diagnostics) = std::move(payload);
  return entry;
}

std::string write_cache_entry(const std::string& dir, const std::string& key,
                              const std::string& material, const CacheEntry& entry) {
  std::string data = kMagic;
  put_string(data, material);
  data += entry.ok ? '1' : '0';
  put_string(data, entry.ok ? entry.object : entry.diagnostics);
  try {
    write_file_atomic(entry_path(dir, key), data);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace curricullm::jit
