#include "curriculum/budgets.h"

#include <stdexcept>
#include <vector>

#include "curriculum/text_util.h"
#include "robots/registry.h"

namespace curricullm {

Budget budget_of(const EnvSpec& spec, const std::string& budget, bool ppo) {
  const std::string& e = spec.name;
  if (budget == "small") {
    if (e == "point-reach") return {16, 5000, 15000, 0, 3};
    if (e == "pendulum") return {64, 50000, 100000, 0, 3};
    // fetch-push, fetch-slide, antmaze-umaze: 180k env steps on the lineage (the designer's 3
    // Fetch subtasks; 4 on AntMaze: 210k), so that 4 methods x 5 seeds of fetch-push take about
    // an hour with --jobs 2 (SAC's robotics preset at ~1000 env steps/s per core).
    if (!ppo) return {16, 30000, 120000, 0, 3};
    return {128, 250000, 500000, 0, 3};  // ant, humanoid-velocity
  }
  if (budget == "paper") {
    // METHOD.md: SB3 SAC with 16 envs (AntMaze 8), 0.5M steps per candidate and subtask, the
    // last subtask 3M (Push) / 5M (Slide, AntMaze), baselines 10-13M; the humanoid's rsl_rl
    // runs: 4096 envs x 24 steps x 4000 iterations per subtask, K = 4.
    if (e == "fetch-push") return {16, 500000, 3000000, 10000000, 3};
    if (e == "fetch-slide") return {16, 500000, 5000000, 13000000, 3};
    if (e == "antmaze-umaze") return {8, 500000, 5000000, 13000000, 3};
    if (e == "humanoid-velocity") {
      const int64_t s = 4096ll * 24 * 4000;
      return {4096, s, s, 0, 4};
    }
    throw std::invalid_argument(
        "--budget paper: the paper has no budget for env '" + e +
        "' (it has for fetch-push, fetch-slide, antmaze-umaze, humanoid-velocity)");
  }
  throw std::invalid_argument("unknown --budget '" + budget + "' (expected small or paper)");
}

int paper_samples(const EnvSpec& spec) {
  try {
    return budget_of(spec, "paper", spec.goal.dim == 0).samples;
  } catch (const std::invalid_argument&) {
    return 3;
  }
}

std::string paper_budget_shortfall(const RunConfig& c) {
  const EnvSpec& spec = find_env_spec(c.env);
  Budget paper{};
  try {
    paper = budget_of(spec, "paper", c.algo == Algo::kPpo);
  } catch (const std::invalid_argument&) {
    return "the paper has no budget for env '" + c.env + "'";
  }
  const bool baseline = c.method != Method::kCurricullm;
  const int64_t final_steps =
      baseline && paper.baseline_steps > 0 ? paper.baseline_steps : paper.final_steps;
  std::vector<std::string> short_of;
  auto check = [&](const char* what, int64_t have, int64_t want) {
    if (have < want)
      short_of.push_back(std::string(what) + " " + std::to_string(have) + " < " +
                         std::to_string(want));
  };
  check("envs per candidate", c.num_envs, paper.num_envs);
  if (!baseline) {
    check("samples", c.samples.value_or(0), paper.samples);
    check("steps per subtask", c.steps_per_subtask, paper.steps_per_subtask);
  }
  check("final steps", c.final_steps, final_steps);
  return join(short_of, ", ");
}

}  // namespace curricullm
