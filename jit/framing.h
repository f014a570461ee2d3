// Length-prefixed byte strings (internal to jit/): how the compile worker's reply and the disk
// cache entries are laid out. Each string is an 8-byte little-endian length, then its bytes.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>

namespace curricullm::jit {

inline void put_string(std::string& out, const std::string& s) {
  uint64_t n = s.size();
  out.append(reinterpret_cast<const char*>(&n), 8);
  out += s;
}

// Reads the string at `pos` and advances it; false if `in` ends before the string does.
inline bool get_string(const std::string& in, size_t& pos, std::string& s) {
  if (pos + 8 > in.size()) return false;
  uint64_t n = 0;
  std::memcpy(&n, in.data() + pos, 8);
  pos += 8;
  if (n > in.size() - pos) return false;
  s = in.substr(pos, n);
  pos += n;
  return true;
}

}  // namespace curricullm::jit
