#include "learners/train_run.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <regex>
#include <sstream>
#include <stdexcept>

#include "core/clock.h"
#include "core/cluster.h"
#include "core/io.h"
#include "core/rng.h"
#include "core/text.h"
#include "learners/ppo.h"
#include "learners/sac.h"
#include "robots/registry.h"

namespace curricullm {

std::string periodic_checkpoint_name(int64_t env_steps) {
  return "ckpt_" + std::to_string(env_steps) + ".ckpt";
}

std::optional<int64_t> periodic_checkpoint_step(const std::string& name) {
  static const std::regex re(R"(ckpt_(\d{1,18})\.ckpt)");
  std::smatch m;
  if (!std::regex_match(name, m, re)) return std::nullopt;
  return std::stoll(m[1].str());
}

namespace {

void point_latest(const std::string& dir, const std::string& file) {
  namespace fs = std::filesystem;
  fs::path tmp = fs::path(dir) / "latest.tmp";
  std::error_code ec;
  fs::remove(tmp, ec);
  fs::create_symlink(file, tmp, ec);
  if (ec) throw std::runtime_error("cannot create symlink " + tmp.string() + ": " + ec.message());
  fs::rename(tmp, fs::path(dir) / kLatestLink, ec);
  if (ec)
    throw std::runtime_error("cannot update " + dir + "/" + kLatestLink + ": " + ec.message());
}

void print_progress(const GroupMetrics& m, int64_t total) {
  double t = m.time.total();
  auto pct = [&](double x) { return t > 0 ? 100.0 * x / t : 0.0; };
  std::fprintf(stderr,
               "\r[train] %lld/%lld steps  return %.1f  len %.0f  success %.2f  %.0f steps/s  "
               "physics %.0f%% reward %.0f%% env %.0f%% inference %.0f%% update %.0f%%   ",
               static_cast<long long>(m.env_steps), static_cast<long long>(total), m.mean_return,
               m.mean_length, m.success_rate, m.steps_per_s, pct(m.time.physics),
               pct(m.time.reward), pct(m.time.env_other), pct(m.time.inference),
               pct(m.time.update));
  std::fflush(stderr);
}

// train.csv's header and its rows up to env step `step` (a resume drops the rows after the
// checkpoint it continues from).
std::string csv_up_to(const std::string& path, int64_t step) {
  std::istringstream in(read_file(path));
  std::string out, line;
  if (!std::getline(in, line))
    throw std::runtime_error(path + ": empty (no header): cannot resume");
  out = line + "\n";
  for (int number = 2; std::getline(in, line); ++number) {
    if (line.empty()) continue;
    const std::string first = line.substr(0, line.find(','));
    char* end = nullptr;
    const long long row_step = std::strtoll(first.c_str(), &end, 10);
    if (first.empty() || *end)
      throw std::runtime_error(path + ":" + std::to_string(number) + ": step '" + first +
                               "' is not a whole number: cannot resume");
    if (row_step > step) break;
    out += line + "\n";
  }
  return out;
}

}  // namespace

std::string train_csv_header(const EnvSpec& spec, const std::vector<std::string>& loss_names) {
  std::string h = "step,mean_return,episode_length,success_rate,episodes";
  for (const std::string& m : spec.metric_names) h += "," + m;
  for (const std::string& l : loss_names) h += "," + l;
  h += ",steps_per_s,time_physics_s,time_reward_s,time_env_other_s,time_inference_s,"
       "time_update_s,wall_time";
  return h;
}

std::string train_csv_row(const GroupMetrics& m, double wall_time) {
  std::string r = std::to_string(m.env_steps) + "," + format_g6(m.mean_return) + "," +
                  format_g6(m.mean_length) + "," + format_g6(m.success_rate) + "," +
                  std::to_string(m.episodes);
  for (double v : m.mean_metrics) r += "," + format_g6(v);
  for (double v : m.losses) r += "," + format_g6(v);
  char wall[32];
  std::snprintf(wall, sizeof wall, "%.3f", wall_time);
  r += "," + format_g6(m.steps_per_s) + "," + format_g6(m.time.physics) + "," +
       format_g6(m.time.reward) + "," + format_g6(m.time.env_other) + "," +
       format_g6(m.time.inference) + "," + format_g6(m.time.update) + "," + wall;
  return r;
}

TrainSummary run_training(const TrainOptions& o) {
  const EnvSpec& spec = find_env_spec(o.env);
  if (!o.reward) throw std::invalid_argument("train: no reward kernel given");
  if (o.steps <= 0)
    throw std::invalid_argument("--steps must be >= 1 (got " + std::to_string(o.steps) + ")");
  if (o.out_dir.empty()) throw std::invalid_argument("--out: an output directory is required");
  const bool ppo = o.learner.algo == Algo::kPpo;
  const int n = o.num_envs > 0 ? o.num_envs : (ppo ? 64 : 1);
  const RankShare split = rank_share("train", o.shards, n);
  ThreadPool pool(o.threads);
  const int local = split.envs;
  const bool resume = !o.resume_checkpoint.empty();
  BatchEnv batch(make_env(o.env, local, EnvOptions{"", o.env_task}), pool, BatchConfig{o.seed, 64});
  batch.set_groups({EnvGroup{local, o.reward.fn(), o.goals}});
  if (resume) {
    batch.set_rng_states(
        env_stream_states(derive_seed(o.seed, kSeedResume, static_cast<uint64_t>(o.resume_step), 0),
                          split.first_env, local));
  } else if (split.ranks > 1) {
    // This rank's envs are [rank * local, (rank + 1) * local) of the whole batch: their streams.
    batch.set_rng_states(env_stream_states(o.seed, split.first_env, local));
  }
  const ShardPlacement placement = split.placement;
  std::vector<std::unique_ptr<Learner>> learners;
  if (ppo) {
    PpoConfig config = o.learner.ppo;
    config.shards = split.shards;
    learners.push_back(
        std::make_unique<PpoLearner>(spec, 0, local, config, o.seed, 0, pool, placement));
  } else {
    SacConfig config = o.learner.sac;
    config.shards = split.shards;
    learners.push_back(
        std::make_unique<SacLearner>(spec, 0, local, config, o.seed, 0, &pool, placement));
  }
  GroupTrainer trainer(batch, std::move(learners));
  Learner& learner = trainer.learner(0);
  if (resume) {
    learner.load(o.resume_checkpoint);  // collective when data-parallel
  } else if (!o.init_checkpoint.empty()) {
    learner.init_from(o.init_checkpoint);
  }

  const bool root = cluster_root();  // the only rank that writes files
  if (root && o.on_ready) o.on_ready();
  if (root) make_directories(o.out_dir);
  const std::string csv = o.out_dir + "/" + kTrainCsvFile;
  if (root)
    write_file_atomic(csv, resume ? csv_up_to(csv, o.resume_step)
                                  : train_csv_header(spec, learner.loss_names()) + "\n");
  int64_t per_group = o.steps;
  if (ppo) {
    int64_t iteration = static_cast<int64_t>(n) * o.learner.ppo.steps_per_env;
    per_group = (o.steps + iteration - 1) / iteration * iteration;
  }
  int64_t reports_total =
      std::max<int64_t>(1, per_group / (static_cast<int64_t>(trainer.report_every()) * n));
  int every = o.checkpoint_every > 0 ? o.checkpoint_every
                                     : static_cast<int>(std::max<int64_t>(1, reports_total / 10));
  TrainSummary summary;
  // A resume continues the run's report count (the checkpoints stay where they would have been).
  const int64_t reports_before =
      resume ? o.resume_step / (static_cast<int64_t>(trainer.report_every()) * n) : 0;
  std::string previous =
      resume ? std::filesystem::path(o.resume_checkpoint).filename().string() : "";
  auto start = std::chrono::steady_clock::now();
  // Each rank its envs' share, rounded up: the batch steps of one rank (n divides by the ranks).
  const int64_t remaining = per_group - (resume ? o.resume_step : 0);
  trainer.train((remaining + split.ranks - 1) / split.ranks, [&](const GroupMetrics& m) {
    if (root) append_line_durable(csv, train_csv_row(m, unix_time_s()));
    summary.last = m;
    const int64_t report = reports_before + m.iteration;
    summary.reports = report;
    if (o.progress && root) print_progress(m, per_group);
    if (report == o.kill_at_report) {
      std::fprintf(stderr, "test hook: kill -9 at report %lld\n", static_cast<long long>(report));
      std::raise(SIGKILL);
    }
    if (report % every == 0 && m.env_steps < per_group) {
      std::string name = periodic_checkpoint_name(m.env_steps);
      learner.save(o.out_dir + "/" + name);  // collective when data-parallel
      if (root) {
        point_latest(o.out_dir, name);
        if (!previous.empty()) std::filesystem::remove(o.out_dir + "/" + previous);
      }
      previous = name;
    }
    return true;
  });
  if (o.progress && root) std::fprintf(stderr, "\n");
  summary.checkpoint = o.out_dir + "/" + kFinalCheckpointFile;
  learner.save(summary.checkpoint);
  if (root) {
    point_latest(o.out_dir, kFinalCheckpointFile);
    if (!previous.empty()) std::filesystem::remove(o.out_dir + "/" + previous);
  }
  summary.env_steps = learner.env_steps();
  summary.resumed_from = resume ? o.resume_step : 0;
  summary.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  summary.time = trainer.total_time();
  return summary;
}

}  // namespace curricullm
