#include "apps/flags.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace curricullm {

namespace {

bool digits_only(const std::string& s, size_t from) {
  if (from >= s.size()) return false;
  for (size_t i = from; i < s.size(); ++i)
    if (s[i] < '0' || s[i] > '9') return false;
  return true;
}

std::string plain(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

}  // namespace

CLI::Validator whole_number(int64_t lo, int64_t hi) {
  const std::string range = "(" + std::to_string(lo) + " to " + std::to_string(hi) + ")";
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        if (!digits_only(text, text.rfind('-', 0) == 0 ? 1 : 0))
          return "'" + text + "' is not a whole number";
        errno = 0;
        const long long v = std::strtoll(text.c_str(), nullptr, 10);
        if (errno == ERANGE || v < lo || v > hi) return text + " is out of range " + range;
        return "";
      },
      "INT in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
}

CLI::Validator seed_number() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        if (!digits_only(text, 0)) return "'" + text + "' is not a whole number >= 0";
        errno = 0;
        std::strtoull(text.c_str(), nullptr, 10);
        if (errno == ERANGE) return text + " is out of range (0 to 18446744073709551615)";
        return "";
      },
      "UINT64");
}

CLI::Validator real_number(double lo, double hi) {
  const std::string range = "(" + plain(lo) + " to " + plain(hi) + ")";
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        char* end = nullptr;
        errno = 0;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || end != text.c_str() + text.size())
          return "'" + text + "' is not a number";
        if (!std::isfinite(v) || errno == ERANGE) return text + " is not a finite number";
        if (v < lo || v > hi) return text + " is out of range " + range;
        return "";
      },
      "FLOAT in [" + plain(lo) + ", " + plain(hi) + "]");
}

}  // namespace curricullm
