// The configuration of one run (config.json) and its one home: the fields and which of them were
// given (std::nullopt, or 0 for a count that must be >= 1: resolve_run_config chooses for the env,
// method and protocol), resolution and validation, and the method facts every caller asks (which
// methods use an LLM, which apply to an env, which built-in reward a baseline trains).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/env.h"
#include "curriculum/run_choices.h"
#include "learners/algo.h"

namespace curricullm {

struct RunConfig {
  std::string env;
  Method method = Method::kCurricullm;
  Protocol protocol = Protocol::kFull;
  std::string llm = "builtin";  // builtin | openai | replay:PATH
  std::string model = "gpt-4-turbo";
  double temperature = 1.0;
  std::optional<Algo> algo;  // not given: resolve_run_config chooses for the env
  std::string sac_preset;    // SAC runs: robotics (default) | sb3 (SB3's defaults, the paper's)
  // PPO runs: "name=value" overrides of learners/ppo.h's PpoConfig (set_ppo_option), in order.
  std::vector<std::string> ppo_options;
  // SAC runs: "name=value" overrides of learners/sac.h's SacConfig (set_sac_option), applied in
  // order after the preset.
  std::vector<std::string> sac_options;
  std::optional<int> samples;  // K task codes per subtask; not given: resolve_run_config
  int max_tasks = 5;
  int max_parse_tries = 5;
  int max_repair_rounds = 3;
  int num_envs = 0;  // envs per candidate group (K groups x num_envs envs in one batch)
  // Data-parallel shards per candidate (PpoConfig::shards / SacConfig::shards): results depend on
  // it, not on how many ranks hold the shards (curriculum/scale_out.h). 0: not given (1).
  int shards = 0;
  int64_t steps_per_subtask = 0;  // env steps per candidate (all its envs), non-target subtasks
  int64_t final_steps = 0;        // env steps per candidate of the last (target) subtask
  int eval_episodes = 0;          // evaluation episodes per candidate (one per evaluation env)
  int eval_horizon = 0;           // evaluation episodes are cut after this many steps
  int final_episodes = 0;         // episodes of the final evaluation on the target task
  int64_t eval_every = 0;         // lineage env steps between learning-curve points (0: 20 points)
  int curve_episodes = 16;        // target-task episodes per curve point and candidate (0: none)
  int threads = 0;
  uint64_t seed = 0;
  std::string created;  // UTC time the run was created, ISO 8601
};

// Fills the defaults of every unset field (nullopt or 0) for the env and method, and validates.
// Defaults: algo sac for goal-conditioned envs (EnvSpec::goal), ppo otherwise (sac/her force
// sac); samples 3 (1 for human/sac/her); num_envs 128 (ppo) / 16 (sac) per candidate;
// steps_per_subtask 1,000,000 (ppo) / 500,000 (sac) per candidate; final_steps 2 x
// steps_per_subtask; eval_episodes 16; eval_horizon the env's episode limit (it also cuts the
// learning-curve episodes); final_episodes 64; eval_every 0 = 20 curve points over the run's
// lineage; curve_episodes 16 (0: no curve); max_tasks 5; a replay:PATH is made absolute (resume
// from any directory); shards 1 (never chosen from the rank count, so that launching a run
// under mpirun changes no result). Throws std::invalid_argument (a usage error) naming the flag.
RunConfig resolve_run_config(RunConfig config);
// The methods that apply to `spec`'s env, in the order above: curricullm and zeroshot always;
// human with a built-in reward, human-alive with one with an alive bonus; sac (dense reward) and
// her (a built-in <env>_sparse reward) on goal-conditioned envs. resolve_run_config refuses any
// other, naming the env and these.
std::vector<Method> applicable_methods(const EnvSpec& spec);
// curricullm and zeroshot ask an LLM; the baselines (human, human-alive, sac, her) do not.
bool method_uses_llm(Method method);
// sac and her train SAC whatever --algo says.
bool method_trains_sac(Method method);
// The learner a run of `method` on `spec`'s env trains when --algo is not given: SAC for sac,
// her and goal-conditioned envs (as the paper), PPO otherwise.
Algo default_algo(const EnvSpec& spec, Method method);
// The built-in reward kernel a baseline trains: her the env's <env>_sparse kernel, sac its
// <env>_dense one (else the human reward), human-alive EnvSpec::human_alive_reward, human
// EnvSpec::human_reward. std::invalid_argument naming the method and env when there is none.
std::string builtin_method_reward(const EnvSpec& spec, Method method);

}  // namespace curricullm
