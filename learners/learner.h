// Learner: the interface every RL algorithm here implements (PpoLearner, SacLearner), and the
// Policy used for evaluation (its mean action, or sampled: PolicyRunner::sample) and
// fine-tuning.
//
// A learner owns one contiguous range [begin, end) of a BatchEnv's envs (one env group of the
// CurricuLLM loop): it reads those rows of obs / reward / terminated / truncated / final_obs and
// writes those rows of the shared (N x A) action buffer. A driver (GroupTrainer) runs, per batch
// step: act() of every learner (in parallel), one BatchEnv::step, observe() of every learner,
// then update() of every learner whose update_due() (in parallel). Learners never step the batch.
//
// Determinism: a learner draws only from its own Rng (seed, kLearnerStreamBase + group index),
// and every reduction runs in a fixed order over a fixed decomposition (never the thread count),
// so results are bitwise identical for any number of threads.
// Allocation: act(), observe() and update() allocate nothing after construction.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/batch_env.h"
#include "learners/algo.h"
#include "learners/checkpoint.h"
#include "learners/mlp.h"

namespace curricullm {

// Rng stream ids of learners start here (env streams are 0 .. num_envs - 1).
constexpr uint64_t kLearnerStreamBase = 1ull << 40;

// SAC's log-std clamp (SB3's LOG_STD_MIN / LOG_STD_MAX), in acting, updates and sampled
// evaluation.
constexpr float kSacLogStdMin = -20.0f, kSacLogStdMax = 2.0f;

// A policy: normaliser + actor network + how its output becomes an action.
//   Algo::kPpo: action = output (the Gaussian mean), rows 0..A-1; sampled: mean + exp(log_std) z
//   Algo::kSac: action = tanh(output rows 0..A-1) (the squashed Gaussian's mean); sampled:
//               tanh(mean + exp(clamp(output rows A..2A-1, -20, 2)) z), as SAC acts
// (z ~ N(0, 1) per action dimension).
struct Policy {
  Algo algo = Algo::kPpo;
  std::string env;  // EnvSpec::name it was trained on
  int obs_dim = 0, action_dim = 0;
  Mlp actor;
  FloatBuffer params;  // actor.num_params()
  ObsNormalizer normalizer;
  // PPO: the state-independent log-std (A), field "policy.log_std"; a learner file written
  // before that field existed gives the last A values of its "ppo.params" instead, a PPO file
  // with neither (a bare policy file) acts by its mean only. SAC: empty (the actor's output
  // holds it).
  FloatBuffer log_std;
  bool can_sample() const { return algo == Algo::kSac || !log_std.empty(); }

  void save(CheckpointWriter& w) const;  // fields "policy.*"
  // Reads the "policy.*" fields of a learner checkpoint.
  static Policy load(const CheckpointReader& r);
};
// Why a policy that cannot sample (!Policy::can_sample()) is refused a sampled evaluation.
constexpr const char* kPolicyCannotSample =
    "this PPO policy holds no log-std (its file has no policy.log_std, nor a ppo.params that "
    "holds its actor): it acts by its mean only, so it cannot be evaluated with sampled actions";
// Reads the policy (and its normaliser) from a learner checkpoint file.
Policy load_policy(const std::string& path);
// A learner's current policy for `spec`: a copy of the actor's first actor.num_params()
// parameters from `params`, of the normaliser and (PPO) of the action_dim log-stds at log_std.
Policy make_policy(Algo algo, const EnvSpec& spec, const Mlp& actor, const float* params,
                   const ObsNormalizer& normalizer, const float* log_std = nullptr);

// Runs a Policy on batches of observations; owns the scratch (one forward per call).
class PolicyRunner {
 public:
  PolicyRunner(const Policy& policy, int max_batch);
  // obs: n rows of obs_dim floats, `stride` floats apart; writes n rows of action_dim floats.
  void act(const float* obs, int n, int stride, float* actions);
  // The same with actions sampled from the policy's distribution, row j's noise from rngs[j]
  // (action_dim normal draws per row, in action order). Throws std::invalid_argument when the
  // policy cannot sample (Policy::can_sample).
  void sample(const float* obs, int n, int stride, Rng* rngs, float* actions);

 private:
  void run(const float* obs, int n, int stride, Rng* rngs, float* actions);  // rngs null: mean

  const Policy& policy_;
  MlpWorkspace ws_;
  FloatBuffer input_;
};

// Rng stream ids of sampled evaluation actions: the i-th env of each group of an evaluation batch
// draws its action noise from Rng(noise_seed, kEvalNoiseStreamBase + i), apart from every env
// and learner stream, so that groups (candidates) meet the same noise as they meet the same
// starts.
constexpr uint64_t kEvalNoiseStreamBase = 1ull << 41;

// Evaluation rollouts: deterministic (mean actions) unless `sample_actions`.
struct EvalOptions {
  int episodes_per_env = 1;     // completed episodes to record per env
  int max_steps = 0;            // > 0: stop after this many batch steps, recording unfinished
                                // episodes (>= 1 step) with their partial return and metrics
  bool sample_actions = false;  // actions drawn from the policy (SB3's deterministic=False)
  uint64_t noise_seed = 0;      // their noise: see kEvalNoiseStreamBase
};
struct EvalResult {
  std::vector<EpisodeRecord> episodes;
  std::vector<float> metrics;  // (episodes x M), M = EnvSpec::metric_names.size()
  double mean_return = 0, mean_length = 0, success_rate = 0;
  std::vector<double> mean_metrics;  // (M)
};
// Resets the batch, then runs group g's envs with policies[g] (one per group of the batch) until
// every env has recorded its episodes (or max_steps). `on_step`, if given, sees the batch after
// every step (e.g. to gather trajectory statistics). Results are per group, episodes in the
// order they finished (env index breaks ties): deterministic for any thread count. Use a batch
// of its own (evaluation resets it), e.g. the curriculum's K candidates as K groups.
std::vector<EvalResult> evaluate_policies(
    BatchEnv& batch, std::span<const Policy* const> policies, const EvalOptions& options,
    const std::function<void(const BatchEnv&)>& on_step = nullptr);
// One policy on every group; the groups' episodes pooled.
EvalResult evaluate_policy(BatchEnv& batch, const Policy& policy, const EvalOptions& options);

// Which of a data-parallel learner's S shards (PpoConfig::shards, SacConfig::shards) this
// learner holds; the others are on other ranks of the job (core/cluster.h), in rank order: rank
// r holds shards [r * S / R, (r + 1) * S / R).
struct ShardPlacement {
  int first_shard = 0;
  int local_shards = 0;  // 0: all S shards (one process)
};

// This rank's part of a data-parallel learner of `num_envs` envs in `shards` shards (0: one per
// rank) over the job's ranks (core/cluster.h): rank r steps envs [r N / R, (r + 1) N / R) on
// their own streams (env_stream_states) and holds shards [r S / R, (r + 1) S / R). One rank:
// everything. The one place that splits a learner over ranks (`train`, `run`'s candidates).
struct RankShare {
  int ranks = 1, shards = 1;
  int envs = 0;              // this rank's envs
  uint64_t first_env = 0;    // their first index in the whole batch
  ShardPlacement placement;  // this rank's shards
};
// Throws std::invalid_argument "<who>: --shards 3 does not split over 2 ranks (give a multiple
// of the rank count)" or "<who>: --num-envs 30 does not split into 4 equal shards".
RankShare rank_share(const std::string& who, int shards, int num_envs);

// The shard layout of a data-parallel learner (see PpoLearner's header comment for what is
// per shard and what crosses shards).
struct ShardLayout {
  int shards = 1, first = 0, local = 1;  // S shards; this learner holds [first, first + local)
  int shard_envs = 0;                    // envs per shard
  bool collective = false;               // some shards are on other ranks
  int64_t total_envs() const { return static_cast<int64_t>(shard_envs) * shards; }
};
// Checks the placement against `shards` and the learner's `num_envs` (throws
// std::invalid_argument "<who>: 30 envs do not split into 4 equal shards", "<who>: shards must
// be 1 to 256 (got 300)", ...).
ShardLayout make_shard_layout(const std::string& who, int shards, const ShardPlacement& placement,
                              int num_envs);
// The Rng states of `count` envs that draw from Rng(seed, first_env + j) (BatchEnv's default
// is first_env 0): a block of a larger batch keeps its envs' streams wherever it runs.
std::vector<RngState> env_stream_states(uint64_t seed, uint64_t first_env, int count);
// Rng stream of shard g of learner group `group` (shard 0 keeps the learner's own stream).
uint64_t shard_stream(int group, int g);
// `mine` (the local shards' values, equal counts) of every rank in shard order: `mine` itself
// when no shard is elsewhere, else gathered into `all`.
const std::vector<double>& gather_shards(const ShardLayout& layout, const std::vector<double>& mine,
                                         std::vector<double>& all);
// The observation normaliser's update from the S shards' batches of one step: each shard's
// moments, gathered and folded in shard order, then merged (buffers sized once).
struct ShardedMoments {
  std::vector<double> mine, all;
  ObsNormalizer batch;
  void init(int obs_dim, int local_shards);
};
void update_normalizer_sharded(ObsNormalizer& normalizer, const float* obs,
                               const ShardLayout& layout, ShardedMoments& scratch);
// Every local shard's bytes, gathered to rank 0 in shard order (its own when not collective);
// empty elsewhere.
std::vector<std::string> gather_shard_bytes(const ShardLayout& layout,
                                            const std::vector<std::string>& mine);
// Data-parallel ranks hold the same parameters: throws ClusterError naming the first rank whose
// blocks hash differently from rank 0's.
void check_ranks_agree(std::initializer_list<std::pair<const void*, size_t>> blocks);

class Learner {
 public:
  virtual ~Learner() = default;
  virtual Algo algo() const = 0;
  int begin() const { return begin_; }
  int end() const { return end_; }
  int num_envs() const { return end_ - begin_; }

  // Writes this learner's rows [begin, end) of the (N x A) action buffer from the batch's obs.
  virtual void act(const BatchEnv& batch, float* actions) = 0;
  // Records the step's results for its rows (call once after every BatchEnv::step).
  virtual void observe(const BatchEnv& batch) = 0;
  virtual bool update_due() const = 0;
  virtual void update() = 0;
  // Called after the driver resets the batch (episode boundaries everywhere).
  virtual void on_reset() {}

  // Loss values of the last update, named (fixed names per algorithm).
  virtual const std::vector<std::string>& loss_names() const = 0;
  virtual const std::vector<double>& losses() const = 0;
  // FLOPs executed by the last update() (GEMMs, elementwise work, optimiser).
  virtual double last_update_flops() const = 0;
  // Samples (transitions x passes) processed by the last update().
  virtual double last_update_samples() const = 0;

  // > 1: this learner is one part of a data-parallel learner spread over that many ranks
  // (core/cluster.h); its update and checkpoints are collective calls.
  virtual int data_parallel_ranks() const { return 1; }

  virtual Policy policy() const = 0;
  // Full state (networks, optimisers, normaliser, RNG, counters, replay): exact resume.
  virtual void save(const std::string& path) const = 0;
  virtual void load(const std::string& path) = 0;
  // Fine-tuning: networks, normaliser and optimiser state (Adam's moments and step; PPO's
  // adaptive learning rate; SAC's entropy coefficient) from another checkpoint of the same
  // algorithm and shapes, as rsl_rl's resume and SB3's load carry them; counters, RNG and
  // SAC's replay buffer start fresh (a new task).
  virtual void init_from(const std::string& path) = 0;

  int64_t env_steps() const { return env_steps_; }  // transitions seen (all its envs)
  int64_t updates() const { return updates_; }

 protected:
  Learner(int begin, int end) : begin_(begin), end_(end) {}
  int begin_, end_;
  int64_t env_steps_ = 0, updates_ = 0;
};

// Checks the fields every learner checkpoint starts with; throws CheckpointError naming the
// file ("policy.ckpt: holds a sac learner, expected ppo", "... trained on 'ant', not ...").
void check_learner_header(const CheckpointReader& r, Algo algo, const EnvSpec& spec);
void write_learner_header(CheckpointWriter& w, Algo algo, const EnvSpec& spec);
// A learner checkpoint file: the header, the policy ("policy.*", what evaluation and `eval`
// read), then the learner's own field list (`fields`, walked once to write). Loading checks
// the header and walks the same list to read.
// With `collective` (a data-parallel learner's ranks, core/cluster.h), every rank walks the
// fields (they may gather), only rank 0 writes the file, and loading reads it on rank 0 and
// broadcasts its bytes (other ranks open no files; a failure is the same error on every rank).
void save_learner_checkpoint(const std::string& path, Algo algo, const EnvSpec& spec,
                             const Policy& policy,
                             const std::function<void(CheckpointFields&)>& fields,
                             bool collective = false);
void load_learner_checkpoint(const std::string& path, Algo algo, const EnvSpec& spec,
                             const std::function<void(CheckpointFields&)>& fields,
                             bool collective = false);
// A checkpoint file's bytes on every rank (read by rank 0). Throws CheckpointError on every
// rank when rank 0 cannot read it.
std::string read_checkpoint_bytes_everywhere(const std::string& path);
// An Rng's state as four explicit integers (no struct padding in the file); loading fails on
// a state no Rng can have.
void persist(CheckpointFields& f, const std::string& name, Rng& rng);
// An Rng's state as the 4 words `persist` stores, and back (f.fail naming `name` when the words
// are not an Rng state): for fields that hold several streams (PPO's shard streams).
std::array<uint64_t, 4> rng_words(const Rng& rng);
Rng rng_from_words(const uint64_t* words, const CheckpointFields& f, const std::string& name);

}  // namespace curricullm
