#include "curriculum/scale_out.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "core/cluster.h"
#include "core/io.h"
#include "curriculum/loop.h"
#include "curriculum/run_dir.h"
#include "jit/compile.h"
#include "kernels/reward_kernel.h"
#include "learners/checkpoint.h"
#include "robots/registry.h"

namespace curricullm {

namespace {

// Jobs and results travel as checkpoint-format containers (learners/checkpoint.h): named,
// sized, checksummed fields. Each record is one field list (CheckpointFields) that both the
// sender and the receiver walk.

// A private temporary file holding `bytes` (or empty), deleted by the destructor.
struct ScratchFile {
  std::string path;
  explicit ScratchFile(const std::string& bytes = "") {
    const char* dir = std::getenv("TMPDIR");
    std::string name = std::string(dir && *dir ? dir : "/tmp") + "/curricullm_rank_XXXXXX";
    const int fd = mkstemp(name.data());
    if (fd < 0)
      throw std::runtime_error("rank " + std::to_string(cluster_world_rank()) +
                               ": cannot create a temporary file in " + name);
    close(fd);
    path = name;
    if (!bytes.empty()) write_file_atomic(path, bytes);
  }
  ~ScratchFile() {
    std::error_code ec;
    std::filesystem::remove(path, ec);
  }
  ScratchFile(const ScratchFile&) = delete;
  ScratchFile& operator=(const ScratchFile&) = delete;
};

// What rank 0 sends the other ranks at each subtask's training ("end": the run is over).
struct JobCandidate {
  int32_t agent = 0;
  uint64_t seed = 0;
  std::string source, builtin;  // TrainCandidate::reward_source / builtin_reward
  std::vector<float> lo, hi;    // goal ranges
};
struct TrainingJob {
  std::string kind = "train";
  int32_t ranks_per_candidate = 1;
  std::string config;  // config.json text
  uint8_t target = 0;
  std::string init;  // the initial policy's bytes ("" = from scratch)
  std::vector<int64_t> curve = std::vector<int64_t>(4);  // every, offset, episodes, horizon
  uint64_t curve_seed = 0;
  std::vector<JobCandidate> candidates;
};

void job_fields(CheckpointFields& f, TrainingJob& job) {
  f.text("kind", job.kind);
  if (job.kind == "end") return;
  f.value("ranks_per_candidate", job.ranks_per_candidate);
  f.text("config", job.config);
  f.value("target", job.target);
  f.text("init", job.init);
  f.sized_vector("curve", job.curve);
  if (job.curve.size() != 4)
    f.fail("field 'curve' has " + std::to_string(job.curve.size()) + " values");
  f.value("curve.seed", job.curve_seed);
  int32_t count = static_cast<int32_t>(job.candidates.size());
  f.value("count", count);
  if (count < 0) f.fail("field 'count' is negative");
  job.candidates.resize(static_cast<size_t>(count));
  for (int32_t i = 0; i < count; ++i) {
    const std::string p = "c" + std::to_string(i) + ".";
    JobCandidate& c = job.candidates[i];
    f.value(p + "agent", c.agent);
    f.value(p + "seed", c.seed);
    f.text(p + "source", c.source);
    f.text(p + "builtin", c.builtin);
    f.sized_vector(p + "lo", c.lo);
    f.sized_vector(p + "hi", c.hi);
  }
}

// One candidate's outcome ("o<i>." fields) and its checkpoint's bytes.
void outcome_fields(CheckpointFields& f, const std::string& p, const EnvSpec& spec,
                    CandidateOutcome& o, std::string& checkpoint) {
  candidate_outcome_fields(f, p, spec, o);
  f.text(p + "ckpt", checkpoint);
}

// A group's outcomes, in the order of its candidates, and its training's totals.
void outcomes_fields(CheckpointFields& f, const EnvSpec& spec, CandidateTraining& t,
                     std::vector<std::string>& checkpoints) {
  int32_t count = static_cast<int32_t>(t.outcomes.size());
  f.value("count", count);
  if (count < 0) f.fail("field 'count' is negative");
  t.outcomes.resize(static_cast<size_t>(count));
  checkpoints.resize(static_cast<size_t>(count));
  for (int32_t i = 0; i < count; ++i)
    outcome_fields(f, "o" + std::to_string(i) + ".", spec, t.outcomes[i], checkpoints[i]);
  f.value("save_s", t.save_s);
  f.value("attempts", t.attempts);
}

std::string encode_outcomes(const EnvSpec& spec, CandidateTraining t,
                            const std::vector<TrainCandidate>& mine) {
  std::vector<std::string> checkpoints;
  for (size_t i = 0; i < t.outcomes.size(); ++i)
    checkpoints.push_back(t.outcomes[i].ok ? read_file(mine[i].checkpoint) : "");
  CheckpointWriter w;
  CheckpointFields f(w);
  outcomes_fields(f, spec, t, checkpoints);
  return w.bytes();
}

// Reads rank `rank`'s outcomes into `out` (at the candidates' indices `indices`), writing each
// trained checkpoint to its candidate's path.
void decode_outcomes(const std::string& bytes, int rank, const EnvSpec& spec,
                     const std::vector<TrainCandidate>& candidates, const std::vector<int>& indices,
                     CandidateTraining& out) {
  CheckpointReader r("results of rank " + std::to_string(rank), bytes);
  CheckpointFields f(r);
  CandidateTraining t;
  std::vector<std::string> checkpoints;
  outcomes_fields(f, spec, t, checkpoints);
  if (t.outcomes.size() != indices.size())
    f.fail(std::to_string(t.outcomes.size()) + " outcomes for " + std::to_string(indices.size()) +
           " candidates");
  for (size_t i = 0; i < indices.size(); ++i) {
    for (GroupMetrics& m : t.outcomes[i].rows) m.group = 0;
    if (t.outcomes[i].ok) write_file_atomic(candidates[indices[i]].checkpoint, checkpoints[i]);
    out.outcomes[indices[i]] = std::move(t.outcomes[i]);
  }
  out.save_s += t.save_s;
  out.attempts += t.attempts - 1;
}

std::string encode_job(const std::vector<TrainCandidate>& candidates,
                       const CandidateTrainingOptions& options, const RunConfig& config,
                       bool target, int ranks_per_candidate) {
  TrainingJob job;
  job.ranks_per_candidate = ranks_per_candidate;
  job.config = run_config_json(config);
  job.target = target ? 1 : 0;
  job.init = options.init_checkpoint.empty() ? "" : read_file(options.init_checkpoint);
  const CurveSettings& c = options.curve;
  job.curve = {c.every, c.offset, c.rollouts.episodes, c.rollouts.horizon};
  job.curve_seed = c.rollouts.seed;
  for (const TrainCandidate& t : candidates) {
    if (t.reward_source.empty() && t.builtin_reward.empty())
      throw std::logic_error("train_candidates_across_ranks: candidate " + std::to_string(t.agent) +
                             " has no reward source");
    job.candidates.push_back(
        {t.agent, t.seed, t.reward_source, t.builtin_reward, t.goals.lo, t.goals.hi});
  }
  CheckpointWriter w;
  CheckpointFields f(w);
  job_fields(f, job);
  return w.bytes();
}

}  // namespace

std::vector<int> candidate_split(int candidates, int ranks, int rank) {
  std::vector<int> out;
  const int lo = static_cast<int>(static_cast<int64_t>(rank) * candidates / ranks);
  const int hi = static_cast<int>(static_cast<int64_t>(rank + 1) * candidates / ranks);
  for (int i = lo; i < hi; ++i) out.push_back(i);
  return out;
}

int choose_ranks_per_candidate(int requested, int ranks, int candidates, int shards) {
  if (requested > 0) {
    if (ranks % requested != 0)
      throw std::invalid_argument("--ranks-per-candidate " + std::to_string(requested) +
                                  " does not divide the job's " + std::to_string(ranks) + " ranks");
    if (shards % requested != 0)
      throw std::invalid_argument("--ranks-per-candidate " + std::to_string(requested) +
                                  " does not divide the run's " + std::to_string(shards) +
                                  " shards (--shards, config.json \"shards\")");
    return requested;
  }
  for (int p = std::max(1, ranks / std::max(1, candidates)); p > 1; --p)
    if (ranks % p == 0 && shards % p == 0) return p;
  return 1;
}

std::vector<int> group_candidates(int candidates, int ranks, int ranks_per_candidate, int rank) {
  return candidate_split(candidates, ranks / ranks_per_candidate, rank / ranks_per_candidate);
}

CandidateTraining train_candidates_across_ranks(const EnvSpec& spec, ThreadPool& pool,
                                                const std::vector<TrainCandidate>& candidates,
                                                const CandidateTrainingOptions& options,
                                                const RunConfig& config, bool target,
                                                int ranks_per_candidate,
                                                const TrainingCallbacks& callbacks) {
  const int ranks = cluster_world_size();
  if (ranks == 1) return train_candidates(spec, pool, candidates, options, callbacks);
  const int per = ranks_per_candidate, count = static_cast<int>(candidates.size());
  const auto t0 = std::chrono::steady_clock::now();
  std::string job = encode_job(candidates, options, config, target, per);
  broadcast(job);
  const std::vector<int> mine = group_candidates(count, ranks, per, 0);
  CandidateTraining out;
  for (const TrainCandidate& c : candidates) {
    CandidateOutcome o;
    o.agent = c.agent;
    out.outcomes.push_back(std::move(o));
  }
  {
    ClusterGroupScope group(per);  // rank 0's group trains its candidates together
    if (!mine.empty()) {
      std::vector<TrainCandidate> local;
      for (int i : mine) local.push_back(candidates[i]);
      TrainingCallbacks mapped;
      if (callbacks.on_report)
        mapped.on_report = [&](int index, const GroupMetrics& m) {
          callbacks.on_report(mine[index], m);
        };
      mapped.on_restart = callbacks.on_restart;
      CandidateTraining t = train_candidates(spec, pool, local, options, mapped);
      for (size_t j = 0; j < mine.size(); ++j) out.outcomes[mine[j]] = std::move(t.outcomes[j]);
      out.setup_s = t.setup_s, out.save_s = t.save_s, out.curve_s = t.curve_s;
      out.time = t.time;
      out.attempts = t.attempts;
    }
  }
  // Each group's first rank sends its group's outcomes; the others send nothing.
  const std::vector<std::string> results = gather("");
  for (int r = per; r < ranks; r += per)
    decode_outcomes(results[r], r, spec, candidates, group_candidates(count, ranks, per, r), out);
  out.train_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() -
                out.setup_s - out.save_s;
  return out;
}

void serve_training_jobs(ThreadPool& pool) {
  for (;;) {
    std::string bytes;
    broadcast(bytes);
    CheckpointReader r("training job from rank 0", bytes);
    CheckpointFields f(r);
    TrainingJob job;
    job_fields(f, job);
    if (job.kind == "end") return;
    const RunConfig config = parse_run_config(job.config, "rank 0's config.json");
    const EnvSpec& spec = find_env_spec(config.env);
    ScratchFile init(job.init);
    CandidateTrainingOptions options =
        subtask_training_options(config, job.target != 0, job.init.empty() ? "" : init.path);
    options.curve.every = job.curve[0];
    options.curve.offset = job.curve[1];
    options.curve.rollouts.episodes = static_cast<int>(job.curve[2]);
    options.curve.rollouts.horizon = static_cast<int>(job.curve[3]);
    options.curve.rollouts.seed = job.curve_seed;
    const int per = job.ranks_per_candidate;
    const std::vector<int> indices = group_candidates(
        static_cast<int>(job.candidates.size()), cluster_world_size(), per, cluster_world_rank());
    std::vector<RewardKernel> kernels;  // alive while training
    std::vector<std::unique_ptr<ScratchFile>> checkpoints;
    std::vector<TrainCandidate> mine;
    CompileOptions compile;
    compile.use_cache = false;  // no files on this rank
    for (int i : indices) {
      const JobCandidate& c = job.candidates[i];
      TrainCandidate t;
      t.agent = c.agent;
      t.seed = c.seed;
      t.builtin_reward = c.builtin;
      t.reward_source = c.source;
      if (!t.builtin_reward.empty()) {
        kernels.push_back(builtin_reward_kernel(t.builtin_reward));
      } else {
        CompileResult compiled = compile_reward(spec.schema, t.reward_source, compile);
        if (!compiled.ok)
          throw std::runtime_error("rank " + std::to_string(cluster_world_rank()) + ": candidate " +
                                   std::to_string(t.agent) +
                                   "'s reward does not compile here: " + compiled.diagnostics);
        kernels.push_back(compiled.kernel);
      }
      t.reward = kernels.back().fn();
      t.goals.lo = c.lo;
      t.goals.hi = c.hi;
      checkpoints.push_back(std::make_unique<ScratchFile>());
      t.checkpoint = checkpoints.back()->path;
      mine.push_back(std::move(t));
    }
    CandidateTraining trained;
    {
      ClusterGroupScope group(per);
      if (!mine.empty()) trained = train_candidates(spec, pool, mine, options);
    }
    // Only a group's first rank holds the checkpoints (a data-parallel save writes there).
    gather(cluster_world_rank() % per == 0 ? encode_outcomes(spec, std::move(trained), mine) : "");
  }
}

void end_training_jobs() {
  if (cluster_world_size() == 1 || cluster_world_rank() != 0) return;
  TrainingJob job;
  job.kind = "end";
  CheckpointWriter w;
  CheckpointFields f(w);
  job_fields(f, job);
  std::string bytes = w.bytes();
  broadcast(bytes);
}

}  // namespace curricullm
