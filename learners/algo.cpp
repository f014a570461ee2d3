#include "learners/algo.h"

#include "core/text.h"

namespace curricullm {

const std::vector<std::string>& algo_names() {
  static const std::vector<std::string> names = {"ppo", "sac"};  // Algo's order
  return names;
}

std::string algo_name(Algo algo) {
  return algo_names()[static_cast<size_t>(algo)];
}

std::optional<Algo> parse_algo(std::string_view name) {
  if (std::optional<size_t> k = name_position(algo_names(), name)) return static_cast<Algo>(*k);
  return std::nullopt;
}

}  // namespace curricullm
