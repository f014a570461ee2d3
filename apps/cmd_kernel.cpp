// `curricullm kernel check|bench` and `curricullm bench kernel`: reward kernels from the command
// line. check: "ok" and exit 0, or the diagnostics on stderr and exit 1; bench: JIT vs AOT (vs
// PyTorch for `bench kernel`) throughput and compile times. Unknown env or unreadable file:
// exit 2.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/flags.h"
#include "apps/reward_file.h"
#include "bench/kernel_bench.h"
#include "core/io.h"
#include "jit/compile.h"
#include "robots/registry.h"

namespace curricullm {

namespace {

void add_check(CLI::App& kernel) {
  CLI::App* cmd = kernel.add_subcommand("check", "Compile a reward snippet in the JIT sandbox");
  auto env = std::make_shared<std::string>();
  auto file = std::make_shared<std::string>();
  auto no_cache = std::make_shared<bool>(false);
  cmd->add_option("--env", *env, "Env whose schema the reward is written against")->required();
  cmd->add_option("file", *file, "Reward snippet (defines reward_curriculum)")->required();
  cmd->add_flag("--no-cache", *no_cache, "Compile even if the JIT cache has the result");
  cmd->callback([env, file, no_cache] {
    const Schema& schema =
        usage_checked([&]() -> const Schema& { return find_env_spec(*env).schema; });
    std::string source = read_reward_file("reward file", *file);
    CompileOptions options;
    options.use_cache = !*no_cache;
    CompileResult r = compile_reward(schema, source, options);
    if (r.ok) {
      std::printf("ok\n");
      return;
    }
    std::fprintf(stderr, "%s", with_file_name(r.diagnostics, *file).c_str());
    command_exit_code() = 1;
  });
}

void add_bench(CLI::App& kernel) {
  CLI::App* cmd = kernel.add_subcommand(
      "bench", "Throughput of a reward snippet: JIT vs AOT (g++), compile times");
  auto config = std::make_shared<KernelBenchConfig>();
  auto file = std::make_shared<std::string>();
  auto num_envs = std::make_shared<int>(4096);
  auto json = std::make_shared<bool>(false);
  cmd->add_option("--env", config->env, "Env whose schema the reward is written against")
      ->required();
  cmd->add_option("file", *file, "Reward snippet (defines reward_curriculum)")->required();
  cmd->add_option("--num-envs", *num_envs, "Envs per kernel call")->check(kEnvCount);
  cmd->add_option("--min-seconds", config->min_seconds, "Timing budget per kernel")
      ->check(real_number(1e-6, 3600));
  cmd->add_flag("--json", *json, "One JSON object on the last line");
  cmd->callback([config, file, num_envs, json] {
    const Schema& schema =
        usage_checked([&]() -> const Schema& { return find_env_spec(config->env).schema; });
    config->source = read_reward_file("reward file", *file);
    // A snippet that does not compile reads as under `kernel check` (the file's name, not the
    // JIT's reward.cpp); the bench's own compiles then hit the cache.
    if (CompileResult c = compile_reward(schema, config->source); !c.ok) {
      std::fprintf(stderr, "%s", with_file_name(c.diagnostics, *file).c_str());
      command_exit_code() = 1;
      return;
    }
    config->source_name = *file;
    config->num_envs = {*num_envs};
    KernelBenchResult r = run_kernel_bench(*config);
    std::printf("%s", r.text().c_str());
    if (*json) std::printf("%s\n", r.json_single().c_str());
  });
}

}  // namespace

void add_kernel_command(CLI::App& app) {
  CLI::App* kernel = app.add_subcommand("kernel", "Reward kernels: check and benchmark snippets");
  kernel->require_subcommand(1);
  add_check(*kernel);
  add_bench(*kernel);
}

void add_bench_kernel_command(CLI::App& bench) {
  CLI::App* cmd = bench.add_subcommand(
      "kernel", "Basic Locomotion reward: JIT vs AOT (g++) vs PyTorch CPU, 1 thread");
  auto config = std::make_shared<KernelBenchConfig>();
  auto json = std::make_shared<bool>(false);
  auto no_torch = std::make_shared<bool>(false);
  config->num_envs = {4096, 65536};
  cmd->add_option("--num-envs", config->num_envs, "Env counts (comma-separated)")
      ->delimiter(',')
      ->check(kEnvCount);
  cmd->add_option("--min-seconds", config->min_seconds, "Timing budget per kernel and N")
      ->check(real_number(1e-6, 3600));
  cmd->add_flag("--no-torch", *no_torch, "Skip the PyTorch baseline");
  cmd->add_flag("--json", *json, "One JSON object on the last line");
  cmd->callback([config, json, no_torch] {
    config->env = "humanoid-velocity";
    config->source = basic_locomotion_source();
    config->source_name = "humanoid_basic_locomotion.cpp";
    config->vs_torch = !*no_torch;
    KernelBenchResult r = run_kernel_bench(*config);
    std::printf("%s", r.text().c_str());
    if (*json) std::printf("%s\n", r.json_all().c_str());
  });
}

}  // namespace curricullm
