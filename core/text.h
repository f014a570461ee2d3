// Text helpers every layer shares.
#pragma once

#include <string>

namespace curricullm {

// `s` without leading and trailing spaces, tabs, '\r' and '\n'.
inline std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

}  // namespace curricullm
