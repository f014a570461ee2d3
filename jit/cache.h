// The JIT's disk cache (internal to jit/): one file per compile outcome under DIR/jit/.
//
// The key is a 128-bit hash (two FNV-1a 64 with different seeds) of the key material: the
// snippet, the generated State struct and loop, the API header, the compiler fingerprint
// (cc1 flags, pipeline, LLVM version, host features, sandbox version) and the probe setting.
// Each file stores the full key material and is accepted only if it matches byte for byte, so a
// hash collision cannot hand out a wrong kernel. Files are written atomically (core/io.h); a
// corrupt or foreign file is treated as a miss.
#pragma once

#include <optional>
#include <string>

namespace curricullm::jit {

struct CacheEntry {
  bool ok = false;
  std::string object;       // when ok
  std::string diagnostics;  // when not ok
};

std::string cache_key(const std::string& material);  // 32 hex digits
std::optional<CacheEntry> read_cache_entry(const std::string& dir, const std::string& key,
                                           const std::string& material);
// Returns "" or the reason the entry could not be written.
std::string write_cache_entry(const std::string& dir, const std::string& key,
                              const std::string& material, const CacheEntry& entry);

}  // namespace curricullm::jit
