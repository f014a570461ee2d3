// Text helpers every layer shares.
#pragma once

#include <cstdio>
#include <string>

namespace curricullm {

// `s` without leading and trailing spaces, tabs, '\r' and '\n'.
inline std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

// `v` with 6 significant digits, as printf's %g writes it ("0.5", "1e+06", "-3.14159").
inline std::string format_g6(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

}  // namespace curricullm
