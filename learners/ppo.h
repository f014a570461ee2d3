// PPO (rsl_rl's recipe, as used by legged_gym / Isaac Lab and the CurricuLLM humanoid runs).
//
// Defaults are the humanoid recipe of METHOD.md: actor and critic [128, 128, 128] ELU, Gaussian
// policy with a state-independent log-std (initial std 1.0), 24 steps per env per rollout,
// clip 0.2, clipped value loss, value coef 1.0, entropy coef 0.005, 5 epochs x 4 minibatches,
// Adam lr 1e-3 with rsl_rl's adaptive-KL schedule (desired KL 0.01: lr / 1.5 above 2x, x 1.5
// below 0.5x, within [1e-5, 1e-2]), gamma 0.99, lambda 0.95, global grad-norm clip 1.0, one Adam
// over actor + critic + log-std, advantages normalised over the rollout.
// Choices where rsl_rl differs or is silent (written down here): observations go through a
// running normaliser (on by default; stats frozen during an update); on a timeout the reward
// gets gamma * V(final obs) (rsl_rl uses V of the step's own obs); actions are stored unclamped
// (the batch clamps to the env's action_bound), so log-probs are those of the sampled Gaussian.
//
// Rollout storage (S = T x n samples, sample s = t * n + i for env begin + i at step t; all
// column-major, one column per sample, written in place at act/observe time):
//   obs       (O x S)  normalised observation the action was taken on
//   actions   (A x S)  sampled action (unclamped)
//   mu        (A x S)  policy mean
//   logp      (S)      log-prob of the action under the rollout policy
//   values    (S)      critic value
//   rewards   (S)      reward (+ gamma V(final obs) on timeouts)
//   dones     (S)      1 if the episode ended at this step (terminated or truncated)
//   advantages, returns (S)  GAE(gamma, lambda) and advantages + values
//   sigma     (A)      the rollout policy's std (state-independent)
//   inv_sigma (A)      1 / sigma
//
// Update parallelism: each minibatch is split into a fixed number of slices (PpoConfig::slices,
// never the thread count); each slice runs forward + backward on chunks of `chunk` samples into
// its own gradient block; blocks are summed in slice order, then clipped, then one Adam step.
//
// Shards (data-parallel learning, PpoConfig::shards = S > 1): the learner's envs are S equal
// contiguous blocks, each learned from as a rank of a data-parallel job would: its own noise
// and permutation stream (shard 0 keeps the learner's stream, shard g > 0 has
// kLearnerStreamBase + group + g << 32), its own forward/backward chunks and slices, its part
// (1/S) of every minibatch. What crosses shards: the observation normaliser's batch moments
// (gathered per step, folded in shard order), the advantages' mean and variance (the same), the
// minibatch gradient (summed in exact fixed point, core/cluster.h, so the order does not
// matter) and the loss sums (folded in shard order). A learner may hold all S shards (one
// process) or some of them, the rest on other MPI ranks (ShardPlacement): the result is bitwise
// the same for any split of the S shards over ranks and for any thread count. S = 1 is the
// plain learner above (float gradient sums, no fixed point).
#pragma once

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "core/batch_env.h"
#include "core/cluster.h"
#include "learners/learner.h"

namespace curricullm {

struct PpoConfig {
  std::vector<int> actor_hidden = {128, 128, 128};
  std::vector<int> critic_hidden = {128, 128, 128};
  Activation activation = Activation::kElu;
  float init_noise_std = 1.0f;
  int steps_per_env = 24;
  int epochs = 5;
  int minibatches = 4;
  float clip = 0.2f;
  bool clipped_value_loss = true;
  float value_coef = 1.0f;
  float entropy_coef = 0.005f;
  // rl_games' bounds loss: coef * sum_k (max(0, mu_k - b)^2 + max(0, -b - mu_k)^2) per sample,
  // b = the env's action_bound. The batch clamps actions to [-b, b], so a mean past the bound gives
  // the same action whatever the noise: no gradient can then shrink the noise and the policy
  // becomes bang-bang. The term pulls means back inside the action range (0 turns it off).
  float bounds_loss_coef = 0.01f;
  float learning_rate = 1e-3f;
  bool adaptive_lr = true;
  float desired_kl = 0.01f;
  float gamma = 0.99f;
  float lambda = 0.95f;
  float max_grad_norm = 1.0f;
  bool normalize_obs = true;
  bool bootstrap_timeouts = true;
  // Rewards are multiplied by this before they are stored (GAE, the critic's targets). Isaac
  // Lab's reward manager multiplies every term by step_dt (0.02 s for the humanoid); PPO's
  // clipped value loss moves a value at most `clip` per update, an absolute amount, so the
  // recipe depends on the rewards' scale, not only on their ratios.
  float reward_scale = 1.0f;
  // bfloat16 matrix products (AMX or AVX512-BF16, Mlp::set_bf16) for the actor and the critic, in
  // the rollout and in the update alike (so ratio 1 still holds on the rollout). Off: float32 Eigen
  // GEMMs.
  bool bf16 = false;
  int chunk = 512;  // samples per forward/backward call
  int slices = 8;   // parallel slices per minibatch (fixed: determinism)
  // Data-parallel shards (see the header comment): 1 = none. The envs must split evenly.
  int shards = 1;
};

// Sets one PpoConfig field from "name=value" (a command line's --ppo). The names are the
// fields' own (learning_rate, adaptive_lr, desired_kl, entropy_coef, clip, ...; bools take
// 0/1/true/false). Throws std::invalid_argument naming the option: "--ppo 'lr=1': unknown
// option 'lr' (known: ...)", "--ppo 'clip=x': 'x' is not a number".
void set_ppo_option(PpoConfig& config, const std::string& assignment);
// The names set_ppo_option knows, in PpoConfig's order.
std::vector<std::string> ppo_option_names();
// Throws std::invalid_argument naming the first field out of its range ("PPO: gamma must be in
// [0, 1], got 1.5"); PpoLearner checks its config with it, and `run` and `train` before they
// start.
void check_ppo_config(const PpoConfig& config);

// Loss terms on c samples (columns), the pieces the update differentiates (exposed for tests).
struct PpoLossInput {
  int action_dim = 0, count = 0;
  float action_bound = 1.0f;          // EnvSpec::action_bound (the bounds loss's edge)
  const float* mu = nullptr;          // (A x c) new policy mean
  const float* log_std = nullptr;     // (A)     new log-std
  const float* value = nullptr;       // (c)     new value
  const float* actions = nullptr;     // (A x c)
  const float* old_mu = nullptr;      // (A x c)
  const float* old_sigma = nullptr;   // (A)
  const float* old_logp = nullptr;    // (c)
  const float* old_value = nullptr;   // (c)
  const float* returns = nullptr;     // (c)
  const float* advantages = nullptr;  // (c)
};
struct PpoLossSums {  // sums over samples (divide by the minibatch size)
  double surrogate = 0, value = 0, kl = 0, clipped = 0, bounds = 0;
  double max_abs_log_ratio = 0;  // max over samples of |log pi_new(a) - log pi_old(a)|
  void add(const PpoLossSums& o) {
    surrogate += o.surrogate, value += o.value, kl += o.kl, clipped += o.clipped;
    bounds += o.bounds;
    max_abs_log_ratio = std::max(max_abs_log_ratio, o.max_abs_log_ratio);
  }
};
// log N(a; mu, diag(sigma^2)) from inv_sigma = 1 / sigma and sum(log sigma). The rollout (the
// old log-prob) and the loss (the new one) both call it, so identical policies give a ratio of
// exactly 1.
float gaussian_log_prob(const float* a, const float* mu, const float* inv_sigma, double log_std_sum,
                        int action_dim);
// Per sample: surrogate max(-A r, -A clip(r, 1 +- eps)), the bounds loss (PpoConfig::
// bounds_loss_coef), value loss max((V - R)^2,
// (V_old + clip(V - V_old, +-eps) - R)^2) (or (V - R)^2), KL(old || new) (rsl_rl's estimate
// without the 1e-5 inside its log, so that equal policies give 0). Writes the
// gradients of (surrogate + value_coef * value) * weight w.r.t. mu (A x c) and value (c), and adds
// those w.r.t. log_std into d_log_std (A).
void ppo_loss_terms(const PpoConfig& config, const PpoLossInput& in, float weight, float* d_mu,
                    float* d_value, float* d_log_std, PpoLossSums& sums);
// Entropy of the diagonal Gaussian: sum_j (log_std_j + 0.5 + 0.5 log(2 pi)).
double gaussian_entropy(const float* log_std, int action_dim);
// GAE over a rollout stored as above; `last_values` (n) are V of the obs after the last step.
void compute_gae(int steps, int n, float gamma, float lambda, const float* rewards,
                 const float* dones, const float* values, const float* last_values,
                 float* advantages, float* returns);

class PpoLearner : public Learner {
 public:
  // Learner over envs [begin, end) of batches of `spec`; `group` picks its Rng stream.
  PpoLearner(const EnvSpec& spec, int begin, int end, const PpoConfig& config, uint64_t seed,
             int group, ThreadPool& pool, const ShardPlacement& placement = {});
  ~PpoLearner() override;

  Algo algo() const override { return Algo::kPpo; }
  void act(const BatchEnv& batch, float* actions) override;
  void observe(const BatchEnv& batch) override;
  bool update_due() const override { return step_in_rollout_ == config_.steps_per_env; }
  void update() override;
  void on_reset() override {}
  const std::vector<std::string>& loss_names() const override;
  const std::vector<double>& losses() const override { return losses_; }
  double last_update_flops() const override { return last_flops_; }
  double last_update_samples() const override { return last_samples_; }
  int data_parallel_ranks() const override { return layout_.collective ? cluster_size() : 1; }
  Policy policy() const override;
  void save(const std::string& path) const override;
  void load(const std::string& path) override;
  void init_from(const std::string& path) override;

  const PpoConfig& config() const { return config_; }
  float learning_rate() const { return lr_; }
  const AdamState& adam() const { return adam_; }
  // The first minibatch of the last update (before any step of that update): its mean KL and
  // max |log ratio| between the network and the rollout's stored policy — both 0 exactly when
  // the stored rollout is consistent with the network that produced it.
  double first_minibatch_kl() const { return first_kl_; }
  double first_minibatch_max_abs_log_ratio() const { return first_max_log_ratio_; }
  const FloatBuffer& params() const { return params_; }
  FloatBuffer& params() { return params_; }
  const Mlp& actor() const { return actor_; }
  const Mlp& critic() const { return critic_; }
  size_t log_std_offset() const { return log_std_offset_; }
  const ObsNormalizer& normalizer() const { return normalizer_; }
  // Fills the rollout storage with synthetic data (benchmarks): random obs, rewards, dones.
  void fill_synthetic_rollout(uint64_t seed);

 private:
  struct Slice;
  void forward_rollout_step(int t);
  void update_minibatch(int b, int m);
  void minibatch_gradient(const uint32_t* indices, int m, float weight, PpoLossSums& sums);
  void combine_shards(int b, int m_shard, float weight, PpoLossSums& sums);
  int slice_count(int samples) const;
  void infer_slice(int s, int slices, int t, int env_begin, int env_end);
  void update_slice(int s, int slices, const uint32_t* indices, int m, float weight);
  void bootstrap_timeouts(const BatchEnv& batch);
  void update_normalizer(const float* obs);
  void normalize_advantages();
  void shuffle();
  Rng& shard_rng(int local) { return layout_.first + local == 0 ? rng_ : shard_rngs_[local]; }
  // Every shard's Rng state (4 integers each, shard order) on the root rank; loading picks this
  // learner's shards from it.
  void persist_shard_rngs(CheckpointFields& f);

  // Every field of a checkpoint after its header and policy, in file order, for save and load
  // (CheckpointFields). Without `exact_resume`, what a fine-tune carries (init_from).
  void checkpoint_fields(CheckpointFields& f, bool exact_resume);

  const EnvSpec& spec_;
  PpoConfig config_;
  ThreadPool& pool_;
  int obs_dim_, action_dim_;
  Mlp actor_, critic_;
  size_t critic_offset_, log_std_offset_, num_params_;
  FloatBuffer params_, grads_;
  AdamState adam_;
  float lr_;
  ObsNormalizer normalizer_;
  Rng rng_;
  // shards (see the header comment)
  ShardLayout layout_;
  std::vector<Rng> shard_rngs_;       // (local_shards); entry of global shard 0 unused (rng_)
  std::vector<int64_t> fixed_grads_;  // num_params + 1
  std::vector<double> shard_scratch_, shard_gathered_;  // per-shard values, gathered
  ShardedMoments moments_;
  // rollout storage (see the header comment)
  int step_in_rollout_ = 0;
  FloatBuffer obs_, actions_, mu_, logp_, values_, rewards_, dones_, advantages_, returns_;
  FloatBuffer sigma_, inv_sigma_, last_values_, noise_;
  FloatBuffer final_obs_;  // (O x n) normalised final obs of timed-out envs
  std::vector<int> timeout_envs_;
  std::vector<uint32_t> permutation_;
  std::vector<std::unique_ptr<Slice>> slices_;
  std::vector<double> losses_;
  double last_flops_ = 0, last_samples_ = 0;
  double first_kl_ = 0, first_max_log_ratio_ = 0;
  bool first_minibatch_ = false;
};

}  // namespace curricullm
