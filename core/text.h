// Text helpers every layer shares.
#pragma once

#include <charconv>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace curricullm {

// Position of `name` in `names`, or nullopt: how a named choice is read (an enum whose values
// are in `names`' order, e.g. Algo and algo_names()).
inline std::optional<size_t> name_position(const std::vector<std::string>& names,
                                           std::string_view name) {
  for (size_t k = 0; k < names.size(); ++k)
    if (names[k] == name) return k;
  return std::nullopt;
}

// `s` without leading and trailing spaces, tabs, '\r' and '\n'.
inline std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

// `s` on one line: line breaks and tabs become spaces, then trim (a failure reason inside a
// prompt line).
inline std::string flatten_lines(const std::string& s) {
  std::string out;
  for (char c : s) out += (c == '\n' || c == '\r' || c == '\t') ? ' ' : c;
  return trim(out);
}

// `s` for one log line: line breaks become spaces, cut to `max_chars` (ending in "...").
inline std::string log_excerpt(const std::string& s, size_t max_chars = 160) {
  std::string out;
  for (char c : s) out += (c == '\n' || c == '\r') ? ' ' : c;
  if (out.size() > max_chars) out = out.substr(0, max_chars - 3) + "...";
  return out;
}

// "-0.5", "1", "0.333": the shortest text that reads back as the same float (no "-0").
inline std::string format_number(float value) {
  if (value == 0.0f) return "0";
  char buf[32];
  auto res = std::to_chars(buf, buf + sizeof buf, value);
  return std::string(buf, res.ptr);
}

// `v` with 6 significant digits, as printf's %g writes it ("0.5", "1e+06", "-3.14159").
inline std::string format_g6(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

}  // namespace curricullm
