// `curricullm train`: one task code, no LLM. Flags in, learners/train_run.h does the work.
// --reward FILE.cpp compiles the snippet with the sandboxed JIT (diagnostics name FILE, exit 1);
// --human uses the env's built-in reward. The snippet is copied to OUT/reward.cpp.
// Before training OUT gets train.json (the flags), reward.cpp and goals.txt, so that
// `train --resume OUT` can continue a killed training from OUT alone (its newest ckpt_<step>,
// learners/train_run.h); a resume takes no flags but --threads and --json.
// Test hook: CURRICULLM_TEST_KILL_AT_REPORT=N makes the training kill itself with SIGKILL in its
// N-th report (TrainOptions::kill_at_report), for the resume tests.
// `mpirun -np R curricullm train ...` trains PPO data-parallel over the R ranks
// (learners/train_run.h) and SAC likewise: rank 0 reads the inputs, writes every file and prints.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "apps/commands.h"
#include "apps/flags.h"
#include "apps/input_files.h"
#include "apps/reward_file.h"
#include "core/cluster.h"
#include "core/io.h"
#include "core/json_line.h"
#include "curriculum/json_util.h"
#include "curriculum/parsers.h"
#include "kernels/reward_kernel.h"
#include "learners/matmul_bf16.h"
#include "learners/ppo.h"
#include "learners/sac.h"
#include "learners/train_run.h"
#include "robots/registry.h"

namespace curricullm {

namespace {

struct TrainFlags {
  std::string env, reward_file, goal_file, init, out, preset = "sb3", resume;
  Algo algo = Algo::kPpo;
  bool overwrite = false;
  bool human = false, her = false, json = false;
  int64_t steps = 0;
  int num_envs = 0, threads = 0, shards = 0;
  std::vector<std::string> ppo_options;  // PPO: name=value overrides of PpoConfig
  std::vector<std::string> sac_options;  // SAC: name=value overrides of SacConfig (after --preset)
  uint64_t seed = 0;
};

// The inputs `train` copies into --out (run_training writes the rest).
constexpr const char* kTrainJsonFile = "train.json";
constexpr const char* kRewardCopyFile = "reward.cpp";
constexpr const char* kGoalsCopyFile = "goals.txt";
// What a training writes into its --out (the ckpt_<step>.ckpt files aside).
const char* const kTrainFiles[] = {kTrainJsonFile, kRewardCopyFile,      kGoalsCopyFile,
                                   kTrainCsvFile,  kFinalCheckpointFile, kLatestLink};

// An earlier training's results are never replaced silently, and a run directory (whose
// `latest` points at its chosen policy) is never trained into.

void check_train_out_dir(const std::string& out, bool overwrite) {
  if (file_exists(out + "/config.json") || file_exists(out + "/progress.json"))
    throw UsageError("--out " + out +
                     " is a run directory (it has config.json); train into another directory");
  if (file_exists(out + "/experiment.json"))
    throw UsageError("--out " + out +
                     " is an experiment directory (it has experiment.json); train into another "
                     "directory");
  if (std::filesystem::exists(out) && !std::filesystem::is_directory(out))
    throw UsageError("--out " + out + ": is a file, not a directory");
  std::vector<std::string> found;
  for (const char* name : kTrainFiles)
    if (file_exists(out + "/" + name) || std::filesystem::is_symlink(out + "/" + name))
      found.push_back(name);
  if (!found.empty() && !overwrite) {
    std::string names;
    for (const std::string& n : found) names += (names.empty() ? "" : ", ") + n;
    throw UsageError("--out " + out + " already holds an earlier training (" + names +
                     "); give --overwrite to replace it, or another directory");
  }
}

// --overwrite: the earlier training's files go before the new one writes its own, so that the
// directory never mixes the two (a new train.json beside an old policy.ckpt).
void remove_earlier_training(const std::string& out) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(out)) return;
  for (const char* name : kTrainFiles) fs::remove(out + "/" + name);
  for (const fs::directory_entry& e : fs::directory_iterator(out))
    if (periodic_checkpoint_step(e.path().filename().string())) fs::remove(e.path());
}

// OUT/train.json: the flags that make the training (what `train --resume OUT` trains on; the
// reward snippet and the goal file are OUT/reward.cpp and OUT/goals.txt, copied at the start).
void train_flag_fields(JsonFields& f, TrainFlags& t, std::string& algo, bool& goal_file) {
  f.text("env", t.env, "");
  f.boolean("human", t.human, false);
  f.boolean("goal_file", goal_file, false);
  f.text("algo", algo, "ppo");
  f.text("preset", t.preset, "sb3");
  f.texts("ppo", t.ppo_options);
  f.texts("sac", t.sac_options);
  f.boolean("her", t.her, false);
  f.text("init", t.init, "");
  f.integer("steps", t.steps, 0);
  f.integer("num_envs", t.num_envs, 0);
  f.unsigned_integer("seed", t.seed, 0);
  f.integer("shards", t.shards, 0);
}

std::string train_json(TrainFlags t) {
  rapidjson::StringBuffer buffer;
  rapidjson::PrettyWriter<rapidjson::StringBuffer> w(buffer);
  w.StartObject();
  JsonFields f(w);
  std::string algo = algo_name(t.algo);
  bool goal_file = !t.goal_file.empty();
  train_flag_fields(f, t, algo, goal_file);
  w.EndObject();
  return std::string(buffer.GetString()) + "\n";
}

// The flags of the training in `dir` (its train.json), with its copied inputs, for a resume.
TrainFlags read_train_flags(const std::string& dir, const TrainFlags& given) {
  const std::string path = dir + "/" + kTrainJsonFile;
  if (!file_exists(path))
    throw UsageError("--resume " + dir + ": no " + kTrainJsonFile +
                     " (not a training directory of this version of curricullm train)");
  rapidjson::Document doc;
  json_parse(doc, read_file(path), path);
  if (!doc.IsObject()) throw UsageError(path + ": not a JSON object");
  TrainFlags t;
  std::string algo;
  bool goal_file = false;
  JsonFields f(doc, path);
  train_flag_fields(f, t, algo, goal_file);
  if (algo != "ppo" && algo != "sac")
    throw UsageError(path + ": \"algo\" is '" + algo + "', not ppo or sac");
  t.algo = algo == "ppo" ? Algo::kPpo : Algo::kSac;
  // The numbers pass the checks their flags pass (0: the flag was not given).
  auto check = [&path](const char* key, int64_t value, const CLI::Validator& valid) {
    std::string text = std::to_string(value);
    if (std::string error = valid(text); !error.empty())
      throw UsageError(path + ": \"" + key + "\": " + error);
  };
  check("steps", t.steps, count_range(t.steps, 1));
  if (t.num_envs != 0) check("num_envs", t.num_envs, kEnvCount);
  if (t.shards != 0) check("shards", t.shards, whole_number(1, 256));
  if (!t.human) t.reward_file = dir + "/" + kRewardCopyFile;
  if (goal_file) t.goal_file = dir + "/" + kGoalsCopyFile;
  t.init.clear();  // the checkpoint holds the whole learner
  t.out = dir;
  t.resume = dir;
  t.threads = given.threads;
  t.json = given.json;
  return t;
}

// The periodic checkpoint a resume of `dir` continues from (its `latest`), and its step.
std::pair<std::string, int64_t> resume_point(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path latest = fs::read_symlink(fs::path(dir) / kLatestLink, ec);
  if (ec)
    throw UsageError("--resume " + dir +
                     ": no checkpoint to resume from yet (the first is written after 10 % of "
                     "the steps); train it again with --overwrite");
  const std::string name = latest.filename().string();
  if (name == kFinalCheckpointFile)
    throw UsageError("--resume " + dir + ": the training is finished (" + kLatestLink + " -> " +
                     name + ")");
  const std::optional<int64_t> step = periodic_checkpoint_step(name);
  if (!step || !file_exists(dir + "/" + name))
    throw UsageError("--resume " + dir + ": " + kLatestLink + " -> " + name +
                     " is not a checkpoint of this training");
  return {dir + "/" + name, *step};
}

// The flags and inputs as TrainOptions (usage errors throw), with the snippet's text in
// `source`; std::nullopt when the reward snippet does not compile (its diagnostics printed).
std::optional<TrainOptions> prepare_training(const TrainFlags& f, std::string& source) {
  const EnvSpec& spec = find_env_spec(f.env);
  if (f.human == !f.reward_file.empty())
    throw UsageError("train: give exactly one of --reward FILE.cpp and --human");
  if (f.human && spec.human_reward.empty())
    throw UsageError("train: env '" + f.env + "' has no built-in reward for --human");
  TrainOptions o;
  o.env = f.env;
  if (f.human) {
    o.reward = builtin_reward_kernel(spec.human_reward);
    o.env_task = spec.human_task;  // as `run --method human`, and on its ranges
    if (f.goal_file.empty()) o.goals = spec.human_ranges();
  } else {
    // The snippet goes through the same sandboxed JIT (and probe) as LLM-written rewards.
    // Under mpirun rank 0 reads the inputs and sends them; other ranks open no files.
    if (cluster_root()) source = read_reward_file("--reward", f.reward_file);
    broadcast(source);
    CompileResult compiled = compile_reward(spec.schema, source);
    if (!compiled.ok) {
      std::fprintf(stderr, "%s", with_file_name(compiled.diagnostics, f.reward_file).c_str());
      return std::nullopt;
    }
    o.reward = compiled.kernel;
  }
  if (!f.goal_file.empty()) {
    // A goal block is a few lines.
    std::string text = cluster_root() ? read_input_file("--goal", f.goal_file, 64 * 1024) : "";
    broadcast(text);
    o.goals = parse_goal_ranges(text, spec, f.goal_file);
  }
  o.learner.algo = f.algo;
  if (o.learner.algo == Algo::kSac) o.learner.sac = SacConfig::preset(f.preset);
  if (o.learner.algo != Algo::kPpo && !f.ppo_options.empty())
    throw UsageError("train: --ppo applies to --algo ppo only");
  if (o.learner.algo != Algo::kSac && !f.sac_options.empty())
    throw UsageError("train: --sac applies to --algo sac only");
  try {
    for (const std::string& option : f.ppo_options) set_ppo_option(o.learner.ppo, option);
    for (const std::string& option : f.sac_options) set_sac_option(o.learner.sac, option);
    if (o.learner.algo == Algo::kSac) check_sac_config(o.learner.sac);
    if (o.learner.algo == Algo::kPpo) check_ppo_config(o.learner.ppo);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  if (o.learner.algo == Algo::kPpo) {  // else the learner refuses it once --out is made
    const PpoConfig& p = o.learner.ppo;
    const int64_t envs = f.num_envs > 0 ? f.num_envs : 64;
    const int64_t samples = envs * p.steps_per_env;
    if (samples < p.minibatches)
      throw UsageError("train: a rollout of " + std::to_string(envs) + " envs x " +
                       std::to_string(p.steps_per_env) + " steps has " + std::to_string(samples) +
                       " samples, fewer than its " + std::to_string(p.minibatches) +
                       " minibatches (--ppo minibatches, --num-envs)");
  }
  if (f.her) {
    if (o.learner.algo != Algo::kSac) throw UsageError("train: --her needs --algo sac");
    if (spec.goal.dim <= 0)
      throw UsageError("train: --her needs a goal-conditioned env; '" + f.env + "' is not");
    o.learner.sac.her = true;
  }
  // Checked before any work: the checkpoint must fit the env and the algorithm.
  if (!f.init.empty() && cluster_root()) load_input_policy("--init", f.init, spec, o.learner.algo);
  o.init_checkpoint = f.init;
  o.steps = f.steps;
  o.num_envs = f.num_envs;
  o.seed = f.seed;
  o.threads = f.threads;
  o.out_dir = f.out;
  if (!f.resume.empty()) {
    std::tie(o.resume_checkpoint, o.resume_step) = resume_point(f.resume);
    if (cluster_root()) load_input_policy("--resume", o.resume_checkpoint, spec, o.learner.algo);
  } else if (cluster_root()) {
    check_train_out_dir(f.out, f.overwrite);
  }
  o.shards = f.shards;
  try {
    rank_share("train", f.shards, o.num_envs > 0 ? o.num_envs : (f.algo == Algo::kPpo ? 64 : 1));
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  o.progress = isatty(fileno(stderr));
  return o;
}

void run_train(const TrainFlags& given, const CLI::App& cmd) {
  // Every flag of the command but these takes its value from train.json on a resume.
  if (!given.resume.empty())
    for (const CLI::Option* option : cmd.get_options()) {
      const std::string flag = option->get_name();
      if (option->count() == 0 || flag == "--resume" || flag == "--threads" || flag == "--json")
        continue;
      throw UsageError("--resume takes the configuration from " + given.resume + "/train.json; " +
                       flag + " cannot be given with it (only --threads and --json)");
    }
  const TrainFlags f = given.resume.empty() ? given : read_train_flags(given.resume, given);
  if (cmd.get_option("--preset")->count() > 0 && f.algo != Algo::kSac)
    throw UsageError("train: --preset applies to --algo sac only");
  if (f.env.empty()) throw UsageError("train: --env is required (or --resume DIR)");
  if (f.steps < 1) throw UsageError("train: --steps is required (or --resume DIR)");
  if (f.out.empty()) throw UsageError("train: --out is required (or --resume DIR)");
  std::string source;
  std::optional<TrainOptions> o = usage_checked([&] { return prepare_training(f, source); });
  if (!o) {
    command_exit_code() = 1;  // the work: the reward does not compile
    return;
  }
  const EnvSpec& spec = find_env_spec(f.env);
  const bool goals = !spec.goal_space.empty();
  if (f.resume.empty()) {
    // The inputs before any step, so that a killed training can be resumed from its directory
    // alone; but only once the learner is built, so that a training that cannot start leaves
    // --out as it was (an --overwrite's earlier training included).
    o->on_ready = [&] {
      if (f.overwrite) remove_earlier_training(f.out);
      make_directories(f.out);
      write_file_atomic(f.out + "/" + kTrainJsonFile, train_json(f));
      if (!source.empty()) write_file_atomic(f.out + "/" + kRewardCopyFile, source);
      // The ranges it trains on, in --goal's format (a replay: train --goal DIR/goals.txt).
      if (goals)
        write_file_atomic(
            f.out + "/" + kGoalsCopyFile,
            format_goal_block(spec, o->goals.lo.empty() ? spec.target_ranges() : o->goals));
    };
  }
  if (const char* kill = std::getenv("CURRICULLM_TEST_KILL_AT_REPORT"))
    o->kill_at_report = std::atoll(kill);
  TrainSummary s = run_training(*o);
  if (!cluster_root()) return;  // rank 0 writes and prints
  const GroupMetrics& m = s.last;
  // The rate of this process's steps (a resume's earlier steps took no time here).
  const double steps_per_s = s.wall_s > 0 ? (s.env_steps - s.resumed_from) / s.wall_s : 0.0;
  std::printf(
      "trained %s on %s: %lld env steps%s in %.2f s (%.0f steps/s); last report: return "
      "%.2f, length %.1f, success %.2f\n",
      algo_name(f.algo).c_str(), f.env.c_str(), static_cast<long long>(s.env_steps),
      s.resumed_from > 0 ? (" (resumed at " + std::to_string(s.resumed_from) + ")").c_str() : "",
      s.wall_s, steps_per_s, m.mean_return, m.mean_length, m.success_rate);
  double t = s.time.total();
  auto pct = [&](double x) { return t > 0 ? 100.0 * x / t : 0.0; };
  std::printf(
      "time: physics %.1f%%, reward kernel %.1f%%, other env stages %.1f%%, policy "
      "inference %.1f%%, update %.1f%%\n",
      pct(s.time.physics), pct(s.time.reward), pct(s.time.env_other), pct(s.time.inference),
      pct(s.time.update));
  std::printf("wrote %s/%s%s and %s\n", f.out.c_str(), kTrainCsvFile,
              goals ? (", " + f.out + "/" + kGoalsCopyFile).c_str() : "", s.checkpoint.c_str());
  if (f.json) {
    JsonLine j;
    j.add("env", f.env).add("algo", algo_name(f.algo)).add("her", f.her);
    j.add("env_steps", s.env_steps).add("wall_s", s.wall_s);
    if (s.resumed_from > 0) j.add("resumed_from", s.resumed_from);
    j.add("steps_per_s", steps_per_s);
    j.add("mean_return", m.mean_return).add("episode_length", m.mean_length);
    j.add("success_rate", m.success_rate);
    j.add("time_physics_s", s.time.physics).add("time_reward_s", s.time.reward);
    j.add("time_env_other_s", s.time.env_other).add("time_inference_s", s.time.inference);
    j.add("time_update_s", s.time.update);
    // bf16 runs' bits depend on the kernel (learners/matmul_bf16.h): say which one ran.
    const bool bf16 = f.algo == Algo::kPpo ? o->learner.ppo.bf16 : o->learner.sac.bf16;
    if (bf16) j.add("bf16_kernel", bf16_kernel_name(bf16_kernel()));
    j.add("checkpoint", s.checkpoint);
    std::printf("%s\n", j.str().c_str());
  }
}

}  // namespace

void add_train_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("train", "Train one policy on one task code (no LLM)");
  auto f = std::make_shared<TrainFlags>();
  cmd->add_option("--env", f->env, "Env name (required unless --resume)");
  cmd->add_option("--reward", f->reward_file,
                  "Reward snippet (reward_curriculum), compiled by the JIT");
  cmd->add_flag("--human", f->human, "Use the env's built-in (human-designed) reward");
  cmd->add_option("--goal", f->goal_file, "Goal/command ranges file (name: [lo, hi] lines)");
  add_choice<Algo>(cmd, "--algo", f->algo, algo_names(), "ppo or sac");
  cmd->add_option("--preset", f->preset, "SAC preset: sb3 (default), pendulum or robotics")
      ->check(CLI::IsMember({"sb3", "pendulum", "robotics"}));
  cmd->add_option("--ppo", f->ppo_options,
                  "PPO hyperparameter as name=value, repeatable (e.g. --ppo learning_rate=3e-4 "
                  "--ppo adaptive_lr=0); names: the fields of learners/ppo.h's PpoConfig");
  cmd->add_option("--sac", f->sac_options,
                  "SAC hyperparameter as name=value, repeatable, applied after --preset (e.g. "
                  "--sac bf16=1 --sac batch_size=512); names: the fields of learners/sac.h's "
                  "SacConfig");
  cmd->add_flag("--her", f->her, "Hindsight experience replay (SAC, goal-conditioned envs)");
  cmd->add_option("--init", f->init, "Fine-tune from this learner checkpoint");
  cmd->add_option("--steps", f->steps, "Env steps (all envs)")->check(count_range(f->steps, 1));
  cmd->add_option("--num-envs", f->num_envs, "Envs (default: 64 for PPO, 1 for SAC)")
      ->check(kEnvCount);
  cmd->add_option("--seed", f->seed, "Seed")->check(seed_number());
  cmd->add_option("--threads", f->threads, "Threads (default: all cores)")
      ->check(count_range(f->threads, 0));
  cmd->add_option("--shards", f->shards,
                  "Data-parallel shards of the learner (default: the mpirun rank count, 1 alone); "
                  "one rank with --shards S learns bitwise what S ranks learn")
      ->check(whole_number(1, 256));
  cmd->add_option("--out", f->out, "Output directory");
  cmd->add_option("--resume", f->resume,
                  "Continue the interrupted training in this directory from its newest "
                  "checkpoint (its train.json has the flags; only --threads and --json may be "
                  "given)");
  cmd->add_flag("--overwrite", f->overwrite,
                "Replace an earlier training's train.csv / policy.ckpt in --out");
  cmd->add_flag("--json", f->json, "One JSON object on the last line");
  cmd->callback([f, cmd] { run_train(*f, *cmd); });
}

}  // namespace curricullm
