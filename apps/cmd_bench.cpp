// `curricullm bench env ...`: throughput measurements with their baselines in the same run.
#include <cstdio>
#include <memory>

#include "apps/commands.h"
#include "apps/flags.h"
#include "apps/input_files.h"
#include "bench/env_bench.h"
#include "bench/learner_bench.h"
#include "bench/loop_bench.h"
#include "bench/scale_bench.h"
#include "core/cluster.h"
#include "learners/learner.h"
#include "robots/registry.h"
#include "robots/urdf.h"

namespace curricullm {

namespace {

void add_bench_env(CLI::App& bench) {
  CLI::App* cmd = bench.add_subcommand("env", "Env stepping: batch vs raw loop (vs MuJoCo)");
  auto config = std::make_shared<EnvBenchConfig>();
  auto json = std::make_shared<bool>(false);
  auto vs = std::make_shared<std::string>();
  cmd->add_option("--env", config->env, "Env name")->required();
  cmd->add_option("--num-envs", config->num_envs, "Number of envs")->check(kEnvCount);
  cmd->add_option("--steps", config->steps, "Env steps to time")
      ->check(count_range(config->steps, 1));
  cmd->add_option("--threads", config->threads, "Threads (default: all cores)")
      ->check(count_range(config->threads, 0));
  cmd->add_option("--block-size", config->block_size, "Envs per task")
      ->check(count_range(config->block_size, 1));
  cmd->add_option("--seed", config->seed, "Seed of the random actions")->check(seed_number());
  // The random sources only (those before kPolicy in the enum): a policy comes with --policy.
  static const std::vector<std::string> random_sources(
      action_source_names().begin(),
      action_source_names().begin() + static_cast<int>(ActionSource::kPolicy));
  CLI::Option* actions = add_choice<ActionSource>(
      cmd, "--actions", config->actions, random_sources,
      "uniform (default): U(-1, 1); gaussian: N(0, 1), clamped (an untrained PPO policy)");
  auto policy_path = std::make_shared<std::string>();
  auto policy = std::make_shared<Policy>();
  cmd->add_option("--policy", *policy_path,
                  "Step under this checkpoint's deterministic policy (its inference not timed): "
                  "the states a trained policy drives the robots into")
      ->excludes(actions);
  cmd->add_option("--vs", *vs, "Peer to compare against (mujoco)")
      ->check(CLI::IsMember({"mujoco"}));
  cmd->add_option("--robot-urdf", config->robot_urdf,
                  "humanoid-velocity: load the robot from this URDF instead of the built-in model");
  cmd->add_flag("--json", *json, "One JSON object on the last line");
  cmd->callback([config, json, vs, policy_path, policy] {
    config->vs_mujoco = *vs == "mujoco";
    usage_checked([&] {
      const EnvSpec& spec = find_env_spec(config->env);
      check_mujoco_peer(*config);
      check_env_options(config->env, {config->robot_urdf, ""});
      if (!config->robot_urdf.empty()) load_urdf(config->robot_urdf);
      if (policy_path->empty()) return;
      *policy = load_input_policy("--policy", *policy_path, spec, std::nullopt);
      config->actions = ActionSource::kPolicy;
      config->policy = policy.get();
    });
    EnvBenchResult r = run_env_bench(*config);
    std::printf("%s", r.text().c_str());
    if (*json) std::printf("%s\n", r.json().c_str());
  });
}

void add_bench_learner(CLI::App& bench) {
  CLI::App* cmd =
      bench.add_subcommand("learner", "Learner update throughput vs sgemm (SAC: pendulum solve)");
  auto config = std::make_shared<LearnerBenchConfig>();
  auto json = std::make_shared<bool>(false);
  add_choice<Algo>(cmd, "--algo", config->algo, algo_names(), "ppo or sac")->required();
  cmd->add_option("--preset", config->preset, "SAC preset: pendulum (default), sb3 or robotics")
      ->check(CLI::IsMember({"pendulum", "sb3", "robotics"}));
  cmd->add_option("--threads", config->threads, "Threads (default: all cores)")
      ->check(count_range(config->threads, 0));
  cmd->add_option("--num-envs", config->num_envs, "PPO: envs in the rollout")->check(kEnvCount);
  cmd->add_option("--steps-per-env", config->steps_per_env, "PPO: rollout length")
      ->check(count_range(config->steps_per_env, 1));
  cmd->add_option("--repeats", config->repeats, "PPO: timed updates")
      ->check(count_range(config->repeats, 1));
  cmd->add_flag("--bf16", config->bf16,
                "Also time the update with bf16 products (AMX or AVX512-BF16)");
  cmd->add_option("--gradient-steps", config->sac_gradient_steps, "SAC: timed gradient steps")
      ->check(count_range(config->sac_gradient_steps, 1));
  cmd->add_option("--max-solve-steps", config->max_solve_steps, "SAC: pendulum step budget")
      ->check(count_range(config->max_solve_steps, 1));
  cmd->add_flag("!--no-solve", config->solve, "SAC: skip the pendulum solve");
  cmd->add_option("--solve-seeds", config->solve_seeds, "SAC: pendulum solves (median)")
      ->check(count_range(config->solve_seeds, 1));
  cmd->add_option("--seed", config->seed, "Seed")->check(seed_number());
  cmd->add_flag("--json", *json, "One JSON object on the last line");
  cmd->callback([config, json] {
    usage_checked([&] { check_learner_bench(*config); });
    LearnerBenchResult r = run_learner_bench(*config);
    std::printf("%s", r.text().c_str());
    if (*json) std::printf("%s\n", r.json().c_str());
  });
}

void add_bench_loop(CLI::App& bench) {
  CLI::App* cmd = bench.add_subcommand(
      "loop", "CurricuLLM loop: K candidates in parallel vs one, loop overhead of a small run");
  auto config = std::make_shared<LoopBenchConfig>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("--env", config->env, "Env name (default ant)");
  cmd->add_option("--samples", config->samples, "K candidates (default 3)")
      ->check(whole_number(1, 16));
  cmd->add_option("--num-envs", config->num_envs, "Envs per candidate (default 64)")
      ->check(kEnvCount);
  cmd->add_option("--iterations", config->iterations, "(a) PPO rollouts per timing")
      ->check(count_range(config->iterations, 1));
  cmd->add_option("--repeats", config->repeats, "(a) alternating timings per case")
      ->check(count_range(config->repeats, 1));
  cmd->add_flag("!--no-run", config->run, "Skip (b), the small run");
  cmd->add_option("--steps-per-subtask", config->steps_per_subtask, "(b) steps per candidate")
      ->check(count_range(config->steps_per_subtask, 1));
  cmd->add_option("--final-steps", config->final_steps, "(b) steps per target candidate")
      ->check(count_range(config->final_steps, 1));
  cmd->add_option("--eval-episodes", config->eval_episodes, "(b) episodes per candidate")
      ->check(count_range(config->eval_episodes, 1));
  cmd->add_option("--eval-horizon", config->eval_horizon, "(b) evaluation horizon (steps)")
      ->check(count_range(config->eval_horizon, 1));
  cmd->add_option("--threads", config->threads, "Threads (default: all cores)")
      ->check(count_range(config->threads, 0));
  cmd->add_option("--seed", config->seed, "Seed")->check(seed_number());
  cmd->add_flag("--json", *json, "One JSON object on the last line");
  cmd->callback([config, json] {
    usage_checked([&] { find_env_spec(config->env); });
    LoopBenchResult r = run_loop_bench(*config);
    std::printf("%s", r.text().c_str());
    if (*json) std::printf("%s\n", r.json().c_str());
  });
}

void add_bench_scale(CLI::App& bench) {
  CLI::App* cmd = bench.add_subcommand(
      "scale", "MPI scale-out (mpirun -np R): R ranks x 1 thread vs 1 rank x R threads");
  auto config = std::make_shared<ScaleBenchConfig>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("--env", config->env, "Env name (default ant)");
  cmd->add_option("--num-envs", config->num_envs,
                  "Data-parallel: envs over all ranks; candidates: envs per candidate (default "
                  "256)")
      ->check(kEnvCount);
  cmd->add_option("--iterations", config->iterations, "PPO iterations per timing (default 3)")
      ->check(count_range(config->iterations, 1));
  cmd->add_option("--repeats", config->repeats, "Alternating timings per layout (default 3)")
      ->check(count_range(config->repeats, 1));
  cmd->add_option("--seed", config->seed, "Seed")->check(seed_number());
  cmd->add_flag("--json", *json, "One JSON object on the last line");
  cmd->callback([config, json] {
    usage_checked([&] {
      find_env_spec(config->env);
      if (!cluster_compiled())
        throw UsageError("bench scale: this build has no MPI (install libopenmpi-dev and rebuild)");
      check_scale_bench(*config);
    });
    ScaleBenchResult r = run_scale_bench(*config);
    if (!cluster_root()) return;
    std::printf("%s", r.text().c_str());
    if (*json) std::printf("%s\n", r.json().c_str());
  });
}

}  // namespace

void add_bench_command(CLI::App& app) {
  CLI::App* bench = app.add_subcommand("bench", "Throughput benchmarks (with baselines)");
  bench->require_subcommand(1);
  add_bench_env(*bench);
  add_bench_learner(*bench);
  add_bench_loop(*bench);
  add_bench_scale(*bench);
  add_bench_kernel_command(*bench);
}

}  // namespace curricullm
