#include "curriculum/run_config.h"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include "core/io.h"
#include "core/text.h"
#include "curriculum/budgets.h"
#include "curriculum/prompts.h"
#include "curriculum/text_util.h"
#include "kernels/builtin_kernels.h"
#include "learners/ppo.h"
#include "learners/sac.h"
#include "robots/registry.h"

namespace curricullm {

namespace {

std::string goal_env_list() {
  std::string out;
  for (const EnvEntry& e : env_registry())
    if (e.spec().goal.dim > 0) out += (out.empty() ? "" : ", ") + e.spec().name;
  return out;
}

// A built-in kernel of `spec`'s env whose name ends with `suffix`, or nullptr.
const BuiltinKernel* env_kernel_with_suffix(const EnvSpec& spec, const std::string& suffix) {
  for (const BuiltinKernel& k : builtin_kernels())
    if (k.env == spec.name && k.name.size() > suffix.size() &&
        k.name.substr(k.name.size() - suffix.size()) == suffix)
      return &k;
  return nullptr;
}

}  // namespace

bool method_uses_llm(Method method) {
  return method == Method::kCurricullm || method == Method::kZeroshot;
}

Algo default_algo(const EnvSpec& spec, Method method) {
  return method_trains_sac(method) || spec.goal.dim > 0 ? Algo::kSac : Algo::kPpo;
}

bool method_trains_sac(Method method) {
  return method == Method::kSac || method == Method::kHer;
}

// The reward of the no-LLM methods.
std::string builtin_method_reward(const EnvSpec& spec, Method method) {
  if (method == Method::kHer) {
    const BuiltinKernel* k = env_kernel_with_suffix(spec, "_sparse");
    if (!k)
      throw std::invalid_argument("--method her: env '" + spec.name + "' has no sparse reward");
    return std::string(k->name);
  }
  if (method == Method::kSac)
    if (const BuiltinKernel* k = env_kernel_with_suffix(spec, "_dense"))
      return std::string(k->name);
  if (method == Method::kHumanAlive) {
    if (spec.human_alive_reward.empty())
      throw std::invalid_argument("--method human-alive: env '" + spec.name +
                                  "' has no human reward with an alive bonus");
    return spec.human_alive_reward;
  }
  if (spec.human_reward.empty())
    throw std::invalid_argument("--method " + method_name(method) + ": env '" + spec.name +
                                "' has no built-in reward");
  return spec.human_reward;
}

std::vector<Method> applicable_methods(const EnvSpec& spec) {
  std::vector<Method> out = {Method::kCurricullm, Method::kZeroshot};  // any schema
  if (!spec.human_reward.empty()) out.push_back(Method::kHuman);
  if (!spec.human_alive_reward.empty()) out.push_back(Method::kHumanAlive);
  if (spec.goal.dim > 0) {
    if (env_kernel_with_suffix(spec, "_dense") || !spec.human_reward.empty())
      out.push_back(Method::kSac);
    if (env_kernel_with_suffix(spec, "_sparse")) out.push_back(Method::kHer);
  }
  return out;
}

RunConfig resolve_run_config(RunConfig c) {
  const EnvSpec& spec = find_env_spec(c.env);  // unknown env: invalid_argument
  const std::string method = method_name(c.method);
  const bool sac_method = method_trains_sac(c.method);
  const std::vector<Method> applicable = applicable_methods(spec);
  if (std::find(applicable.begin(), applicable.end(), c.method) == applicable.end()) {
    std::string why = sac_method && spec.goal.dim <= 0
                          ? "it needs a goal-conditioned env (" + goal_env_list() + ")"
                      : c.method == Method::kHumanAlive
                          ? "the env has no human reward with an alive bonus (the humanoid's "
                            "Table I has that row)"
                          : "the env has no built-in " +
                                std::string(c.method == Method::kHer ? "sparse " : "") + "reward";
    std::vector<std::string> names;
    for (Method m : applicable) names.push_back(method_name(m));
    throw std::invalid_argument("--method " + method + " does not apply to env '" + spec.name +
                                "': " + why + "; methods for " + spec.name + ": " +
                                join(names, ", "));
  }
  if (!c.algo) c.algo = default_algo(spec, c.method);
  if (sac_method && c.algo != Algo::kSac)
    throw std::invalid_argument("--method " + method + " trains SAC; --algo " + algo_name(*c.algo) +
                                " does not apply");
  if (c.algo == Algo::kSac) {
    if (c.sac_preset.empty()) c.sac_preset = "robotics";
    if (c.sac_preset != "robotics" && c.sac_preset != "sb3")
      throw std::invalid_argument("unknown --sac-preset '" + c.sac_preset +
                                  "' (expected robotics or sb3)");
  } else if (!c.sac_preset.empty()) {
    throw std::invalid_argument("--sac-preset applies to SAC runs only (this run trains " +
                                algo_name(*c.algo) + ")");
  }
  if (c.algo != Algo::kPpo && !c.ppo_options.empty())
    throw std::invalid_argument("--ppo applies to PPO runs only (this run trains " +
                                algo_name(*c.algo) + ")");
  if (c.algo != Algo::kSac && !c.sac_options.empty())
    throw std::invalid_argument("--sac applies to SAC runs only (this run trains " +
                                algo_name(*c.algo) + ")");
  PpoConfig checked;
  for (const std::string& option : c.ppo_options) set_ppo_option(checked, option);
  check_ppo_config(checked);
  if (c.algo == Algo::kSac) {
    SacConfig checked_sac = SacConfig::preset(c.sac_preset);
    for (const std::string& option : c.sac_options) set_sac_option(checked_sac, option);
    check_sac_config(checked_sac);
    // SacLearner refuses the same, but only when a candidate starts; refused here, before any
    // run directory exists. The carried replay is one buffer whose rewards the task code
    // recomputes (HER's are the env's own). 0 shards means 1.
    if (checked_sac.finetune_replay && (c.method == Method::kHer || c.shards > 1))
      throw std::invalid_argument(
          "--sac finetune_replay=1 needs shards=1 and no HER (this run " +
          std::string(c.method == Method::kHer ? "is --method her" : "has --shards > 1") + ")");
  }
  const bool llm = method_uses_llm(c.method);
  if (!llm) {
    if (c.samples > 1)
      throw std::invalid_argument("--method " + method +
                                  " trains one candidate (a built-in reward); --samples must be 1");
    c.samples = 1;
    c.llm = "none";
  } else {
    // The paper's K (budgets.h: 4 for the humanoid) under --protocol paper, else 3.
    if (!c.samples) c.samples = c.protocol == Protocol::kPaper ? paper_samples(spec) : 3;
    if (*c.samples < 1 || *c.samples > 16)
      throw std::invalid_argument("--samples must be in [1, 16] (got " +
                                  std::to_string(*c.samples) + ")");
    if (c.llm.empty()) c.llm = "builtin";
    if (c.llm.rfind("replay:", 0) == 0) {
      std::string path = c.llm.substr(7);
      if (path.empty()) throw std::invalid_argument("--llm replay: needs a path (replay:PATH)");
      if (std::string problem = input_file_problem(path); !problem.empty())
        throw std::invalid_argument("--llm replay:" + path + ": " + problem);
      // Absolute, so that --resume works from any directory.
      c.llm = "replay:" + std::filesystem::absolute(path).lexically_normal().string();
    } else if (c.llm != "builtin" && c.llm != "openai") {
      throw std::invalid_argument("unknown --llm '" + c.llm +
                                  "' (expected builtin, openai or replay:PATH)");
    }
  }
  const bool ppo = c.algo == Algo::kPpo;
  if (c.num_envs == 0) c.num_envs = ppo ? 128 : 16;
  if (c.steps_per_subtask == 0) c.steps_per_subtask = ppo ? 1000000 : 500000;
  if (c.final_steps == 0) c.final_steps = 2 * c.steps_per_subtask;
  if (c.eval_episodes == 0) c.eval_episodes = 16;
  if (c.eval_horizon == 0) c.eval_horizon = spec.max_episode_steps;
  if (c.final_episodes == 0) c.final_episodes = 64;
  if (c.max_tasks == 0) c.max_tasks = 5;
  auto positive = [](const char* flag, int64_t v) {
    if (v < 1)
      throw std::invalid_argument(std::string(flag) + " must be >= 1 (got " + std::to_string(v) +
                                  ")");
  };
  positive("--num-envs", c.num_envs);
  // The flags' ranges (apps/flags.h) for what only a config.json can hold otherwise.
  if (c.num_envs > 1000000)
    throw std::invalid_argument("--num-envs must be <= 1000000 (got " + std::to_string(c.num_envs) +
                                ")");
  if (!(c.temperature >= 0 && c.temperature <= 2))
    throw std::invalid_argument("--temperature must be in [0, 2] (got " +
                                format_number(c.temperature) + ")");
  positive("--steps-per-subtask", c.steps_per_subtask);
  positive("--final-steps", c.final_steps);
  positive("--eval-episodes", c.eval_episodes);
  positive("--eval-horizon", c.eval_horizon);
  positive("--final-episodes", c.final_episodes);
  positive("--max-parse-tries", c.max_parse_tries);
  if (c.max_repair_rounds < 0) throw std::invalid_argument("--max-repair-rounds must be >= 0");
  if (c.eval_every < 0)
    throw std::invalid_argument("--eval-every must be >= 0 (got " + std::to_string(c.eval_every) +
                                "; 0 = 20 points over the run)");
  if (c.curve_episodes < 0)
    throw std::invalid_argument("--curve-episodes must be >= 0 (got " +
                                std::to_string(c.curve_episodes) + "; 0 = no learning curve)");
  if (c.max_tasks < 1 || c.max_tasks > 5)
    throw std::invalid_argument("--max-tasks must be in [1, 5] (got " +
                                std::to_string(c.max_tasks) + ")");
  if (c.protocol == Protocol::kPaper && paper_family(spec).empty()) {
    std::vector<std::string> gym, locomotion;
    for (const std::string& name : env_names()) {
      const std::string family = paper_family(find_env_spec(name));
      if (family == "gym") gym.push_back(name);
      if (family == "locomotion") locomotion.push_back(name);
    }
    throw std::invalid_argument(
        "--protocol paper applies to the paper's env families: goal-conditioned Gym envs (" +
        join(gym, ", ") + ") and velocity-command locomotion (" + join(locomotion, ", ") +
        "); env '" + c.env + "' is neither");
  }
  if (c.eval_horizon > spec.max_episode_steps) c.eval_horizon = spec.max_episode_steps;
  if (c.shards == 0) c.shards = 1;
  if (c.shards < 1 || c.shards > 256)
    throw std::invalid_argument("--shards must be in [1, 256] (got " + std::to_string(c.shards) +
                                ")");
  if (c.num_envs % c.shards != 0)
    throw std::invalid_argument("--num-envs " + std::to_string(c.num_envs) +
                                " does not split into " + std::to_string(c.shards) +
                                " equal shards (--shards)");
  if (c.threads < 0) throw std::invalid_argument("--threads must be >= 0");
  return c;
}

}  // namespace curricullm
