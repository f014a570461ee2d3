// `curricullm run`: the CurricuLLM loop (and its baselines) into a resumable run directory.
// Flags in, curriculum/loop.h does the work. Progress: a live status line on a TTY (stderr),
// plain log lines otherwise; the summary and the optional --json line go to stdout.
// Test hook: CURRICULLM_TEST_KILL_AT=<point> (LoopOptions::kill_at) makes the run kill itself
// with SIGKILL at that point, for the kill -9 + --resume tests.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>

#include "apps/commands.h"
#include "apps/flags.h"
#include "core/cluster.h"
#include "core/json_line.h"
#include "curriculum/loop.h"
#include "curriculum/scale_out.h"
#include "robots/registry.h"

namespace curricullm {

namespace {

// Clearer messages than CLI::PositiveNumber ("Value 0 not in range 1 to 1000000000000").

struct RunFlags {
  RunConfig config;
  std::string out, resume;
  int llm_timeout_s = 300;
  int llm_tries = 6;
  bool json = false;
  int threads = -1;
  int ranks_per_candidate = 0;
};

// Writes log lines and the live status line to stderr without mixing them up.
class Console {
 public:
  explicit Console(bool tty) : tty_(tty) {}
  void log(const std::string& line) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (status_shown_) std::fprintf(stderr, "\r\033[K");
    std::fprintf(stderr, "[run] %s\n", line.c_str());
    if (status_shown_) std::fprintf(stderr, "%s", status_.c_str());
    std::fflush(stderr);
  }
  void status(const std::string& text) {
    std::lock_guard<std::mutex> lock(mutex_);
    status_ = text.empty() ? "" : "[run] " + text;
    std::fprintf(stderr, "\r\033[K%s", status_.c_str());
    status_shown_ = !text.empty();
    std::fflush(stderr);
  }
  bool tty() const { return tty_; }

 private:
  bool tty_;
  bool status_shown_ = false;
  std::string status_;
  std::mutex mutex_;
};

std::string mean_std(const MeanStd& m) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.4g \xC2\xB1 %.3g", m.mean, m.std);
  return buf;
}

void print_summary(const LoopResult& r, bool json) {
  std::printf("run directory: %s\n", r.dir.c_str());
  std::printf("method %s on %s, LLM: %s, seed %llu\n", method_name(r.config.method).c_str(),
              r.config.env.c_str(), r.llm_label.c_str(),
              static_cast<unsigned long long>(r.config.seed));
  for (size_t n = 0; n < r.curriculum.size() && n < r.decisions.size(); ++n)
    std::printf("  subtask %zu %s: chose candidate %d\n", n + 1, r.curriculum[n].name.c_str(),
                r.decisions[n].agent);
  const FinalMetrics& f = r.final;
  std::printf("final metrics (target task, %d episodes):\n", f.episodes);
  std::printf("  mean return     %s\n", mean_std(f.episode_return).c_str());
  std::printf("  episode length  %s steps\n", mean_std(f.episode_length).c_str());
  if (f.has_success) std::printf("  success rate    %.1f%%\n", 100 * f.success_rate);
  for (const auto& [name, m] : f.metrics)
    std::printf("  %-15s %s\n", name.c_str(), mean_std(m).c_str());
  std::printf("wrote %s/metrics.json and %s/report.html\n", r.dir.c_str(), r.dir.c_str());
  const LoopTiming& t = r.timing;
  // Evaluation rollouts are split out of the overhead: their share is set by the run's
  // evaluation budget (--eval-episodes x --eval-horizon against --steps-per-subtask), which a
  // small run like scripts/demo keeps large on purpose; the rest is the loop's own cost.
  if (!r.already_complete) {
    const double work = t.total - t.llm;
    const double eval_share = work > 0 ? t.eval / work : 0;
    std::printf(
        "time: %.1f s (training %.1f s, LLM %.1f s, evaluation %.1f s, compile %.1f s); without "
        "LLM calls: evaluation rollouts %.1f%%, other loop overhead %.1f%%\n",
        t.total, t.train, t.llm, t.eval, t.compile, 100 * eval_share,
        100 * std::max(0.0, t.overhead_share() - eval_share));
  }
  if (!json) return;
  JsonLine j;
  j.add("run_dir", r.dir).add("env", r.config.env).add("method", method_name(r.config.method));
  j.add("llm", r.llm_label).add("seed", static_cast<int64_t>(r.config.seed));
  j.add("subtasks", static_cast<int64_t>(r.curriculum.size()));
  std::string chosen = "[";
  for (size_t n = 0; n < r.decisions.size(); ++n)
    chosen += (n ? "," : "") + std::to_string(r.decisions[n].agent);
  j.add_raw("chosen", chosen + "]");
  j.add("episodes", f.episodes);
  j.add("mean_return", f.episode_return.mean).add("mean_return_std", f.episode_return.std);
  j.add("episode_length", f.episode_length.mean).add("episode_length_std", f.episode_length.std);
  if (f.has_success) j.add("success_rate", f.success_rate);
  for (const auto& [name, m] : f.metrics) j.add(name, m.mean).add(name + "_std", m.std);
  j.add("resumed", r.resumed);
  j.add("wall_s", t.total).add("train_s", t.train).add("llm_s", t.llm).add("eval_s", t.eval);
  j.add("compile_s", t.compile).add("overhead_share", t.overhead_share());
  std::printf("%s\n", j.str().c_str());
}

void run(const RunFlags& f, CLI::App& cmd) {
  if (!cluster_root()) {
    // Under mpirun, ranks > 0 train the candidates rank 0 hands them (curriculum/scale_out.h).
    ThreadPool pool(std::max(0, f.threads));
    serve_training_jobs(pool);
    return;
  }
  LoopOptions o;
  if (!f.resume.empty()) {
    // Every flag but these takes its value from config.json on a resume; walking the command's
    // own options means a new flag cannot be forgotten here.
    for (const CLI::Option* option : cmd.get_options()) {
      const std::string flag = option->get_name();
      if (option->count() == 0 || flag == "--resume" || flag == "--threads" ||
          flag == "--ranks-per-candidate" || flag == "--llm-timeout" || flag == "--llm-tries" ||
          flag == "--json")
        continue;
      throw UsageError("--resume takes the configuration from " + f.resume + "/config.json; " +
                       flag +
                       " cannot be given with it (only --threads, --ranks-per-candidate, "
                       "--llm-timeout, --llm-tries and --json)");
    }
    o.dir = f.resume;
    o.resume = true;
  } else {
    if (f.config.env.empty()) throw UsageError("run: --env is required (or --resume DIR)");
    RunConfig config = f.config;
    // P ranks per candidate hold its shards: without --shards, P of them (P checked first, so
    // that a P that does not divide the ranks is named as such).
    if (f.ranks_per_candidate > 0) {
      if (config.shards == 0) config.shards = f.ranks_per_candidate;
      usage_checked([&] {
        return choose_ranks_per_candidate(f.ranks_per_candidate, cluster_world_size(), 1,
                                          config.shards);
      });
    }
    o.config = usage_checked([&] { return resolve_run_config(config); });
    const auto now = std::chrono::system_clock::now().time_since_epoch();
    o.dir =
        f.out.empty()
            ? "runs/" + default_run_name(
                            o.config, std::chrono::duration_cast<std::chrono::seconds>(now).count())
            : f.out;
  }
  o.threads = f.threads;
  o.ranks_per_candidate = f.ranks_per_candidate;
  o.llm_timeout_s = f.llm_timeout_s;
  o.llm_tries = f.llm_tries;
  if (const char* kill = std::getenv("CURRICULLM_TEST_KILL_AT")) o.kill_at = kill;
  auto console = std::make_shared<Console>(isatty(fileno(stderr)));
  o.log = [console](const std::string& line) { console->log(line); };
  if (console->tty()) o.status = [console](const std::string& text) { console->status(text); };
  // run_loop's contract: an invalid_argument is the configuration's (or --resume DIR's) fault;
  // the work's own failures come out as other exceptions.
  LoopResult r = usage_checked([&] { return run_loop(o); });
  end_training_jobs();
  print_summary(r, f.json);
}

}  // namespace

void add_run_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "run", "The CurricuLLM loop (or a baseline) into a resumable run directory");
  // A flag given twice takes its last value, so wrappers (scripts/demo) can pass defaults
  // before the user's arguments.
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  auto f = std::make_shared<RunFlags>();
  RunConfig& c = f->config;
  c.llm = "builtin";
  cmd->add_option("--env", c.env, "Env name (see `curricullm envs`)");
  add_choice<Method>(cmd, "--method", c.method, method_names(),
                     "curricullm (default), zeroshot, human, human-alive (humanoid), sac or her");
  add_choice<Protocol>(cmd, "--protocol", c.protocol, protocol_names(),
                       "full (default: this project's prompts and statistics) or paper (the "
                       "official code's prompt rules per env family; see README)");
  cmd->add_option("--llm", c.llm, "builtin (default, no network), openai or replay:PATH");
  cmd->add_option("--llm-timeout", f->llm_timeout_s,
                  "--llm openai: seconds one HTTP call may take before it is retried (default 300)")
      ->check(whole_number(1, 3600));
  cmd->add_option("--llm-tries", f->llm_tries,
                  "--llm openai: HTTP calls per request, the first included (default 6)")
      ->check(whole_number(1, 20));
  cmd->add_option("--model", c.model, "Model name sent to the OpenAI-compatible server");
  cmd->add_option("--temperature", c.temperature, "Sampling temperature")->check(real_number(0, 2));
  add_choice<Algo>(cmd, "--algo", c.algo, algo_names(),
                   "ppo or sac (default: sac for goal envs, else ppo)");
  cmd->add_option("--sac-preset", c.sac_preset,
                  "SAC runs: robotics (default; tuned for the goal envs) or sb3 (SB3's defaults, "
                  "as the paper)")
      ->check(CLI::IsMember({"robotics", "sb3"}));
  cmd->add_option("--ppo", c.ppo_options,
                  "PPO runs: a hyperparameter as name=value, repeatable (e.g. --ppo "
                  "reward_scale=0.02); names: the fields of learners/ppo.h's PpoConfig; kept in "
                  "config.json");
  cmd->add_option("--sac", c.sac_options,
                  "SAC runs: a hyperparameter as name=value, repeatable, applied after the preset "
                  "(e.g. --sac bf16=1); names: the fields of learners/sac.h's SacConfig; kept in "
                  "config.json");
  cmd->add_option_function<int>(
         "--samples", [&c](int k) { c.samples = k; },
         "K task codes (candidates) per subtask (default 3)")
      ->check(whole_number(1, 16));
  cmd->add_option("--num-envs", c.num_envs,
                  "Envs per candidate: K candidates train as K groups x N envs in one batch "
                  "(default 128 PPO, 16 SAC)")
      ->check(kEnvCount);
  cmd->add_option("--shards", c.shards,
                  "Data-parallel shards per candidate (PPO/SAC shards; results depend on it, not "
                  "on the ranks; default 1, under mpirun with fewer candidates than ranks the "
                  "ranks per candidate); kept in config.json")
      ->check(whole_number(1, 256));
  cmd->add_option("--ranks-per-candidate", f->ranks_per_candidate,
                  "Under mpirun: ranks that train one candidate data-parallel (default: 1 when "
                  "the candidates fill the ranks, else as many as divide the ranks and shards)")
      ->check(whole_number(1, 4096));
  cmd->add_option("--steps-per-subtask", c.steps_per_subtask,
                  "Env steps per candidate of a subtask (default 1M PPO, 500k SAC)")
      ->check(count_range(c.steps_per_subtask, 1));
  cmd->add_option("--final-steps", c.final_steps,
                  "Env steps per candidate of the last (target) subtask (default 2 x "
                  "--steps-per-subtask)")
      ->check(count_range(c.final_steps, 1));
  cmd->add_option("--eval-episodes", c.eval_episodes,
                  "Evaluation episodes per candidate (default 16)")
      ->check(count_range(c.eval_episodes, 1));
  cmd->add_option("--eval-horizon", c.eval_horizon,
                  "Evaluation episodes are cut after this many steps (default: the env's limit)")
      ->check(count_range(c.eval_horizon, 1));
  cmd->add_option("--final-episodes", c.final_episodes,
                  "Episodes of the final evaluation on the target task (default 64)")
      ->check(count_range(c.final_episodes, 1));
  cmd->add_option("--eval-every", c.eval_every,
                  "Lineage env steps between learning-curve points on the target task (default: "
                  "20 points over the run)")
      ->check(count_range(c.eval_every, 0));
  cmd->add_option("--curve-episodes", c.curve_episodes,
                  "Target-task episodes per learning-curve point and candidate (default 16; 0: no "
                  "curve)")
      ->check(count_range(c.curve_episodes, 0));
  cmd->add_option("--max-tasks", c.max_tasks, "At most this many curriculum subtasks (1-5)")
      ->check(whole_number(1, 5));
  cmd->add_option("--max-parse-tries", c.max_parse_tries, "Replies tried per ask (default 5)")
      ->check(count_range(c.max_parse_tries, 1));
  cmd->add_option("--max-repair-rounds", c.max_repair_rounds,
                  "Compile/probe repair rounds per candidate (default 3)")
      ->check(count_range(c.max_repair_rounds, 0));
  cmd->add_option("--seed", c.seed, "Seed (designer, envs, learners, evaluation)")
      ->check(seed_number());
  // An empty --out is an unset shell variable far more often than a wish for the default.
  cmd->add_option("--out", f->out,
                  "Run directory (default runs/<env>__<method>__<seed>__<UTC time>)")
      ->check(CLI::Validator(
          [](const std::string& s) { return s.empty() ? std::string("empty path") : ""; }, "DIR"));
  cmd->add_option("--resume", f->resume, "Continue the interrupted run in this directory");
  cmd->add_option("--threads", f->threads, "Threads (default: all cores)")
      ->check(count_range(f->threads, 0));
  cmd->add_flag("--json", f->json, "One JSON object on the last line");
  cmd->callback([f, cmd] {
    RunFlags flags = *f;
    if (flags.threads >= 0) flags.config.threads = flags.threads;
    run(flags, *cmd);
  });
}

}  // namespace curricullm
