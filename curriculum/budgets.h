// The training budgets of `curricullm experiment --budget small|paper`: per env, the envs per
// candidate, env steps per subtask and of the target subtask, the baselines' steps and K. "paper"
// holds the paper's numbers (METHOD.md: the official code's SB3 and rsl_rl runs) for the four envs
// it has; "small" is sized for this 2-core machine.
#pragma once

#include <cstdint>
#include <string>

#include "core/env.h"
#include "curriculum/run_dir.h"

namespace curricullm {

struct Budget {
  int num_envs;
  int64_t steps_per_subtask, final_steps;  // curricullm's subtasks and its target subtask
  int64_t baseline_steps;                  // 0: the curricullm lineage's steps
  int samples;
};

// std::invalid_argument for an unknown budget or an env the paper has no budget for.
Budget budget_of(const EnvSpec& spec, const std::string& budget, bool ppo);

// What a run's configuration lacks of the paper's budget for its env (--protocol paper says so
// in the run's first lines and its report): "" when nothing; "the paper has no budget for env
// 'ant'"; or e.g. "final steps 6000 < 3000000, steps per subtask 3000 < 500000".
std::string paper_budget_shortfall(const RunConfig& config);
// The paper's K (candidates per subtask) for `spec`: its paper budget's, 3 where it has none.
int paper_samples(const EnvSpec& spec);

}  // namespace curricullm
