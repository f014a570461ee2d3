#include "bench/loop_bench.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "core/json_line.h"
#include "curriculum/loop.h"
#include "kernels/reward_kernel.h"
#include "learners/group_trainer.h"
#include "robots/registry.h"

namespace curricullm {

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// Trains `groups` learners on `groups` equal groups of one batch of `total_envs` envs for
// `batch_steps` batch steps; returns the wall seconds of GroupTrainer::train.
double time_groups(const EnvSpec& spec, ThreadPool& pool, RewardKernelFn reward, int groups,
                   int total_envs, int64_t batch_steps, uint64_t seed) {
  BatchEnv batch(make_env(spec.name, total_envs), pool, BatchConfig{seed, 64});
  std::vector<EnvGroup> g(groups, EnvGroup{total_envs / groups, reward, {}});
  batch.set_groups(g);
  LearnerSpec l;
  l.algo = Algo::kPpo;
  GroupTrainer trainer(batch, make_group_learners(batch, l, seed));
  auto t0 = std::chrono::steady_clock::now();
  trainer.train(batch_steps * (total_envs / groups));
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

LoopBenchResult run_loop_bench(const LoopBenchConfig& c) {
  const EnvSpec& spec = find_env_spec(c.env);
  if (c.samples < 1 || c.num_envs < 1 || c.iterations < 1 || c.repeats < 1)
    throw std::invalid_argument(
        "bench loop: --samples, --num-envs, --iterations and --repeats "
        "must be >= 1");
  if (spec.human_reward.empty())
    throw std::invalid_argument("bench loop: env '" + c.env + "' has no built-in reward");
  LoopBenchResult r;
  r.env = c.env;
  r.samples = c.samples;
  r.num_envs = c.num_envs;
  {
    ThreadPool pool(c.threads);
    r.threads = pool.threads();
    RewardKernel reward = builtin_reward_kernel(spec.human_reward);
    const int total = c.samples * c.num_envs;
    r.batch_steps = static_cast<int64_t>(c.iterations) * PpoConfig{}.steps_per_env;
    std::vector<double> k_times, one_times;
    for (int i = 0; i < c.repeats; ++i) {
      one_times.push_back(time_groups(spec, pool, reward.fn(), 1, total, r.batch_steps, c.seed));
      k_times.push_back(
          time_groups(spec, pool, reward.fn(), c.samples, total, r.batch_steps, c.seed));
    }
    r.k_parallel_s = median(k_times);
    r.one_candidate_s = median(one_times);
    r.k_over_one = r.one_candidate_s > 0 ? r.k_parallel_s / r.one_candidate_s : 0;
    const double steps = static_cast<double>(r.batch_steps) * total;
    r.k_parallel_steps_per_s = r.k_parallel_s > 0 ? steps / r.k_parallel_s : 0;
    r.one_candidate_steps_per_s = r.one_candidate_s > 0 ? steps / r.one_candidate_s : 0;
  }
  if (!c.run) return r;
  namespace fs = std::filesystem;
  std::string tmpl = (fs::temp_directory_path() / "curricullm_bench_loop_XXXXXX").string();
  if (!mkdtemp(tmpl.data())) throw std::runtime_error("bench loop: cannot create a temp dir");
  const std::string root = tmpl;
  try {
    LoopOptions o;
    o.dir = root + "/run";
    o.compile.cache_dir = root + "/jit_cache";  // cold: every reward compiles
    RunConfig& rc = o.config;
    rc.env = c.env;
    rc.method = Method::kCurricullm;
    rc.llm = "builtin";
    rc.samples = c.samples;
    rc.num_envs = c.num_envs;
    rc.steps_per_subtask = c.steps_per_subtask;
    rc.final_steps = c.final_steps;
    rc.eval_episodes = c.eval_episodes;
    rc.eval_horizon = c.eval_horizon;
    rc.final_episodes = c.final_episodes;
    rc.threads = c.threads;
    rc.seed = c.seed;
    o.config = resolve_run_config(rc);
    LoopResult run = run_loop(o);
    const LoopTiming& t = run.timing;
    r.has_run = true;
    r.subtasks = static_cast<int>(run.curriculum.size());
    r.run_s = t.total, r.llm_s = t.llm, r.train_s = t.train, r.prompt_parse_s = t.prompt_parse;
    r.compile_s = t.compile, r.train_setup_s = t.train_setup, r.eval_s = t.eval;
    r.other_s = t.other, r.overhead_share = t.overhead_share();
    r.train_env_steps = t.train_env_steps;
    const double work = t.total - t.llm;
    r.loop_overhead_share = work > 0 ? (t.prompt_parse + t.compile + t.eval) / work : 0;
  } catch (...) {
    std::error_code ec;
    fs::remove_all(root, ec);
    throw;
  }
  std::error_code ec;
  fs::remove_all(root, ec);
  return r;
}

std::string LoopBenchResult::json() const {
  JsonLine j;
  j.add("bench", "loop").add("env", env).add("samples", samples).add("num_envs", num_envs);
  j.add("threads", threads).add("batch_steps", batch_steps);
  j.add("k_parallel_s", k_parallel_s).add("one_candidate_s", one_candidate_s);
  j.add("k_over_one", k_over_one);
  j.add("k_parallel_steps_per_s", k_parallel_steps_per_s);
  j.add("one_candidate_steps_per_s", one_candidate_steps_per_s);
  if (has_run) {
    j.add("run_subtasks", subtasks).add("run_s", run_s).add("run_llm_s", llm_s);
    j.add("run_train_s", train_s).add("run_prompt_parse_s", prompt_parse_s);
    j.add("run_compile_s", compile_s).add("run_train_setup_s", train_setup_s);
    j.add("run_eval_s", eval_s).add("run_other_s", other_s);
    j.add("run_train_env_steps", train_env_steps).add("overhead_share", overhead_share);
    j.add("loop_overhead_share", loop_overhead_share);
  }
  return j.str();
}

std::string LoopBenchResult::text() const {
  std::ostringstream s;
  s << "(a) " << samples << " candidates x " << num_envs << " envs in one batch: " << k_parallel_s
    << " s; one candidate x " << samples * num_envs << " envs: " << one_candidate_s << " s ("
    << batch_steps << " batch steps each, " << threads << " threads); ratio " << k_over_one
    << " (target <= 1.2)\n";
  if (has_run)
    s << "(b) run of " << subtasks << " subtasks: " << run_s << " s = training " << train_s
      << " s + LLM " << llm_s << " s + overhead (prompts/parsing " << prompt_parse_s
      << " s, compile " << compile_s << " s, batches/learners/checkpoints " << train_setup_s
      << " s, evaluation " << eval_s << " s, other " << other_s << " s); overhead share "
      << overhead_share
      << " (target <= 0.05); prompts + parsing + compile + evaluation only: " << loop_overhead_share
      << "\n";
  return s.str();
}

}  // namespace curricullm
