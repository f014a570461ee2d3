// Named "name=value" settings of a learner configuration (the command line's --ppo and --sac).
//
// A table of ConfigOption<Config> rows has one row per settable field: its name and a member
// pointer of one of four kinds (float, int, int64_t, bool; exactly one set per row). set_option
// parses a value by the row's kind and names the flag, the assignment and what was wrong when it
// throws std::invalid_argument: "--ppo 'lr=1': unknown option 'lr' (known: ...)", "--sac 'tau=x':
// 'x' is not a number". Ranges: int fields take 1 to 1000000, int64_t fields 0 to 10^12, bools
// 0/1/true/false, floats any finite number.
// A row may also give the field's valid range (`range`): check_option_ranges then refuses a
// config whose value lies outside it, naming the field ("SAC: tau must be in (0, 1], got 2"),
// whatever set the value (a preset, code, an option).
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace curricullm {

// A range's open upper end.
inline constexpr double kUnbounded = std::numeric_limits<double>::infinity();

template <class Config>
struct ConfigOption {
  const char* name;
  float Config::*real = nullptr;
  int Config::*integer = nullptr;
  int64_t Config::*count = nullptr;
  bool Config::*flag = nullptr;
  struct Range {
    double lowest = -std::numeric_limits<double>::infinity();
    double highest = std::numeric_limits<double>::infinity();
    bool lowest_open = false;  // lowest itself is out of range
  } range = {};
};

// Throws std::invalid_argument "<prefix>: <name> must be <rule>, got <value>" when `value` lies
// outside `range` (NaN always does); the rule reads ">= 1", "> 0", "in (0, 1]", "in [0, 1]".
template <class Range>
void check_option_range(const std::string& prefix, const char* name, const Range& range,
                        double value);
void fail_option_range(const std::string& prefix, const char* name, double lowest, double highest,
                       bool lowest_open, double value);

// The parts of an assignment that do not depend on the config type.
struct ParsedAssignment {
  std::string where;  // "--flag 'assignment': ", the prefix of every error
  std::string name, value;
};
// Splits "name=value"; throws (naming `flag`) when there is no '=' or the name is not in `names`.
ParsedAssignment parse_assignment(const std::string& flag, const std::string& assignment,
                                  const std::vector<std::string>& names);
bool parse_flag_value(const ParsedAssignment& a);
float parse_real_value(const ParsedAssignment& a);
int64_t parse_integer_value(const ParsedAssignment& a, int64_t lowest, int64_t highest);

template <class Config>
std::vector<std::string> option_names(const std::vector<ConfigOption<Config>>& options) {
  std::vector<std::string> names;
  for (const ConfigOption<Config>& o : options) names.push_back(o.name);
  return names;
}

template <class Config>
void set_option(Config& config, const std::vector<ConfigOption<Config>>& options,
                const std::string& flag, const std::string& assignment) {
  const std::vector<std::string> names = option_names(options);
  ParsedAssignment a = parse_assignment(flag, assignment, names);
  for (const ConfigOption<Config>& o : options) {
    if (a.name != o.name) continue;
    if (o.flag) config.*(o.flag) = parse_flag_value(a);
    if (o.real) config.*(o.real) = parse_real_value(a);
    if (o.integer) config.*(o.integer) = static_cast<int>(parse_integer_value(a, 1, 1000000));
    if (o.count) config.*(o.count) = parse_integer_value(a, 0, 1000000000000);
    return;
  }
}

template <class Range>
void check_option_range(const std::string& prefix, const char* name, const Range& r, double value) {
  const bool above = r.lowest_open ? value > r.lowest : value >= r.lowest;
  if (!(above && value <= r.highest))
    fail_option_range(prefix, name, r.lowest, r.highest, r.lowest_open, value);
}

template <class Config>
void check_option_ranges(const Config& config, const std::vector<ConfigOption<Config>>& options,
                         const std::string& prefix) {
  for (const ConfigOption<Config>& o : options) {
    if (o.real) check_option_range(prefix, o.name, o.range, config.*(o.real));
    if (o.integer) check_option_range(prefix, o.name, o.range, config.*(o.integer));
    if (o.count)
      check_option_range(prefix, o.name, o.range, static_cast<double>(config.*(o.count)));
  }
}

}  // namespace curricullm
