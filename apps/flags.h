// Strict numeric flags for every verb. CLI11 runs a Validator on the flag's text before it
// converts it, so these check the text itself: a whole number is an optional '-' and digits
// only (no "1e3", "abc", "1.5" or spaces) and must fit in 64 bits (CLI11 alone reads
// 9223372036854775808 as 0 and -1 as a huge unsigned seed); a real number must be finite (CLI11
// alone lets "nan" through any range). Every error names the value and the allowed range in
// plain numbers, and CLI11 prefixes the flag: "--steps: 9223372036854775808 is out of range
// (1 to 1000000000000)".
#pragma once

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "core/text.h"

namespace curricullm {

inline constexpr int64_t kMaxCount = 1000000000000;  // env steps, episodes, ...
inline constexpr int64_t kMaxEnvs = 1000000;         // envs per candidate / batch

CLI::Validator whole_number(int64_t lo, int64_t hi);

// A flag whose text must be one of `names` (an enum's name table, in the enum's order:
// method_names(), algo_names(), protocol_names()); parsing it sets `target` to the enum value at
// that position. `target` is the enum or a std::optional of it ("not given" until the flag is).
template <class Enum, class Target>
CLI::Option* add_choice(CLI::App* cmd, const std::string& flag, Target& target,
                        const std::vector<std::string>& names, const std::string& help) {
  return cmd
      ->add_option_function<std::string>(
          flag,
          [&target, &names](const std::string& text) {
            target = static_cast<Enum>(name_position(names, text).value());
          },
          help)
      ->check(CLI::IsMember(names));
}
// A seed: digits only, any value that fits in 64 bits unsigned.
CLI::Validator seed_number();
CLI::Validator real_number(double lo, double hi);

// A count flag stored in `target`: whole numbers from `lo` to kMaxCount or the largest value the
// target's type holds, whichever is smaller, so that --help's range is the one enforced (an int
// flag said 1e12 and CLI11 refused 3000000000 with "Could not convert").
template <class T>
CLI::Validator count_range(const T&, int64_t lo) {
  static_assert(std::is_integral_v<T>, "count_range: a whole-number flag");
  return whole_number(
      lo, static_cast<int64_t>(std::min<uint64_t>(kMaxCount, std::numeric_limits<T>::max())));
}
template <class T>
CLI::Validator count_range(const std::optional<T>&, int64_t lo) {
  return count_range(T{}, lo);
}

inline const CLI::Validator kEnvCount = whole_number(1, kMaxEnvs);

}  // namespace curricullm
