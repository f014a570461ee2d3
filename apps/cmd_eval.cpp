// `curricullm eval --env E --policy CKPT`: a saved policy on the target task (target ranges, the
// env's built-in reward as the return), the same evaluation as a run's metrics.json.
// `--goal FILE` evaluates on other goal/command ranges (`train --goal`'s format; dimensions not
// named keep their target range), e.g. one fixed command to see whether a policy follows it.
// Actions are the policy's mean (SB3's deterministic=True, what a run's metrics.json reports);
// `--sample-actions` draws them from the policy's distribution instead (deterministic=False),
// seeded by --seed, e.g. to see whether a SAC policy's training success needs its noise.
#include <cstdio>
#include <memory>

#include "apps/commands.h"
#include "apps/flags.h"
#include "apps/input_files.h"
#include "core/goal_ranges.h"
#include "core/io.h"
#include "core/json_line.h"
#include "curriculum/run_eval.h"
#include "robots/registry.h"

namespace curricullm {

namespace {

// Clearer messages than CLI::PositiveNumber ("Value 0 not in range 1 to 1000000000000").

struct EvalFlags {
  std::string env, policy, goal_file;
  int episodes = 64, horizon = 0, threads = 0;
  uint64_t seed = 0;
  bool json = false, sample_actions = false;
};

void run_eval(const EvalFlags& f) {
  const EnvSpec& spec = usage_checked([&]() -> const EnvSpec& { return find_env_spec(f.env); });
  Policy policy = load_input_policy("--policy", f.policy, spec);
  RolloutSettings settings{f.episodes, f.horizon, f.seed, {}, f.sample_actions};
  if (f.sample_actions && !policy.can_sample())
    throw UsageError("--sample-actions: " + f.policy + ": " + kPolicyCannotSample);
  if (!f.goal_file.empty())  // a goal block is a few lines
    settings.goals = usage_checked([&] {
      return parse_goal_ranges(read_input_file("--goal", f.goal_file, 64 * 1024), spec,
                               f.goal_file);
    });
  ThreadPool pool(f.threads);
  FinalMetrics m = evaluate_final(spec, pool, policy, settings, f.policy);
  const std::string task = f.goal_file.empty() ? "target task" : "goal ranges of " + f.goal_file;
  std::printf("%s on %s (%s, %s actions): %s\n", f.policy.c_str(), f.env.c_str(), task.c_str(),
              f.sample_actions ? "sampled" : "mean", final_metrics_text(m).c_str());
  if (!f.json) return;
  JsonLine j;
  j.add("env", f.env).add("policy", f.policy);
  if (!f.goal_file.empty()) j.add("goals", f.goal_file);
  j.add("actions", f.sample_actions ? "sampled" : "mean");
  j.add("episodes", m.episodes);
  j.add("horizon", m.horizon);
  j.add("mean_return", m.episode_return.mean).add("mean_return_std", m.episode_return.std);
  j.add("episode_length", m.episode_length.mean).add("episode_length_std", m.episode_length.std);
  if (m.has_success) j.add("success_rate", m.success_rate);
  for (const auto& [cause, fraction] : m.terminations) j.add("termination_" + cause, fraction);
  for (const auto& [name, v] : m.metrics) j.add(name, v.mean).add(name + "_std", v.std);
  std::printf("%s\n", j.str().c_str());
}

}  // namespace

void add_eval_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "Evaluate a saved policy on the target task or given goal ranges (mean actions unless "
      "--sample-actions)");
  auto f = std::make_shared<EvalFlags>();
  cmd->add_option("--env", f->env, "Env name")->required();
  cmd->add_option("--policy", f->policy, "Learner checkpoint (policy.ckpt)")->required();
  cmd->add_option("--episodes", f->episodes, "Episodes (one per env, default 64)")
      ->check(count_range(f->episodes, 1));
  cmd->add_option("--horizon", f->horizon,
                  "Cut episodes after this many steps (default: the "
                  "env's limit)")
      ->check(count_range(f->horizon, 1));
  cmd->add_option("--goal", f->goal_file,
                  "Goal/command ranges to evaluate on instead of the target's (`train --goal`'s "
                  "format: one `name: [lo, hi]` per line)");
  cmd->add_option("--seed", f->seed,
                  "Seed of the evaluation envs (and of the action noise with --sample-actions)")
      ->check(seed_number());
  cmd->add_option("--threads", f->threads, "Threads (default: all cores)")
      ->check(count_range(f->threads, 0));
  cmd->add_flag("--sample-actions", f->sample_actions,
                "Draw actions from the policy's distribution (seeded by --seed) instead of "
                "acting by its mean");
  cmd->add_flag("--json", f->json, "One JSON object on the last line");
  cmd->callback([f] { run_eval(*f); });
}

}  // namespace curricullm
