#include "curriculum/scale_out.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <span>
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
// sized, checksummed fields.
template <class T>
void put_vector(CheckpointWriter& w, const std::string& name, const std::vector<T>& v) {
  w.put(name, std::span<const T>(v.data(), v.size()));
}
template <class T>
std::vector<T> get_vector(const CheckpointReader& r, const std::string& name) {
  std::vector<T> v(r.count<T>(name));
  r.get(name, std::span<T>(v));
  return v;
}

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

std::string encode_job(const std::vector<TrainCandidate>& candidates,
                       const CandidateTrainingOptions& options, const RunConfig& config,
                       bool target, int ranks_per_candidate) {
  CheckpointWriter w;
  w.put_string("kind", "train");
  w.put_value<int32_t>("ranks_per_candidate", ranks_per_candidate);
  w.put_string("config", run_config_json(config));
  w.put_value<uint8_t>("target", target ? 1 : 0);
  w.put_string("init", options.init_checkpoint.empty() ? "" : read_file(options.init_checkpoint));
  const CurveSettings& c = options.curve;
  put_vector<int64_t>(w, "curve", {c.every, c.offset, c.rollouts.episodes, c.rollouts.horizon});
  w.put_value<uint64_t>("curve.seed", c.rollouts.seed);
  w.put_value<int32_t>("count", static_cast<int32_t>(candidates.size()));
  for (size_t i = 0; i < candidates.size(); ++i) {
    const TrainCandidate& t = candidates[i];
    const std::string p = "c" + std::to_string(i) + ".";
    if (t.reward_source.empty() && t.builtin_reward.empty())
      throw std::logic_error("train_candidates_across_ranks: candidate " + std::to_string(t.agent) +
                             " has no reward source");
    w.put_value<int32_t>(p + "agent", t.agent);
    w.put_value<uint64_t>(p + "seed", t.seed);
    w.put_string(p + "source", t.reward_source);
    w.put_string(p + "builtin", t.builtin_reward);
    put_vector(w, p + "lo", t.goals.lo);
    put_vector(w, p + "hi", t.goals.hi);
  }
  return w.bytes();
}

// Row layout of an encoded GroupMetrics.
constexpr int kRowFixed = 13;

std::string encode_outcomes(const CandidateTraining& t, const std::vector<TrainCandidate>& mine) {
  CheckpointWriter w;
  w.put_value<int32_t>("count", static_cast<int32_t>(t.outcomes.size()));
  for (size_t i = 0; i < t.outcomes.size(); ++i) {
    const CandidateOutcome& o = t.outcomes[i];
    const std::string p = "o" + std::to_string(i) + ".";
    w.put_value<int32_t>(p + "agent", o.agent);
    w.put_value<uint8_t>(p + "ok", o.ok ? 1 : 0);
    w.put_string(p + "failure", o.failure);
    std::string losses;
    for (const std::string& l : o.losses) losses += l + "\n";
    w.put_string(p + "losses", losses);
    w.put_value<int64_t>(p + "env_steps", o.env_steps);
    std::vector<double> rows;
    for (const GroupMetrics& m : o.rows) {
      const TimeSplit& s = m.time;
      for (double v : {static_cast<double>(m.iteration), static_cast<double>(m.env_steps),
                       static_cast<double>(m.episodes), m.mean_return, m.mean_length,
                       m.success_rate, m.mean_step_reward, m.steps_per_s, s.physics, s.reward,
                       s.env_other, s.inference, s.update})
        rows.push_back(v);
      rows.insert(rows.end(), m.mean_metrics.begin(), m.mean_metrics.end());
      rows.insert(rows.end(), m.losses.begin(), m.losses.end());
    }
    put_vector(w, p + "rows", rows);
    put_vector(w, p + "row_times", o.row_times);
    std::vector<double> curve;
    for (const CurvePoint& c : o.curve) {
      for (double v : {static_cast<double>(c.step), c.success_rate, c.mean_return, c.mean_length})
        curve.push_back(v);
      curve.insert(curve.end(), c.metrics.begin(), c.metrics.end());
    }
    put_vector(w, p + "curve", curve);
    w.put_string(p + "ckpt", o.ok ? read_file(mine[i].checkpoint) : "");
  }
  put_vector<double>(w, "times",
                     {t.setup_s, t.train_s, t.save_s, t.curve_s, t.time.physics, t.time.reward,
                      t.time.env_other, t.time.inference, t.time.update});
  w.put_value<int32_t>("attempts", t.attempts);
  return w.bytes();
}

// Reads rank `rank`'s outcomes into `out` (at the candidates' indices `indices`), writing each
// trained checkpoint to its candidate's path.
void decode_outcomes(const std::string& bytes, int rank, const EnvSpec& spec,
                     const std::vector<TrainCandidate>& candidates, const std::vector<int>& indices,
                     CandidateTraining& out) {
  CheckpointReader r("results of rank " + std::to_string(rank), bytes);
  const int count = r.get_value<int32_t>("count");
  if (count != static_cast<int>(indices.size()))
    r.fail(std::to_string(count) + " outcomes for " + std::to_string(indices.size()) +
           " candidates");
  const size_t metrics = spec.metric_names.size();
  for (int i = 0; i < count; ++i) {
    const std::string p = "o" + std::to_string(i) + ".";
    CandidateOutcome& o = out.outcomes[indices[i]];
    o.agent = r.get_value<int32_t>(p + "agent");
    o.ok = r.get_value<uint8_t>(p + "ok") != 0;
    o.failure = r.get_string(p + "failure");
    o.losses.clear();
    const std::string losses = r.get_string(p + "losses");
    for (size_t a = 0; a < losses.size();) {
      const size_t e = losses.find('\n', a);
      o.losses.push_back(losses.substr(a, e - a));
      a = e + 1;
    }
    o.env_steps = r.get_value<int64_t>(p + "env_steps");
    const std::vector<double> rows = get_vector<double>(r, p + "rows");
    const size_t stride = kRowFixed + metrics + o.losses.size();
    if (rows.size() % stride != 0) r.fail("field '" + p + "rows' is not whole rows");
    o.rows.clear();
    for (size_t a = 0; a < rows.size(); a += stride) {
      const double* v = rows.data() + a;
      GroupMetrics m;
      m.group = 0;
      m.iteration = static_cast<int64_t>(v[0]);
      m.env_steps = static_cast<int64_t>(v[1]);
      m.episodes = static_cast<int>(v[2]);
      m.mean_return = v[3], m.mean_length = v[4], m.success_rate = v[5];
      m.mean_step_reward = v[6], m.steps_per_s = v[7];
      m.time = TimeSplit{v[8], v[9], v[10], v[11], v[12]};
      m.metric_names = spec.metric_names;
      m.mean_metrics.assign(v + kRowFixed, v + kRowFixed + metrics);
      m.losses.assign(v + kRowFixed + metrics, v + stride);
      o.rows.push_back(std::move(m));
    }
    o.row_times = get_vector<double>(r, p + "row_times");
    const std::vector<double> curve = get_vector<double>(r, p + "curve");
    const size_t cstride = 4 + metrics;
    if (curve.size() % cstride != 0) r.fail("field '" + p + "curve' is not whole points");
    o.curve.clear();
    for (size_t a = 0; a < curve.size(); a += cstride) {
      const double* v = curve.data() + a;
      o.curve.push_back(
          {static_cast<int64_t>(v[0]), v[1], v[2], v[3], std::vector<double>(v + 4, v + cstride)});
    }
    if (o.ok) write_file_atomic(candidates[indices[i]].checkpoint, r.get_string(p + "ckpt"));
  }
  const std::vector<double> times = get_vector<double>(r, "times");
  if (times.size() != 9) r.fail("field 'times' has " + std::to_string(times.size()) + " values");
  out.save_s += times[2];
  out.attempts += r.get_value<int32_t>("attempts") - 1;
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
    std::string job;
    broadcast(job);
    CheckpointReader r("training job from rank 0", job);
    if (r.get_string("kind") == "end") return;
    const RunConfig config = parse_run_config(r.get_string("config"), "rank 0's config.json");
    const EnvSpec& spec = find_env_spec(config.env);
    ScratchFile init(r.get_string("init"));
    const bool has_init = !r.get_string("init").empty();
    CandidateTrainingOptions options = subtask_training_options(
        config, r.get_value<uint8_t>("target") != 0, has_init ? init.path : "");
    const std::vector<int64_t> curve = get_vector<int64_t>(r, "curve");
    if (curve.size() != 4) r.fail("field 'curve' has " + std::to_string(curve.size()) + " values");
    options.curve.every = curve[0];
    options.curve.offset = curve[1];
    options.curve.rollouts.episodes = static_cast<int>(curve[2]);
    options.curve.rollouts.horizon = static_cast<int>(curve[3]);
    options.curve.rollouts.seed = r.get_value<uint64_t>("curve.seed");
    const int count = r.get_value<int32_t>("count");
    const int per = r.get_value<int32_t>("ranks_per_candidate");
    const std::vector<int> indices =
        group_candidates(count, cluster_world_size(), per, cluster_world_rank());
    std::vector<RewardKernel> kernels;  // alive while training
    std::vector<std::unique_ptr<ScratchFile>> checkpoints;
    std::vector<TrainCandidate> mine;
    CompileOptions compile;
    compile.use_cache = false;  // no files on this rank
    for (int i : indices) {
      const std::string p = "c" + std::to_string(i) + ".";
      TrainCandidate t;
      t.agent = r.get_value<int32_t>(p + "agent");
      t.seed = r.get_value<uint64_t>(p + "seed");
      t.builtin_reward = r.get_string(p + "builtin");
      t.reward_source = r.get_string(p + "source");
      if (!t.builtin_reward.empty()) {
        kernels.push_back(builtin_reward_kernel(t.builtin_reward));
      } else {
        CompileResult c = compile_reward(spec.schema, t.reward_source, compile);
        if (!c.ok)
          throw std::runtime_error("rank " + std::to_string(cluster_world_rank()) + ": candidate " +
                                   std::to_string(t.agent) +
                                   "'s reward does not compile here: " + c.diagnostics);
        kernels.push_back(c.kernel);
      }
      t.reward = kernels.back().fn();
      t.goals.lo = get_vector<float>(r, p + "lo");
      t.goals.hi = get_vector<float>(r, p + "hi");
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
    gather(cluster_world_rank() % per == 0 ? encode_outcomes(trained, mine) : "");
  }
}

void end_training_jobs() {
  if (cluster_world_size() == 1 || cluster_world_rank() != 0) return;
  CheckpointWriter w;
  w.put_string("kind", "end");
  std::string job = w.bytes();
  broadcast(job);
}

}  // namespace curricullm
