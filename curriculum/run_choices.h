// A run's named choices, typed: the method (the paper's and its baselines) and the protocol,
// and the one place their names are spelled (flags, config.json, experiment.json, run names).
// Nothing to link beyond it and learners/algo.cpp (core/text.h is header-only), so the
// run-directory parsers' fuzz target links it alone.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "learners/algo.h"

namespace curricullm {

// The paper's method and its baselines.
enum class Method {
  kCurricullm,  // an LLM's curriculum and task codes (Algorithm 1)
  kZeroshot,    // an LLM's task codes for the target task only
  kHuman,       // the env's human-written reward (EnvSpec::human_reward)
  kHumanAlive,  // the humanoid's human reward with an alive bonus (EnvSpec::human_alive_reward)
  kSac,         // SAC on the env's dense reward
  kHer,         // SAC + hindsight relabelling on the env's sparse reward
};
std::string method_name(Method method);  // curricullm | zeroshot | human | human-alive | sac | her
std::optional<Method> parse_method(std::string_view name);  // nullopt for any other name
const std::vector<std::string>& method_names();             // Method's order: flags' choices
// parse_method, else std::invalid_argument naming the flag:
// "unknown --method 'x' (expected curricullm, zeroshot, human, human-alive, sac or her)".
Method method_from_flag(const std::string& flag, const std::string& name);

// Which prompts a run uses (RunConfig::protocol). kFull: this project's (one set for every env,
// agents numbered from 1). kPaper: the official code's rules per env family (paper_family): the
// Gym family describes tasks as maximising, minimising or setting a variable, with a signal
// (sparse) reward for the original task and a dense one before it; the locomotion family keeps
// "stability first, tracking later" and "do not select an agent whose episode length is shorter
// than 100 steps"; agents are numbered from 0 and the evaluator's statistics come from one
// rollout per agent (run_eval.h: paper_rollout_statistics); the goal space is the official one
// (protocol_env_spec); K and HER's learning_starts are the official ones (resolve_run_config,
// run_learner_spec); the normalisation scales are the official ones (EnvSpec::paper_scales,
// shown to reward code through protocol_env_spec's schema view) and the humanoid's baselines
// are its two Table I rows (human, human-alive).
enum class Protocol { kFull, kPaper };
// "full" or "paper"; std::invalid_argument naming the flag for anything else.
Protocol parse_protocol(const std::string& name);
std::optional<Protocol> find_protocol(std::string_view name);  // nullopt for any other name
const char* protocol_name(Protocol protocol);
const std::vector<std::string>& protocol_names();  // {"full", "paper"}: flags' choices

}  // namespace curricullm
