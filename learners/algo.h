// The RL algorithms a run can train, typed, and the one place their names are spelled (flags,
// config.json, checkpoints' "learner.algo" and "policy.algo" fields). Nothing to link beyond
// its own .cpp (core/text.h is header-only), so the parsers' fuzz targets can link it alone.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace curricullm {

// The RL algorithms. Their names are the one spelling flags, config.json and checkpoints use.
enum class Algo { kPpo, kSac };
std::string algo_name(Algo algo);                       // "ppo" | "sac"
std::optional<Algo> parse_algo(std::string_view name);  // nullopt for any other name
const std::vector<std::string>& algo_names();           // {"ppo", "sac"}: flags' choices

}  // namespace curricullm
