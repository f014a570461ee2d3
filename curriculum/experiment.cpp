#include "curriculum/experiment.h"

#include "curriculum/budgets.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>

#include "core/clock.h"
#include "core/cluster.h"
#include "core/io.h"
#include "core/kernel_guard.h"
#include "core/thread_pool.h"
#include "curriculum/builtin_designer.h"
#include "curriculum/json_util.h"
#include "curriculum/loop.h"
#include "curriculum/report.h"
#include "curriculum/run_dir.h"
#include "kernels/reward_kernel.h"
#include "learners/group_trainer.h"
#include "robots/registry.h"

extern char** environ;

namespace curricullm {

namespace {

namespace fs = std::filesystem;

std::string fmt(double v, const char* format = "%.4g") {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

// Subtasks a curricullm run of `config` will have: the builtin designer's plan is known ahead;
// an LLM's curriculum is not (assume 4, the designer's and the paper's usual length).
int planned_subtasks(const EnvSpec& spec, const RunConfig& c) {
  if (c.method != Method::kCurricullm) return 1;
  const int max_tasks = c.max_tasks > 0 ? c.max_tasks : 5;
  if (c.llm == "builtin" || c.llm.empty())
    return static_cast<int>(builtin_curriculum_plan(spec, max_tasks).size());
  return std::min(4, max_tasks);
}

template <class T>
void override_if_set(T& field, const T& value) {
  if (value != T{}) field = value;
}

std::string run_name(Method method, uint64_t seed) {
  return method_name(method) + "__seed" + std::to_string(seed);
}

std::string plan_json(const ExperimentPlan& plan, const std::vector<PlannedRun>& runs) {
  rapidjson::StringBuffer b;
  rapidjson::PrettyWriter<rapidjson::StringBuffer> w(b);
  w.StartObject();
  json_key_string(w, "env", plan.env);
  json_key_string(w, "budget", plan.budget);
  w.Key("methods");
  w.StartArray();
  for (Method m : plan.methods) w.String(method_name(m).c_str());
  w.EndArray();
  w.Key("seeds");
  w.StartArray();
  for (uint64_t s : plan.seeds) w.Uint64(s);
  w.EndArray();
  w.Key("runs");
  w.StartArray();
  for (const PlannedRun& r : runs) {
    w.StartObject();
    json_key_string(w, "name", r.name);
    w.Key("lineage_steps");
    w.Int64(r.lineage_steps);
    w.Key("all_candidates_steps");
    w.Int64(r.all_steps);
    w.Key("config");
    rapidjson::Document c;
    json_parse(c, run_config_json(r.config), "run config");
    c.Accept(w);
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();
  return std::string(b.GetString(), b.GetSize()) + "\n";
}

// `curricullm run` flags that reproduce a resolved configuration.
std::vector<std::string> run_args(const RunConfig& c, const std::string& dir, int threads) {
  std::vector<std::string> a = {
      "run",   "--env", c.env, "--method", method_name(c.method), "--seed", std::to_string(c.seed),
      "--out", dir};
  auto add = [&](const char* flag, const std::string& v) {
    a.push_back(flag);
    a.push_back(v);
  };
  if (method_uses_llm(c.method)) {
    add("--llm", c.llm);
    add("--model", c.model);
    add("--temperature", fmt(c.temperature, "%.17g"));
    add("--samples", std::to_string(c.samples.value_or(0)));
  }
  if (c.algo) add("--algo", algo_name(*c.algo));
  if (!c.sac_preset.empty()) add("--sac-preset", c.sac_preset);
  for (const std::string& option : c.ppo_options) add("--ppo", option);
  for (const std::string& option : c.sac_options) add("--sac", option);
  add("--num-envs", std::to_string(c.num_envs));
  add("--steps-per-subtask", std::to_string(c.steps_per_subtask));
  add("--final-steps", std::to_string(c.final_steps));
  add("--eval-episodes", std::to_string(c.eval_episodes));
  add("--eval-horizon", std::to_string(c.eval_horizon));
  add("--final-episodes", std::to_string(c.final_episodes));
  add("--eval-every", std::to_string(c.eval_every));
  add("--curve-episodes", std::to_string(c.curve_episodes));
  add("--max-tasks", std::to_string(c.max_tasks));
  if (c.protocol != Protocol::kFull) add("--protocol", protocol_name(c.protocol));
  add("--max-parse-tries", std::to_string(c.max_parse_tries));
  add("--max-repair-rounds", std::to_string(c.max_repair_rounds));
  add("--threads", std::to_string(threads));
  return a;
}

// `launcher` words (looked up in PATH), then `exe` and `args`, with signal mask `mask`.
pid_t spawn(const std::vector<std::string>& launcher, const std::string& exe,
            const std::vector<std::string>& args, const std::string& log_path,
            const sigset_t& mask) {
  std::vector<std::string> copies = launcher;
  copies.push_back(exe);
  copies.insert(copies.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& s : copies) argv.push_back(s.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log_path.c_str(),
                                   O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
  posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETSIGMASK);
  posix_spawnattr_setsigmask(&attributes, &mask);
  pid_t pid = 0;
  int rc = launcher.empty()
               ? posix_spawn(&pid, exe.c_str(), &actions, &attributes, argv.data(), environ)
               : posix_spawnp(&pid, copies[0].c_str(), &actions, &attributes, argv.data(), environ);
  posix_spawnattr_destroy(&attributes);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw std::runtime_error("cannot start " + copies[0] + ": " + std::strerror(rc));
  return pid;
}

// The runs an experiment has started, for its stop handler: a SIGINT, SIGTERM or SIGHUP sent to
// `experiment` alone (`kill PID`, a job scheduler's stop, a closed terminal) must reach its runs,
// or they train on unseen, holding their run.lock against the next sitting. (Ctrl-C signals the
// whole process group already; a second SIGINT to a run changes nothing.) The slots are
// allocated before the handler is installed and never resized, so the handler only reads them.
std::atomic<pid_t>* g_started_runs = nullptr;
std::atomic<int> g_started_slots{0};
volatile std::sig_atomic_t g_stop_signal = 0;
constexpr int kStopSignals[] = {SIGINT, SIGTERM, SIGHUP};

void forward_stop(int signal) {
  g_stop_signal = signal;
  const int slots = g_started_slots.load();
  for (int i = 0; i < slots; ++i)
    if (const pid_t pid = g_started_runs[i].load(); pid > 0) ::kill(pid, signal);
}

// Blocks `signals` in this thread for its scope and restores the thread's mask after it, also
// when what runs inside throws.
struct ScopedSignalBlock {
  explicit ScopedSignalBlock(const sigset_t& signals) {
    pthread_sigmask(SIG_BLOCK, &signals, &usual);
  }
  ~ScopedSignalBlock() { pthread_sigmask(SIG_SETMASK, &usual, nullptr); }
  ScopedSignalBlock(const ScopedSignalBlock&) = delete;
  ScopedSignalBlock& operator=(const ScopedSignalBlock&) = delete;
  sigset_t usual;  // the mask before the block: what a spawned run starts with
};

// While alive: the stop signals are forwarded to the runs added (at most `slots` at once).
class StopForwarding {
 public:
  explicit StopForwarding(int slots) : pids_(new std::atomic<pid_t>[static_cast<size_t>(slots)]) {
    for (int i = 0; i < slots; ++i) pids_[i] = 0;
    g_stop_signal = 0;
    g_started_runs = pids_.get();
    g_started_slots = slots;
    struct sigaction action = {};
    action.sa_handler = forward_stop;
    sigemptyset(&action.sa_mask);
    action.sa_flags = 0;  // no SA_RESTART: waitpid returns EINTR
    for (size_t i = 0; i < std::size(kStopSignals); ++i)
      sigaction(kStopSignals[i], &action, &previous_[i]);
    sigemptyset(&stop_set_);
    for (int signal : kStopSignals) sigaddset(&stop_set_, signal);
  }
  ~StopForwarding() {
    for (size_t i = 0; i < std::size(kStopSignals); ++i)
      sigaction(kStopSignals[i], &previous_[i], nullptr);
    g_started_slots = 0;
    g_started_runs = nullptr;
  }
  StopForwarding(const StopForwarding&) = delete;
  StopForwarding& operator=(const StopForwarding&) = delete;

  // Starts a run with the stop signals blocked until its pid is in a slot (a stop between the
  // spawn and the store would miss it); the run itself starts with this thread's usual mask.
  // Returns 0, starting nothing, once a stop has come.
  pid_t start(const std::vector<std::string>& launcher, const std::string& exe,
              const std::vector<std::string>& args, const std::string& log_path) {
    ScopedSignalBlock blocked(stop_set_);
    if (g_stop_signal != 0) return 0;
    const pid_t pid = spawn(launcher, exe, args, log_path, blocked.usual);
    for (int i = 0; i < g_started_slots; ++i)
      if (g_started_runs[i] == 0) {
        g_started_runs[i] = pid;
        break;
      }
    return pid;
  }
  void finished(pid_t pid) {
    for (int i = 0; i < g_started_slots; ++i)
      if (g_started_runs[i] == pid) g_started_runs[i] = 0;
  }
  int stop_signal() const { return g_stop_signal; }

 private:
  std::unique_ptr<std::atomic<pid_t>[]> pids_;
  struct sigaction previous_[std::size(kStopSignals)];
  sigset_t stop_set_;
};

// One run as a call of run_loop in this process (under mpirun its candidates train across the
// job's ranks, curriculum/scale_out.h); its log lines go to `log_path` as a child's would.
void run_in_process(const PlannedRun& r, const std::string& dir, bool resume, int threads,
                    const std::string& log_path) {
  LoopOptions lo;
  lo.dir = dir;
  lo.resume = resume;
  lo.threads = threads;
  if (!resume) {
    lo.config = r.config;
    lo.config.threads = threads;
  }
  auto file = std::make_shared<std::ofstream>(log_path, std::ios::app);
  lo.log = [file](const std::string& line) { *file << "[run] " << line << "\n" << std::flush; };
  try {
    const LoopResult result = run_loop(lo);
    *file << "wrote " << result.dir << "/metrics.json and " << result.dir << "/report.html\n";
  } catch (const std::exception& e) {
    *file << "curricullm: error: " << e.what() << "\n";
    throw;
  }
}

std::string exit_text(int status) {
  if (WIFEXITED(status)) return "exit code " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return "killed by signal " + std::to_string(WTERMSIG(status));
  return "status " + std::to_string(status);
}

// Env steps per second of training `groups` candidates of `config`'s learner at `threads`
// threads, from a short warm-up with the env's built-in reward. SAC is timed only once each
// learner is past learning_starts and, with HER, its first finished episode (up to 20000 env
// steps): before it no update runs, and updates are most of a SAC learner's time (timing from the
// start read AntMaze at twice its real rate).
double measure_training_rate(const EnvSpec& spec, const RunConfig& config, int groups,
                             int threads) {
  ThreadPool pool(threads);
  const int n = config.num_envs;
  BatchEnv batch(make_env(spec.name, groups * n), pool,
                 BatchConfig{1, balanced_block_size(groups * n, pool.threads())});
  RewardKernel reward = builtin_reward_kernel(spec.human_reward);
  std::vector<EnvGroup> g(groups, EnvGroup{n, reward.fn(), {}});
  batch.set_groups(g);
  const LearnerSpec l = run_learner_spec(config);
  GroupTrainer trainer(batch, make_group_learners(batch, l, 1));
  const int64_t warm = l.algo == Algo::kPpo ? int64_t{n} * l.ppo.steps_per_env : 300;
  // HER's updates also wait for a finished episode: one whole episode per env first (AntMaze's
  // 700 steps: before, the warm-up timed physics alone and read 7767 env steps/s where the run
  // trains at about 1650). Capped: a `--sac learning_starts` far past it would otherwise make
  // the warm-up a training.
  int64_t update_free = l.sac.learning_starts;
  if (l.sac.her) update_free = std::max<int64_t>(update_free, int64_t{spec.max_episode_steps} * n);
  update_free = std::min<int64_t>(update_free, 20000);
  trainer.train(l.algo == Algo::kPpo ? warm : update_free + warm);
  SteadyClock::time_point t0 = SteadyClock::now();
  int64_t steps = 0;
  while (seconds_since(t0) < 1.5) {
    trainer.train(warm);
    steps += warm;
  }
  return groups * static_cast<double>(steps) / seconds_since(t0);
}

// What a run directory holds on disk, read without opening the run (RunDir::open removes stale
// temporary files, which a live run may be writing): its progress and, for the subtask it is
// training, each candidate's newest resume point (0: none).
struct RunOnDisk {
  bool started = false;  // progress.json exists
  RunProgress progress;
  int current = 0;                     // progress.next_subtask()
  std::vector<int64_t> newest_resume;  // [candidate of the current subtask]
};

RunOnDisk read_run_on_disk(const std::string& dir) {
  RunOnDisk run;
  if (!file_exists(dir + "/progress.json")) return run;
  run.started = true;
  run.progress = parse_run_progress(read_file(dir + "/progress.json"), dir + "/progress.json");
  run.current = run.progress.next_subtask();
  const int subtasks = static_cast<int>(run.progress.subtasks.size());
  if (!run.progress.curriculum_done || run.current > subtasks) return run;
  const size_t candidates = run.progress.subtasks[run.current - 1].candidates.size();
  for (size_t k = 0; k < candidates; ++k) {
    const std::vector<int64_t> steps =
        resume_steps(run_candidate_dir(dir, run.current, static_cast<int>(k) + 1));
    run.newest_resume.push_back(steps.empty() ? 0 : *std::max_element(steps.begin(), steps.end()));
  }
  return run;
}

void estimate(const ExperimentOptions& o, const std::vector<PlannedRun>& runs,
              const std::set<std::string>& not_now, int threads) {
  if (!o.log) return;
  const EnvSpec& spec = find_env_spec(o.plan.env);
  int64_t lineage = 0, all = 0, left = 0;
  std::map<std::string, double> rates;  // algo/groups -> steps/s
  std::vector<double> seconds;          // per run to do, in the order they start
  for (const PlannedRun& r : runs) {
    lineage += r.lineage_steps, all += r.all_steps;
    if (not_now.count(r.name)) continue;  // finished, or left for a later sitting
    const int64_t run_left = steps_left(o.dir, r);
    left += run_left;
    const int groups = method_uses_llm(r.config.method) ? r.config.samples.value_or(1) : 1;
    const bool her = run_learner_spec(r.config).sac.her;  // its updates start later
    const std::string key = algo_name(r.config.algo.value_or(Algo::kPpo)) + (her ? "+her" : "") +
                            " x" + std::to_string(groups) + " groups of " +
                            std::to_string(r.config.num_envs);
    if (!o.estimate) continue;
    if (!rates.count(key)) rates[key] = measure_training_rate(spec, r.config, groups, threads);
    seconds.push_back(static_cast<double>(run_left) / rates[key]);
  }
  const size_t todo = runs.size() - not_now.size();
  o.log("plan: " + std::to_string(runs.size()) + " runs (" + std::to_string(todo) + " to do), " +
        fmt(all / 1e6, "%.3g") + "M env steps over all candidates (" + fmt(lineage / 1e6, "%.3g") +
        "M on the chosen lineages), " + fmt(left / 1e6, "%.3g") +
        "M of them to train now (what is left of the runs to do)");
  if (!o.estimate || todo == 0) return;
  std::string measured;
  for (const auto& [key, rate] : rates)
    measured += (measured.empty() ? "" : "; ") + key + ": " + fmt(rate, "%.0f") + " steps/s";
  o.log("warm-up at " + std::to_string(threads) + " thread(s) per run: " + measured);
  o.log("estimated wall time: " + duration_text(scheduled_wall_seconds(seconds, o.jobs)) +
        " with " + std::to_string(o.jobs) +
        " job(s) (training only; evaluation rollouts and curve points add to it)");
}

}  // namespace

RunConfig no_overrides() {
  RunConfig c;
  c.max_tasks = 0;
  return c;
}

RunConfig budget_config(const std::string& env, Method method, const std::string& budget,
                        const RunConfig& overrides) {
  const EnvSpec& spec = find_env_spec(env);
  RunConfig c;
  c.env = env;
  c.method = method;
  c.llm = overrides.llm.empty() ? "builtin" : overrides.llm;
  c.protocol = overrides.protocol;
  c.algo = overrides.algo;
  const bool ppo = c.algo.value_or(default_algo(spec, method)) == Algo::kPpo;
  const Budget b = budget_of(spec, budget, ppo);
  c.num_envs = b.num_envs;
  c.steps_per_subtask = b.steps_per_subtask;
  c.final_steps = b.final_steps;
  if (method_uses_llm(method)) c.samples = b.samples;
  override_if_set(c.model, overrides.model);
  override_if_set(c.sac_preset, overrides.sac_preset);
  // The SAC baselines of a PPO experiment ignore --ppo, and its PPO runs ignore --sac.
  if (ppo) c.ppo_options = overrides.ppo_options;
  if (!ppo) c.sac_options = overrides.sac_options;
  c.temperature = overrides.temperature;
  if (method_uses_llm(method) && overrides.samples) c.samples = overrides.samples;
  override_if_set(c.num_envs, overrides.num_envs);
  override_if_set(c.steps_per_subtask, overrides.steps_per_subtask);
  override_if_set(c.max_tasks, overrides.max_tasks);
  if (method != Method::kCurricullm && overrides.final_steps == 0) {
    // Baselines train the target task for as many env steps as curricullm's whole lineage.
    const int tasks = planned_subtasks(spec, [&] {
      RunConfig cc = c;
      cc.method = Method::kCurricullm;
      return cc;
    }());
    c.final_steps =
        b.baseline_steps > 0 ? b.baseline_steps : (tasks - 1) * c.steps_per_subtask + b.final_steps;
  }
  override_if_set(c.final_steps, overrides.final_steps);
  override_if_set(c.eval_episodes, overrides.eval_episodes);
  override_if_set(c.eval_horizon, overrides.eval_horizon);
  override_if_set(c.final_episodes, overrides.final_episodes);
  override_if_set(c.eval_every, overrides.eval_every);
  c.curve_episodes = overrides.curve_episodes;
  c.max_parse_tries = overrides.max_parse_tries;
  c.max_repair_rounds = overrides.max_repair_rounds;
  return c;
}

std::vector<PlannedRun> plan_runs(const ExperimentPlan& plan) {
  if (plan.methods.empty()) throw std::invalid_argument("--methods: no method given");
  if (plan.seeds.empty()) throw std::invalid_argument("--seeds must be >= 1");
  std::set<Method> seen;
  for (Method m : plan.methods)
    if (!seen.insert(m).second)
      throw std::invalid_argument("--methods: '" + method_name(m) + "' given twice");
  const EnvSpec& spec = find_env_spec(plan.env);
  std::vector<PlannedRun> runs;
  for (uint64_t seed : plan.seeds)
    for (Method method : plan.methods) {
      RunConfig c = budget_config(plan.env, method, plan.budget, plan.overrides);
      c.seed = seed;
      PlannedRun r;
      r.name = run_name(method, seed);
      r.config = resolve_run_config(c);
      r.config.threads = 0;  // chosen per sitting; results do not depend on it
      const int tasks = planned_subtasks(spec, r.config);
      const int64_t sub = subtask_steps_per_candidate(r.config, false);
      const int64_t fin = subtask_steps_per_candidate(r.config, true);
      r.lineage_steps = (tasks - 1) * sub + fin;
      r.all_steps = r.lineage_steps * (method_uses_llm(method) ? *r.config.samples : 1);
      runs.push_back(r);
    }
  return runs;
}

namespace {

// Whether `name` starts a program as posix_spawnp would find it (a path, or a PATH entry).
bool executable_in_path(const std::string& name) {
  if (name.find('/') != std::string::npos) return ::access(name.c_str(), X_OK) == 0;
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "/usr/bin:/bin";
  for (size_t from = 0; from <= dirs.size();) {
    size_t to = dirs.find(':', from);
    if (to == std::string::npos) to = dirs.size();
    const std::string dir = to > from ? dirs.substr(from, to - from) : ".";
    const std::string candidate = dir + "/" + name;
    if (::access(candidate.c_str(), X_OK) == 0 && !std::filesystem::is_directory(candidate))
      return true;
    from = to + 1;
  }
  return false;
}

// Whether the stored plan `stored` is part of the new one: the same env and budget, and each of
// its runs in the new plan under the same name with the same configuration and env steps. More
// seeds or methods then extend the experiment, its finished runs kept (a run's results depend on
// its seed and configuration only).
bool plan_extends(const rapidjson::Document& stored, const std::string& plan_text) {
  rapidjson::Document next;
  json_parse(next, plan_text, "experiment plan");
  if (!stored.IsObject() || !stored.HasMember("env") || stored["env"] != next["env"] ||
      !stored.HasMember("budget") || stored["budget"] != next["budget"] ||
      !stored.HasMember("runs") || !stored["runs"].IsArray())
    return false;
  for (const rapidjson::Value& old_run : stored["runs"].GetArray()) {
    bool found = false;
    for (const rapidjson::Value& new_run : next["runs"].GetArray())
      if (old_run == new_run) found = true;
    if (!found) return false;
  }
  return true;
}

void check_only(const std::vector<std::string>& only, const std::vector<PlannedRun>& runs) {
  std::set<std::string> seen;
  for (const std::string& name : only) {
    if (!seen.insert(name).second)
      throw std::invalid_argument("--only: '" + name + "' is listed twice");
    bool planned = false;
    for (const PlannedRun& r : runs) planned = planned || r.name == name;
    if (planned) continue;
    std::string names;
    for (const PlannedRun& r : runs) names += (names.empty() ? "" : ", ") + r.name;
    throw std::invalid_argument("--only: '" + name +
                                "' is not a run of this experiment (its runs: " + names + ")");
  }
}

// The plan of `o` checked against the stored one: its runs, its experiment.json text, and
// whether that text is new to the directory (an experiment begun or extended).
struct CheckedPlan {
  std::vector<PlannedRun> runs;
  std::string text;
  bool changes_stored = true;
};

CheckedPlan checked_plan(const ExperimentOptions& o) {
  if (o.dir.empty()) throw std::invalid_argument("experiment: --out DIR is required");
  if (o.jobs < 1) throw std::invalid_argument("--jobs must be >= 1");
  if (o.executable.empty()) throw std::invalid_argument("experiment: no curricullm executable");
  if (o.in_process && (o.jobs != 1 || !o.launcher.empty()))
    throw std::invalid_argument(
        "experiment under mpirun runs one run at a time across the job's ranks: --jobs and "
        "--launcher do not apply");
  // Before any run starts (a launcher that does not start failed the first run, exit 1).
  if (!o.launcher.empty() && !executable_in_path(o.launcher[0]))
    throw std::invalid_argument("--launcher: '" + o.launcher[0] +
                                "' is not an executable file or a program in PATH");
  CheckedPlan checked{plan_runs(o.plan), "", true};
  check_only(o.only, checked.runs);
  checked.text = plan_json(o.plan, checked.runs);
  const std::string plan_path = o.dir + "/experiment.json";
  namespace fs = std::filesystem;
  if (file_exists(plan_path)) {
    const std::string text = read_file(plan_path);
    rapidjson::Document d;
    if (const std::string error = json_try_parse(d, text); !error.empty())
      throw std::invalid_argument(plan_path + ": not valid JSON (" + error +
                                  "): the experiment's plan is damaged");
    checked.changes_stored = text != checked.text;
    if (checked.changes_stored && !plan_extends(d, checked.text))
      throw std::invalid_argument(
          o.dir + " holds an experiment planned differently (" + plan_path +
          "); give the same flags to continue it (more --seeds or --methods extend it), or "
          "another --out for a new one");
  } else if (fs::exists(o.dir)) {
    // Its results.* and runs/ would go into someone else's directory.
    if (!fs::is_directory(o.dir))
      throw std::invalid_argument("--out " + o.dir + ": is a file, not a directory");
    if (!fs::is_empty(o.dir))
      throw std::invalid_argument("--out " + o.dir +
                                  " is not empty and holds no experiment (no experiment.json); "
                                  "give a new or empty directory");
  }
  return checked;
}

}  // namespace

std::vector<PlannedRun> check_experiment(const ExperimentOptions& o) {
  return checked_plan(o).runs;
}

double scheduled_wall_seconds(const std::vector<double>& seconds, int jobs) {
  // What run_experiment does: each run starts, in order, when one of the J slots is free.
  std::vector<double> free_at(static_cast<size_t>(std::max(1, jobs)), 0.0);
  for (double run : seconds) {
    auto slot = std::min_element(free_at.begin(), free_at.end());
    *slot += run;
  }
  return *std::max_element(free_at.begin(), free_at.end());
}

int64_t steps_left(const std::string& experiment_dir, const PlannedRun& r) {
  const RunOnDisk run = read_run_on_disk(experiment_dir + "/runs/" + r.name);
  const RunProgress& p = run.progress;
  if (!run.started) return r.all_steps;
  if (p.final_done) return 0;
  if (!p.curriculum_done) return r.all_steps;
  const int subtasks = static_cast<int>(p.subtasks.size());
  int64_t left = 0;
  for (int s = run.current; s <= subtasks; ++s) {
    const int64_t per_candidate = subtask_steps_per_candidate(r.config, s == subtasks);
    const std::vector<CandidateProgress>& candidates = p.subtasks[s - 1].candidates;
    for (size_t k = 0; k < candidates.size(); ++k) {
      const CandidateState state = candidates[k].state;
      if (state == CandidateState::kFailed || state == CandidateState::kTrained ||
          state == CandidateState::kEvaluated)
        continue;
      const int64_t done = s == run.current ? run.newest_resume[k] : 0;
      left += std::max<int64_t>(0, per_candidate - done);
    }
  }
  return left;
}

std::string run_status(const std::string& experiment_dir, const PlannedRun& r) {
  const std::string dir = experiment_dir + "/runs/" + r.name;
  const RunOnDisk run = read_run_on_disk(dir);
  const RunProgress& p = run.progress;
  if (!run.started) return "not started";
  if (p.final_done) return "finished";
  const int subtasks = static_cast<int>(p.subtasks.size()), s = run.current;
  std::string text = !p.curriculum_done ? "designing its curriculum"
                     : s > subtasks
                         ? "evaluating its final policy"
                         : "subtask " + std::to_string(s) + " of " + std::to_string(subtasks);
  if (p.curriculum_done && s <= subtasks) {
    // The newest resume point every candidate still training holds (they write the same steps).
    int64_t common = -1;
    const std::vector<CandidateProgress>& candidates = p.subtasks[s - 1].candidates;
    for (size_t k = 0; k < candidates.size(); ++k) {
      if (candidates[k].state == CandidateState::kFailed) continue;
      common = common < 0 ? run.newest_resume[k] : std::min(common, run.newest_resume[k]);
    }
    const int64_t per_candidate = subtask_steps_per_candidate(r.config, s == subtasks);
    if (common > 0)
      text += ", resume point at " + std::to_string(common) + " of " +
              std::to_string(per_candidate) + " env steps per candidate";
  }
  return text + (RunLock::held_by_another_process(dir) ? " (running)" : " (interrupted)");
}

std::string held_elsewhere(const std::string& run) {
  return run + " is running in another curricullm process (its run.lock is held): left to it";
}

// The runs of `todo` (run, resume) as child processes, at most o.jobs at once. After a stop
// signal (StopForwarding) no run starts; the running ones get the signal and are counted as
// interrupted, not failed: they resume from their last resume point.
void run_children(const ExperimentOptions& o,
                  const std::vector<std::pair<const PlannedRun*, bool>>& todo, int threads,
                  ExperimentResult& result) {
  auto log = [&](const std::string& line) {
    if (o.log) o.log(line);
  };
  StopForwarding stop(o.jobs);
  std::map<pid_t, std::pair<const PlannedRun*, SteadyClock::time_point>> running;
  size_t next = 0;
  while ((next < todo.size() && stop.stop_signal() == 0) || !running.empty()) {
    while (next < todo.size() && static_cast<int>(running.size()) < o.jobs) {
      const auto [r, resume] = todo[next];
      const std::string dir = o.dir + "/runs/" + r->name;
      std::vector<std::string> args =
          resume ? std::vector<std::string>{"run", "--resume", dir, "--threads",
                                            std::to_string(threads)}
                 : run_args(r->config, dir, threads);
      const pid_t pid = stop.start(o.launcher, o.executable, args, dir + ".log");
      if (pid == 0) break;  // stopped
      ++next;
      running[pid] = {r, SteadyClock::now()};
      log((resume ? "resuming " : "started ") + r->name + " (" + std::to_string(threads) +
          " thread(s); log " + dir + ".log)");
    }
    if (running.empty()) break;
    // The child that ended stays a zombie (its pid not reusable) until its slot is cleared:
    // a stop forwarded meanwhile cannot reach an unrelated process that got the pid.
    siginfo_t ended = {};
    if (::waitid(P_ALL, 0, &ended, WEXITED | WNOWAIT) != 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(std::string("experiment: waitid: ") + std::strerror(errno));
    }
    const pid_t pid = ended.si_pid;
    stop.finished(pid);
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    auto it = running.find(pid);
    if (it == running.end()) continue;
    const PlannedRun* r = it->second.first;
    const double wall = seconds_since(it->second.second);
    running.erase(it);
    const std::string dir = o.dir + "/runs/" + r->name;
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
      ++result.completed;
      log("finished " + r->name + " in " + duration_text(wall));
    } else if (stop.stop_signal() != 0) {
      result.interrupted.push_back(r->name);
      log("stopped " + r->name + " (" + exit_text(status) + ") after " + duration_text(wall));
    } else if (RunLock::held_by_another_process(dir)) {  // took the lock after the listing
      result.elsewhere.push_back(r->name);
      log(held_elsewhere(r->name));
    } else {
      result.failed.push_back(r->name + ": " + exit_text(status) + " (see " + dir + ".log)");
      log("FAILED " + result.failed.back());
    }
  }
  result.stop_signal = stop.stop_signal();
  result.not_started = static_cast<int>(todo.size() - next);
}

ExperimentResult run_experiment(const ExperimentOptions& o) {
  const CheckedPlan plan = checked_plan(o);
  const std::vector<PlannedRun>& runs = plan.runs;
  const std::string plan_path = o.dir + "/experiment.json";
  if (!file_exists(plan_path)) {
    make_directories(o.dir + "/runs");
    write_file_atomic(plan_path, plan.text);
  } else if (plan.changes_stored) {
    write_file_atomic(plan_path, plan.text);  // checked_plan found it a part of this plan
    if (o.log) o.log("extended the experiment's plan to " + std::to_string(runs.size()) + " runs");
  }
  const int threads =
      o.threads > 0 ? o.threads : std::max(1, ThreadPool::hardware_threads() / o.jobs);
  ExperimentResult result;
  result.runs = static_cast<int>(runs.size());
  std::vector<std::pair<const PlannedRun*, bool>> todo;  // run, resume
  std::set<std::string> not_now;  // finished or deferred: what the estimate leaves out
  auto deferred = [&](const PlannedRun& r) {
    if (o.only.empty() || std::count(o.only.begin(), o.only.end(), r.name)) return false;
    ++result.deferred;
    not_now.insert(r.name);
    return true;
  };
  for (const PlannedRun& r : runs) {
    const std::string dir = o.dir + "/runs/" + r.name;
    if (file_exists(dir + "/progress.json")) {
      RunProgress p = parse_run_progress(read_file(dir + "/progress.json"), dir + "/progress.json");
      if (p.final_done) {
        not_now.insert(r.name);
        ++result.skipped;
        continue;
      }
      if (deferred(r)) continue;
      if (RunLock::held_by_another_process(dir)) {  // e.g. a second sitting's --only
        not_now.insert(r.name);
        result.elsewhere.push_back(r.name);
        if (o.log) o.log(held_elsewhere(r.name));
        continue;
      }
      todo.push_back({&r, true});
    } else if (!deferred(r)) {
      std::error_code ec;
      fs::remove_all(dir, ec);  // created but never configured: nothing of value
      todo.push_back({&r, false});
    }
  }
  estimate(o, runs, not_now, threads);
  auto log = [&](const std::string& line) {
    if (o.log) o.log(line);
  };
  if (o.in_process) {
    for (const auto& [r, resume] : todo) {
      const std::string log_path = o.dir + "/runs/" + r->name + ".log";
      log((resume ? "resuming " : "started ") + r->name + " across " +
          std::to_string(cluster_world_size()) + " ranks (" + std::to_string(threads) +
          " thread(s) each; log " + log_path + ")");
      const SteadyClock::time_point t0 = SteadyClock::now();
      try {
        run_in_process(*r, o.dir + "/runs/" + r->name, resume, threads, log_path);
        ++result.completed;
        log("finished " + r->name + " in " + duration_text(seconds_since(t0)));
      } catch (const std::exception& e) {
        result.failed.push_back(r->name + ": " + e.what() + " (see " + log_path + ")");
        log("FAILED " + result.failed.back());
      }
    }
  }
  if (!o.in_process) run_children(o, todo, threads, result);
  write_experiment_results(o.dir);
  result.results_json = o.dir + "/results.json";
  return result;
}

// ---------------------------------------------------------------------------------------------
// Aggregation
// ---------------------------------------------------------------------------------------------

MeanStdN mean_std_over_runs(const std::vector<double>& values) {
  const MeanStd m = mean_and_std(values);
  return {static_cast<int>(values.size()), m.mean, m.std};
}

std::vector<BandPoint> aggregate_curves(const std::vector<RunCurve>& runs) {
  std::set<double> grid;
  for (const RunCurve& r : runs) grid.insert(r.x.begin(), r.x.end());
  std::vector<BandPoint> out;
  for (double x : grid) {
    std::vector<double> values;
    for (const RunCurve& r : runs) {
      if (r.x.empty() || x < r.x.front() || x > r.x.back()) continue;
      size_t i = std::upper_bound(r.x.begin(), r.x.end(), x) - r.x.begin();
      values.push_back(r.y[i - 1]);
    }
    if (values.empty()) continue;
    MeanStdN m = mean_std_over_runs(values);
    out.push_back({x, m.runs, m.mean, m.std});
  }
  return out;
}

namespace {

struct RunData {
  std::string name;
  std::string link;  // its report.html, relative to the results' directory
  uint64_t seed = 0;
  std::map<std::string, double> final;  // quantity -> this run's mean
  std::map<std::string, RunCurve> curves;
  int64_t lineage = 0, all = 0;
  double wall = -1;
};

struct MethodData {
  std::string method;  // as shown: "<method>" or "<method> [label]"
  std::vector<RunData> runs;
  std::vector<std::string> missing;
  // The first planned run's configuration less seed and created: (key, compact JSON value).
  std::vector<std::pair<std::string, std::string>> configuration;
  std::string experiment;  // the experiment directory it is from

  // Quantity q of every run that has it (final metrics / curves).
  std::vector<double> final_values(const std::string& q) const {
    std::vector<double> v;
    for (const RunData& r : runs)
      if (r.final.count(q)) v.push_back(r.final.at(q));
    return v;
  }
  std::vector<RunCurve> curves_of(const std::string& q) const {
    std::vector<RunCurve> c;
    for (const RunData& r : runs)
      if (r.curves.count(q)) c.push_back(r.curves.at(q));
    return c;
  }
};

RunData read_run(const std::string& dir, const std::string& name, uint64_t seed) {
  RunData r;
  r.name = name;
  r.seed = seed;
  rapidjson::Document m;
  json_parse(m, read_file(dir + "/metrics.json"), dir + "/metrics.json");
  r.lineage = json_get_int(m, "env_steps_chosen_lineage", dir, 0);
  r.all = json_get_int(m, "env_steps_all_candidates", dir, 0);
  const rapidjson::Value& f = json_require(m, "final", dir + "/metrics.json");
  auto mean_of = [&](const char* key, const std::string& q) {
    auto it = f.FindMember(key);
    if (it != f.MemberEnd() && it->value.IsArray() && it->value.Size() == 2)
      r.final[q] = it->value[0].GetDouble();
  };
  mean_of("mean_return", "mean_return");
  mean_of("episode_length", "episode_length");
  if (auto it = f.FindMember("success_rate"); it != f.MemberEnd() && it->value.IsNumber())
    r.final["success_rate"] = it->value.GetDouble();
  if (auto it = f.FindMember("metrics"); it != f.MemberEnd() && it->value.IsObject())
    for (const auto& q : it->value.GetObject())
      if (q.value.IsArray() && q.value.Size() == 2)
        r.final[q.name.GetString()] = q.value[0].GetDouble();
  if (file_exists(dir + "/curve.csv")) {
    CsvTable t = parse_csv(read_file(dir + "/curve.csv"), dir + "/curve.csv");
    const int x = t.column("lineage_step");
    for (size_t c = 0; c < t.header.size() && x >= 0; ++c) {
      const std::string& h = t.header[c];
      if (h == "lineage_step" || h == "subtask" || h == "candidate") continue;
      RunCurve& curve = r.curves[h];
      for (const auto& row : t.rows) {
        if (!curve.x.empty() && row[x] <= curve.x.back()) continue;  // keep x ascending
        curve.x.push_back(row[x]);
        curve.y.push_back(row[c]);
      }
    }
  }
  if (file_exists(dir + "/timing.json")) {
    rapidjson::Document t;
    json_parse(t, read_file(dir + "/timing.json"), dir + "/timing.json");
    r.wall = json_get_double(t, "total_s", dir + "/timing.json", -1);
  }
  return r;
}

// The quantities in a fixed order: success_rate, then the env's metrics, return, length.
std::vector<std::string> quantity_order(const EnvSpec& spec) {
  std::vector<std::string> q;
  if (spec.goal.dim > 0) q.push_back("success_rate");
  for (const std::string& m : spec.metric_names) q.push_back(m);
  q.push_back("mean_return");
  q.push_back("episode_length");
  return q;
}

// "runs", "mean", "std" inside the object being written (final metrics and curve points).
template <class W>
void write_runs_mean_std(W& w, int runs, double mean, double std) {
  w.Key("runs");
  w.Int(runs);
  w.Key("mean");
  w.Double(mean);
  w.Key("std");
  w.Double(std);
}

template <class W>
void write_mean_std(W& w, const MeanStdN& m) {
  w.StartObject();
  write_runs_mean_std(w, m.runs, m.mean, m.std);
  w.EndObject();
}

std::string csv_cell(double v) {
  return fmt(v, "%.9g");
}

struct ExperimentData {
  std::string env, budget;
  std::string first_plan;  // the first experiment's experiment.json
  std::vector<MethodData> methods;
};

// A method's configuration as results.* show it: its first run's config.json less what its
// runs differ in.
std::vector<std::pair<std::string, std::string>> shown_configuration(
    const rapidjson::Value& config) {
  std::vector<std::pair<std::string, std::string>> c;
  if (!config.IsObject()) return c;
  for (const auto& m : config.GetObject()) {
    const std::string key = m.name.GetString();
    if (!run_config_key_is_per_run(key)) c.emplace_back(key, json_compact(m.value));
  }
  return c;
}

// Adds experiment `input.dir`'s methods and their finished runs to `into` (links relative to
// `out`). Every experiment must be on into's env, and a method may come from one experiment only
// (two would mix their seeds and budgets in one band) unless a label tells them apart.
void add_experiment(const ExperimentInput& input, const std::string& out, ExperimentData& into,
                    std::map<std::string, std::string>& method_source) {
  const std::string& dir = input.dir;
  // A labelled experiment's methods and runs: "<name> [label]".
  auto shown = [&](const std::string& name) {
    return input.label.empty() ? name : name + " [" + input.label + "]";
  };
  const std::string plan_path = dir + "/experiment.json";
  rapidjson::Document plan;
  json_parse(plan, read_file(plan_path), plan_path);
  const std::string env = json_get_string(plan, "env", plan_path, "");
  const std::string budget = json_get_string(plan, "budget", plan_path, "");
  if (into.first_plan.empty()) {
    into.env = env;
    into.first_plan = plan_path;
  } else if (env != into.env) {
    throw std::invalid_argument(plan_path + ": env '" + env + "' differs from " + into.first_plan +
                                "'s '" + into.env + "': only experiments on one env combine");
  }
  if (into.budget.empty())
    into.budget = budget;
  else if (("," + into.budget + ",").find("," + budget + ",") == std::string::npos)
    into.budget += "," + budget;
  const size_t first_new = into.methods.size();
  for (const auto& m : json_require(plan, "methods", plan_path).GetArray()) {
    const std::string method = shown(m.GetString());
    auto [it, inserted] = method_source.emplace(method, plan_path);
    if (!inserted)
      throw std::invalid_argument(
          "method '" + method + "' is in both " + it->second + " and " + plan_path +
          ": each method of the results comes from one "
          "experiment (" +
          (input.label.empty() ? "label one of them to show both: --label " + dir + "=NAME"
                               : "give " + dir + " another label") +
          ")");
    into.methods.push_back(
        {method, {}, {}, {}, std::filesystem::relative(dir, out).generic_string()});
  }
  for (const auto& r : json_require(plan, "runs", plan_path).GetArray()) {
    const std::string name = json_get_string(r, "name", plan_path, "");
    const rapidjson::Value& c = json_require(r, "config", plan_path);
    const std::string method = shown(json_get_string(c, "method", plan_path, ""));
    const uint64_t seed = c.HasMember("seed") && c["seed"].IsUint64() ? c["seed"].GetUint64() : 0;
    for (size_t i = first_new; i < into.methods.size(); ++i) {
      MethodData& md = into.methods[i];
      if (md.method != method) continue;
      if (md.configuration.empty()) md.configuration = shown_configuration(c);
      const std::string rdir = dir + "/runs/" + name;
      bool finished = false;
      if (file_exists(rdir + "/progress.json"))
        finished = parse_run_progress(read_file(rdir + "/progress.json"), rdir + "/progress.json")
                       .final_done;
      if (!finished) {
        md.missing.push_back(shown(name));
        continue;
      }
      md.runs.push_back(read_run(rdir, shown(name), seed));
      md.runs.back().link = std::filesystem::relative(rdir, out).generic_string() + "/report.html";
    }
  }
}

}  // namespace

// The methods' configurations (their first runs' config.json; a method's runs differ in the seed
// only): what every method shares once, then per method what is not shared.
std::string configurations_section(const std::vector<MethodData>& methods) {
  std::map<std::string, std::map<std::string, int>> counts;  // key -> value -> methods
  for (const MethodData& md : methods)
    for (const auto& [key, value] : md.configuration) ++counts[key][value];
  auto shared = [&](const std::string& key) {
    const auto& values = counts.at(key);
    return values.size() == 1 && values.begin()->second == static_cast<int>(methods.size());
  };
  auto listed = [&](const MethodData& md, bool want_shared) {
    std::string text;
    for (const auto& [key, value] : md.configuration)
      if (shared(key) == want_shared) text += (text.empty() ? "" : ", ") + key + " " + value;
    return text;
  };
  std::string html =
      "<h2>Configurations</h2>\n<p>Every method: <code>" +
      html_escape(methods.empty() ? std::string() : listed(methods.front(), true)) +
      "</code></p>\n<table><tr><th>method</th><th>experiment</th><th>its own settings</th></tr>\n";
  for (const MethodData& md : methods)
    html += "<tr><td>" + html_escape(md.method) + "</td><td>" + html_escape(md.experiment) +
            "</td><td><code>" + html_escape(listed(md, false)) + "</code></td></tr>\n";
  return html + "</table>\n";
}

void check_experiment_label(const std::string& label) {
  if (label.empty()) throw std::invalid_argument("the label is empty");
  for (const char ch : label)
    if (ch == ',' || ch == '"' || ch == '[' || ch == ']' || static_cast<unsigned char>(ch) < 32 ||
        ch == 127)
      throw std::invalid_argument("the label '" + label +
                                  "' holds a comma, a quote, a bracket or a control character");
}

void write_experiment_results(const std::string& dir) {
  write_experiment_results({ExperimentInput{dir, ""}}, dir);
}

void write_experiment_results(const std::vector<ExperimentInput>& experiments,
                              const std::string& out) {
  if (experiments.empty()) throw std::invalid_argument("write_experiment_results: no experiment");
  for (const ExperimentInput& e : experiments)
    if (!e.label.empty()) check_experiment_label(e.label);
  std::filesystem::create_directories(out);
  ExperimentData data;
  std::map<std::string, std::string> method_source;  // method -> the experiment.json it is from
  for (const ExperimentInput& e : experiments) add_experiment(e, out, data, method_source);
  const std::string &env = data.env, &budget = data.budget;
  const std::vector<MethodData>& methods = data.methods;
  const EnvSpec& spec = find_env_spec(env);
  const std::vector<std::string> quantities = quantity_order(spec);

  // results.json (deterministic: wall-clock times live under "timing" only)
  rapidjson::StringBuffer b;
  rapidjson::PrettyWriter<rapidjson::StringBuffer> w(b);
  w.StartObject();
  json_key_string(w, "env", env);
  json_key_string(w, "budget", budget);
  w.Key("x");
  w.String("env steps of the chosen lineage (curricullm: every subtask's chosen candidate)");
  w.Key("methods");
  w.StartArray();
  std::string csv = "method,kind,quantity,x,runs,mean,std\n";
  for (const MethodData& md : methods) {
    w.StartObject();
    json_key_string(w, "method", md.method);
    w.Key("runs");
    w.Int(static_cast<int>(md.runs.size()));
    w.Key("unfinished");
    w.StartArray();
    for (const std::string& n : md.missing) w.String(n.c_str());
    w.EndArray();
    w.Key("configuration");
    w.StartObject();
    for (const auto& [key, value] : md.configuration) {
      w.Key(key.c_str());
      w.RawValue(value.c_str(), value.size(), rapidjson::kObjectType);
    }
    w.EndObject();
    w.Key("final");
    w.StartObject();
    for (const std::string& q : quantities) {
      const std::vector<double> v = md.final_values(q);
      if (v.empty()) continue;
      MeanStdN m = mean_std_over_runs(v);
      w.Key(q.c_str());
      write_mean_std(w, m);
      csv += md.method + ",final," + q + ",," + std::to_string(m.runs) + "," + csv_cell(m.mean) +
             "," + csv_cell(m.std) + "\n";
    }
    w.EndObject();
    for (const char* kind : {"env_steps_lineage", "env_steps_all_candidates"}) {
      std::vector<double> v;
      for (const RunData& r : md.runs)
        v.push_back(
            static_cast<double>(std::string(kind) == "env_steps_lineage" ? r.lineage : r.all));
      MeanStdN m = mean_std_over_runs(v);
      w.Key(kind);
      write_mean_std(w, m);
      csv += md.method + "," + kind + ",,," + std::to_string(m.runs) + "," + csv_cell(m.mean) +
             "," + csv_cell(m.std) + "\n";
    }
    w.Key("curves");
    w.StartObject();
    std::vector<std::string> curve_quantities = quantities;
    curve_quantities.push_back("all_candidates_step");
    for (const std::string& q : curve_quantities) {
      const std::vector<RunCurve> curves = md.curves_of(q);
      if (curves.empty()) continue;
      w.Key(q.c_str());
      w.StartArray();
      for (const BandPoint& p : aggregate_curves(curves)) {
        w.StartObject();
        w.Key("x");
        w.Double(p.x);
        write_runs_mean_std(w, p.runs, p.mean, p.std);
        w.EndObject();
        csv += md.method + ",curve," + q + "," + csv_cell(p.x) + "," + std::to_string(p.runs) +
               "," + csv_cell(p.mean) + "," + csv_cell(p.std) + "\n";
      }
      w.EndArray();
    }
    w.EndObject();
    w.Key("per_run");
    w.StartArray();
    for (const RunData& r : md.runs) {
      w.StartObject();
      json_key_string(w, "name", r.name);
      w.Key("seed");
      w.Uint64(r.seed);
      w.Key("env_steps_lineage");
      w.Int64(r.lineage);
      w.Key("env_steps_all_candidates");
      w.Int64(r.all);
      w.Key("final");
      w.StartObject();
      for (const std::string& q : quantities)
        if (r.final.count(q)) {
          w.Key(q.c_str());
          w.Double(r.final.at(q));
        }
      w.EndObject();
      w.EndObject();
    }
    w.EndArray();
    w.EndObject();
  }
  w.EndArray();
  w.Key("timing");  // wall-clock seconds of the process that finished each run
  w.StartObject();
  for (const MethodData& md : methods)
    for (const RunData& r : md.runs) {
      w.Key(r.name.c_str());
      w.Double(r.wall);
      csv += md.method + ",wall_s," + r.name + ",,1," + csv_cell(r.wall) + ",0\n";
    }
  w.EndObject();
  w.EndObject();
  write_file_atomic(out + "/results.json", std::string(b.GetString(), b.GetSize()) + "\n");
  write_file_atomic(out + "/results.csv", csv);

  // results.html
  std::string html =
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>" +
      html_escape("CurricuLLM experiment: " + env) +
      "</title>\n<style>body{font-family:system-ui,sans-serif;margin:2em;max-width:1100px;"
      "color:#222}table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ddd;"
      "padding:.25em .6em;font-size:.9em;text-align:left}th{background:#f4f4f4}"
      ".muted{color:#777}svg{margin:.3em .6em .3em 0;background:#fff;border:1px solid #eee}"
      "</style></head><body>\n";
  html += "<h1>Experiment: " + html_escape(env) + " (budget " + html_escape(budget) + ")</h1>\n";
  html +=
      "<p>Target-task evaluations during training (deterministic policy, target ranges, the "
      "env's success test and metrics), mean &plusmn; std over seeds (band); x = env steps of the "
      "chosen lineage. Each run's curve holds its last point at or before x; a point counts the "
      "runs that reached it.</p>\n<div>";
  for (const std::string& q : quantities) {
    std::vector<ChartSeries> series;
    for (const MethodData& md : methods) {
      const std::vector<RunCurve> curves = md.curves_of(q);
      ChartSeries s;
      s.name = md.method + " (" + std::to_string(md.runs.size()) + ")";
      for (const BandPoint& p : aggregate_curves(curves)) {
        s.x.push_back(p.x), s.y.push_back(p.mean);
        s.lo.push_back(p.mean - p.std), s.hi.push_back(p.mean + p.std);
      }
      series.push_back(s);
    }
    html += svg_series_chart(q, "env steps (chosen lineage)", series);
  }
  html +=
      "</div>\n<h2>Final metrics (the chosen policy on the target task; mean &plusmn; std "
      "over runs)</h2>\n<table><tr><th>method</th><th>runs</th>";
  for (const std::string& q : quantities) html += "<th>" + html_escape(q) + "</th>";
  html +=
      "<th>env steps (lineage)</th><th>env steps (all candidates)</th><th>wall time per "
      "run</th></tr>\n";
  for (const MethodData& md : methods) {
    html += "<tr><td>" + html_escape(md.method) + "</td><td>" + std::to_string(md.runs.size()) +
            (md.missing.empty() ? "" : " (" + std::to_string(md.missing.size()) + " unfinished)") +
            "</td>";
    for (const std::string& q : quantities) {
      const std::vector<double> v = md.final_values(q);
      MeanStdN m = mean_std_over_runs(v);
      html += "<td>" +
              (v.empty() ? std::string("&ndash;") : fmt(m.mean) + " &plusmn; " + fmt(m.std)) +
              "</td>";
    }
    std::vector<double> lineage, all, wall;
    for (const RunData& r : md.runs) {
      lineage.push_back(static_cast<double>(r.lineage));
      all.push_back(static_cast<double>(r.all));
      if (r.wall >= 0) wall.push_back(r.wall);
    }
    html += "<td>" + fmt(mean_std_over_runs(lineage).mean, "%.4g") + "</td><td>" +
            fmt(mean_std_over_runs(all).mean, "%.4g") + "</td><td>" +
            (wall.empty() ? std::string("&ndash;") : duration_text(mean_std_over_runs(wall).mean)) +
            "</td></tr>\n";
  }
  html += "</table>\n" + configurations_section(methods);
  html += "<h2>Runs</h2>\n<ul>\n";
  for (const MethodData& md : methods) {
    for (const RunData& r : md.runs)
      html += "<li><a href=\"" + html_escape(r.link) + "\">" + html_escape(r.name) + "</a></li>\n";
    for (const std::string& n : md.missing)
      html += "<li class=\"muted\">" + html_escape(n) + " (unfinished)</li>\n";
  }
  html += "</ul>\n</body></html>\n";
  write_file_atomic(out + "/results.html", html);
}

}  // namespace curricullm
