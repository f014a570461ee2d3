// `curricullm experiment`: methods x seeds on one env, each run a resumable run directory, then
// the aggregate (results.json, results.csv, results.html). Flags in, curriculum/experiment.h
// does the work. Re-running the same command skips finished runs and resumes the others; more
// --seeds or --methods extend the experiment, --only runs some of its runs now.
#include <unistd.h>

#include <algorithm>
#include <climits>
#include <cstdio>
#include <memory>
#include <sstream>

#include "apps/commands.h"
#include "apps/flags.h"
#include "core/cluster.h"
#include "core/json_line.h"
#include "core/kernel_guard.h"
#include "core/thread_pool.h"
#include "curriculum/experiment.h"
#include "curriculum/loop.h"
#include "curriculum/scale_out.h"
#include "robots/registry.h"

namespace curricullm {

namespace {

struct ExperimentFlags {
  std::string env, methods, budget = "small", out;
  int seeds = 5, jobs = 1, threads = 0;
  std::string launcher;  // e.g. "mpirun -np 4 --bind-to none"
  std::string only;      // run names, comma-separated
  bool plan_only = false, json = false;
  RunConfig overrides = no_overrides();
};

std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string part;
  while (std::getline(in, part, ',')) out.push_back(part);
  if (!s.empty() && s.back() == ',') out.emplace_back();
  return out;
}

// --methods' text: a list of names without empty items or repeats ("" meant every method, and
// "sac,,her" or "sac,sac" passed for "sac,her" and "sac").
CLI::Validator method_list() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        if (text.empty()) return "empty list (leave --methods out for every method that applies)";
        std::vector<std::string> seen;
        for (const std::string& name : split_commas(text)) {
          if (name.empty()) return "an empty method name in '" + text + "'";
          if (std::find(seen.begin(), seen.end(), name) != seen.end())
            return "'" + name + "' is listed twice in '" + text + "'";
          seen.push_back(name);
        }
        return "";
      },
      "LIST");
}

std::string self_executable() {
  char buf[PATH_MAX];
  ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) throw std::runtime_error("experiment: cannot find the curricullm executable");
  return std::string(buf, static_cast<size_t>(n));
}

void run(const ExperimentFlags& f) {
  if (cluster_world_rank() != 0) {
    // Under mpirun, ranks > 0 train the candidates of each run rank 0 runs (scale_out.h).
    ThreadPool pool(f.threads);
    serve_training_jobs(pool);
    return;
  }
  ExperimentOptions o;
  o.in_process = cluster_world_size() > 1;
  o.plan.env = f.env;
  o.plan.methods = usage_checked([&] {
    if (f.methods.empty()) return applicable_methods(find_env_spec(f.env));
    std::vector<Method> methods;
    for (const std::string& name : split_commas(f.methods))
      methods.push_back(method_from_flag("--methods value", name));
    return methods;
  });
  for (int s = 1; s <= f.seeds; ++s) o.plan.seeds.push_back(static_cast<uint64_t>(s));
  o.plan.budget = f.budget;
  o.plan.overrides = f.overrides;
  o.dir = f.out;
  o.jobs = f.jobs;
  o.threads = f.threads;
  o.executable = self_executable();
  if (!f.only.empty()) o.only = split_commas(f.only);
  std::stringstream words(f.launcher);
  for (std::string w; words >> w;) o.launcher.push_back(w);
  o.log = [](const std::string& line) {
    std::fprintf(stderr, "[experiment] %s\n", line.c_str());
    std::fflush(stderr);
  };
  const std::vector<PlannedRun> runs = usage_checked([&] { return check_experiment(o); });
  if (f.plan_only) {
    for (const PlannedRun& r : runs)
      std::printf("%-28s lineage %lld env steps, all candidates %lld: %s\n", r.name.c_str(),
                  static_cast<long long>(r.lineage_steps), static_cast<long long>(r.all_steps),
                  run_status(f.out, r).c_str());
    end_training_jobs();
    return;
  }
  ExperimentResult r = run_experiment(o);
  end_training_jobs();
  std::printf("experiment %s: %d runs, %d already finished, %d completed now, %zu failed",
              f.out.c_str(), r.runs, r.skipped, r.completed, r.failed.size());
  if (!o.only.empty()) std::printf(", %d left for a later sitting (--only)", r.deferred);
  if (!r.elsewhere.empty()) std::printf(", %zu running elsewhere", r.elsewhere.size());
  std::printf("\n");
  for (const std::string& fail : r.failed) std::printf("  FAILED %s\n", fail.c_str());
  for (const std::string& name : r.elsewhere)
    std::printf("  %s is running in another curricullm process (its run.lock is held)\n",
                name.c_str());
  if (r.stop_signal != 0) {
    std::printf(
        "stopped by %s: %zu run(s) interrupted, %d not started; the same command resumes "
        "them\n",
        signal_name(r.stop_signal).c_str(), r.interrupted.size(), r.not_started);
    for (const std::string& name : r.interrupted) std::printf("  interrupted %s\n", name.c_str());
  }
  std::printf("wrote %s/results.json, results.csv and results.html\n", f.out.c_str());
  if (f.json) {
    JsonLine j;
    j.add("dir", f.out).add("runs", r.runs).add("skipped", r.skipped);
    j.add("completed", r.completed).add("failed", static_cast<int64_t>(r.failed.size()));
    j.add("deferred", r.deferred);
    j.add("elsewhere", static_cast<int64_t>(r.elsewhere.size()));
    j.add("interrupted", static_cast<int64_t>(r.interrupted.size()));
    if (r.stop_signal != 0) j.add("stopped_by", signal_name(r.stop_signal));
    std::printf("%s\n", j.str().c_str());
  }
  if (!r.failed.empty()) command_exit_code() = 1;
  if (r.stop_signal != 0) command_exit_code() = 128 + r.stop_signal;  // as if it had killed us
}

}  // namespace

void add_experiment_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "experiment", "Methods x seeds on one env (resumable), aggregated into results.json/html");
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  auto f = std::make_shared<ExperimentFlags>();
  RunConfig& c = f->overrides;
  cmd->add_option("--env", f->env, "Env name (see `curricullm envs`)")->required();
  cmd->add_option("--methods", f->methods,
                  "Comma-separated methods (default: every method that applies to the env)")
      ->check(method_list());
  // A plan lists every run; 1000 seeds per method is far beyond any use and keeps it small.
  cmd->add_option("--seeds", f->seeds, "Seeds 1..N per method (default 5)")
      ->check(whole_number(1, 1000));
  cmd->add_option("--budget", f->budget,
                  "small (this machine, default) or paper (METHOD.md; the default with "
                  "--protocol paper)")
      ->check(CLI::IsMember({"small", "paper"}));
  cmd->add_option("--jobs", f->jobs, "Runs at once (default 1); results do not depend on it")
      ->check(count_range(f->jobs, 1));
  cmd->add_option("--launcher", f->launcher,
                  "Command words before every run, e.g. \"mpirun -np 4 --bind-to none\": each run "
                  "spans those ranks (candidates across ranks; same results)");
  cmd->add_option("--only", f->only,
                  "Comma-separated run names (<method>__seed<s>) to run now; the experiment's "
                  "other runs wait for a later sitting")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            for (const std::string& name : split_commas(text))
              if (name.empty()) return "an empty run name in '" + text + "'";
            return "";
          },
          "LIST"));
  cmd->add_option("--threads", f->threads, "Threads per run (default: the cores / --jobs)")
      ->check(count_range(f->threads, 0));
  cmd->add_option("--out", f->out, "Experiment directory (created, or continued)")->required();
  cmd->add_flag("--plan", f->plan_only,
                "Print the planned runs, their env steps and where each stands; run nothing");
  cmd->add_flag("--json", f->json, "One JSON object on the last line");
  // Every budget flag of `run`, applied to every run of the experiment.
  add_choice<Protocol>(cmd, "--protocol", c.protocol, protocol_names(),
                       "full (default) or paper: see `curricullm run --help`");
  cmd->add_option("--llm", c.llm, "builtin (default), openai or replay:PATH");
  cmd->add_option("--model", c.model, "Model name for --llm openai");
  cmd->add_option("--temperature", c.temperature, "Sampling temperature")->check(real_number(0, 2));
  add_choice<Algo>(cmd, "--algo", c.algo, algo_names(), "ppo or sac (default: per env)");
  cmd->add_option("--sac-preset", c.sac_preset, "SAC runs: robotics (default) or sb3")
      ->check(CLI::IsMember({"robotics", "sb3"}));
  cmd->add_option("--ppo", c.ppo_options,
                  "PPO runs: a hyperparameter as name=value, repeatable (the SAC baselines "
                  "ignore it)");
  cmd->add_option("--sac", c.sac_options,
                  "SAC runs: a hyperparameter as name=value, repeatable, after the preset (PPO "
                  "runs ignore it)");
  cmd->add_option_function<int>(
         "--samples", [&c](int k) { c.samples = k; }, "K candidates per subtask (LLM methods)")
      ->check(whole_number(1, 16));
  cmd->add_option("--num-envs", c.num_envs, "Envs per candidate")->check(kEnvCount);
  cmd->add_option("--steps-per-subtask", c.steps_per_subtask,
                  "Env steps per candidate of a subtask")
      ->check(count_range(c.steps_per_subtask, 1));
  cmd->add_option("--final-steps", c.final_steps,
                  "Env steps of the target subtask (baselines: their only one; default: as "
                  "many as curricullm's whole lineage)")
      ->check(count_range(c.final_steps, 1));
  cmd->add_option("--eval-episodes", c.eval_episodes, "Evaluation episodes per candidate")
      ->check(count_range(c.eval_episodes, 1));
  cmd->add_option("--eval-horizon", c.eval_horizon, "Evaluation episodes are cut after this")
      ->check(count_range(c.eval_horizon, 1));
  cmd->add_option("--final-episodes", c.final_episodes, "Episodes of the final evaluation")
      ->check(count_range(c.final_episodes, 1));
  cmd->add_option("--eval-every", c.eval_every, "Lineage env steps between curve points")
      ->check(count_range(c.eval_every, 0));
  cmd->add_option("--curve-episodes", c.curve_episodes, "Episodes per curve point (default 16)")
      ->check(count_range(c.curve_episodes, 0));
  cmd->add_option("--max-tasks", c.max_tasks, "At most this many curriculum subtasks (1-5)")
      ->check(whole_number(1, 5));
  cmd->callback([f, cmd] {
    // --protocol paper implies the paper's budget unless one is given.
    if (f->overrides.protocol == Protocol::kPaper && cmd->count("--budget") == 0)
      f->budget = "paper";
    run(*f);
  });
}

}  // namespace curricullm
