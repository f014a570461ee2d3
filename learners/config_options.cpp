#include "learners/config_options.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <stdexcept>

namespace curricullm {

namespace {

double parse_number(const ParsedAssignment& a) {
  char* end = nullptr;
  const double number = std::strtod(a.value.c_str(), &end);
  if (a.value.empty() || *end != '\0' || !std::isfinite(number))
    throw std::invalid_argument(a.where + "'" + a.value + "' is not a number");
  return number;
}

}  // namespace

ParsedAssignment parse_assignment(const std::string& flag, const std::string& assignment,
                                  const std::vector<std::string>& names) {
  ParsedAssignment a;
  a.where = flag + " '" + assignment + "': ";
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos) throw std::invalid_argument(a.where + "expected name=value");
  a.name = assignment.substr(0, eq);
  a.value = assignment.substr(eq + 1);
  for (const std::string& n : names)
    if (n == a.name) return a;
  std::string known;
  for (const std::string& n : names) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument(a.where + "unknown option '" + a.name + "' (known: " + known + ")");
}

bool parse_flag_value(const ParsedAssignment& a) {
  if (a.value == "1" || a.value == "true") return true;
  if (a.value == "0" || a.value == "false") return false;
  throw std::invalid_argument(a.where + "'" + a.value + "' is not 0, 1, true or false");
}

float parse_real_value(const ParsedAssignment& a) {
  const double number = parse_number(a);
  if (std::fabs(number) > std::numeric_limits<float>::max())  // would become inf
    throw std::invalid_argument(a.where + "'" + a.value + "' is beyond float's range (±3.4e38)");
  return static_cast<float>(number);
}

int64_t parse_integer_value(const ParsedAssignment& a, int64_t lowest, int64_t highest) {
  const double number = parse_number(a);
  if (number != std::floor(number) || number < static_cast<double>(lowest) ||
      number > static_cast<double>(highest))
    throw std::invalid_argument(a.where + "'" + a.value + "' is not an integer from " +
                                std::to_string(lowest) + " to " + std::to_string(highest));
  return static_cast<int64_t>(number);
}

void fail_option_range(const std::string& prefix, const char* name, double lowest, double highest,
                       bool lowest_open, double value) {
  auto number = [](double v) {
    char text[64];
    std::snprintf(text, sizeof text, "%g", v);
    return std::string(text);
  };
  std::string rule;
  if (highest == std::numeric_limits<double>::infinity())
    rule = (lowest_open ? "> " : ">= ") + number(lowest);
  else
    rule = std::string("in ") + (lowest_open ? "(" : "[") + number(lowest) + ", " +
           number(highest) + "]";
  throw std::invalid_argument(prefix + ": " + name + " must be " + rule + ", got " + number(value));
}

}  // namespace curricullm
