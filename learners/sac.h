// SAC (Haarnoja et al. 2018) with Stable-Baselines3's defaults, optionally with HER.
//
// SB3 defaults (SacConfig::sb3()): actor and twin critics [256, 256] ReLU; actor outputs mean and
// log-std (clamped to [-20, 2]) of a tanh-squashed Gaussian; Q(s, a) on concat(obs, action);
// Adam lr 3e-4 for actor, critics and the entropy coefficient; batch 256; buffer 1e6;
// learning_starts 100 (uniform random actions before); tau 0.005 Polyak averaging of target
// critics every gradient step; gamma 0.99; automatic entropy (init coefficient 1.0, target
// entropy -action_dim); log-prob correction log(1 - tanh(u)^2 + 1e-6); no grad clipping.
// One gradient step follows SB3's order: actor sample on obs -> entropy-coefficient step ->
// target from target critics and a fresh next-action sample -> critic step -> actor step through
// the updated critics -> Polyak.
// UTD: `utd_ratio` gradient steps per env transition (fractions accumulate), so SB3 with n envs
// and train_freq 1 / gradient_steps 1 is utd_ratio = 1/n.
// Action range: the squashed Gaussian acts in [-1, 1] whatever EnvSpec::action_bound says (SB3
// rescales tanh to the env's finite Box; a bound above 1 is PPO's room for an unclipped Gaussian,
// as humanoid-velocity's 100, not a range SAC should spread its tanh over), so on such an env
// SAC's actions stay within [-1, 1].
// HER (`her`): the replay samples "future" goals with k = her_k (needs EnvSpec::goal).
// Observation normalisation is off by default (as SB3); when on, the replay stores raw obs and
// batches are normalised at sample time with the current statistics.
//
// Shards (data-parallel learning, SacConfig::shards = S > 1; the same scheme as PpoLearner's):
// the envs are S equal contiguous blocks, each with its own replay buffer (buffer_size / S
// transitions), its own Rng stream (exploration, sampling, noise; shard 0 keeps the learner's)
// and its batch_size / S samples of every gradient step. Crossing shards: the observation
// normaliser's batch moments, the entropy coefficient's mean log-prob, the critic and actor
// gradients (exact fixed-point sums, core/cluster.h) and the loss sums; every shard's update
// is then the same Adam step. A learner may hold all S shards or some of them, the others on
// other ranks (ShardPlacement): bitwise the same result for any split. S = 1 is the plain
// learner above.
//
// The `pendulum` preset (SacConfig::pendulum(), used by `bench learner --algo sac` and the
// pendulum test) is this project's choice for fast Pendulum-v1 solving: see sac.cpp.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/batch_env.h"
#include "core/cluster.h"
#include "learners/learner.h"
#include "learners/replay.h"

namespace curricullm {

struct SacConfig {
  std::vector<int> actor_hidden = {256, 256};
  std::vector<int> critic_hidden = {256, 256};
  Activation activation = Activation::kRelu;
  float learning_rate = 3e-4f;  // actor, critics and entropy coefficient
  int batch_size = 256;
  int64_t buffer_size = 1000000;
  int64_t learning_starts = 100;
  // A fine-tune (init_from): env steps of the loaded policy's own actions collected before the
  // updates start, in place of learning_starts' uniform random ones (into an empty replay
  // buffer, or the carried one with finetune_replay). 0: a fine-tune warms up as a fresh learner
  // does (with finetune_replay: its policy acts and the updates start at once).
  int64_t finetune_warmup = 0;
  // A fine-tune's learning rate for the actor, the critics and the entropy coefficient; 0: the
  // learning_rate (a fine-tune starts from a trained policy whose critic already fits its task).
  float finetune_learning_rate = 0.0f;
  // A fine-tune starts with the checkpoint's replay buffer instead of an empty one, every stored
  // reward recomputed by its own task code (the reward kernel of its envs' group) from the env
  // states kept with each transition; its policy acts from the first step and the updates start
  // after finetune_warmup env steps (0: at once). Every learner of such a run keeps those states
  // (C + 1 floats more per transition) so that its checkpoint can seed one; a checkpoint without
  // them is refused. Needs shards = 1 and no HER.
  bool finetune_replay = false;
  float tau = 0.005f;
  float gamma = 0.99f;
  float utd_ratio = 1.0f;
  int target_update_interval = 1;
  float init_ent_coef = 1.0f;
  bool auto_entropy = true;
  float target_entropy = 0.0f;      // used when !auto_target_entropy
  bool auto_target_entropy = true;  // -action_dim
  bool normalize_obs = false;
  bool her = false;
  int her_k = 4;
  int shards = 1;  // data-parallel shards (see the header comment); batch_size must split
  // bfloat16 matrix products (AMX or AVX512-BF16, Mlp::set_bf16) for the actor and both critics
  // (and the target critics), in acting and in every gradient step; refused where the CPU has
  // neither.
  bool bf16 = false;

  static SacConfig sb3() { return SacConfig{}; }
  static SacConfig pendulum();
  static SacConfig robotics();
  // "sb3" or "pendulum"; throws std::invalid_argument otherwise.
  static SacConfig preset(const std::string& name);
};

// Squashed Gaussian pieces on B samples (exposed for tests). `out` is the actor output
// (2A x B): rows [0, A) mean, [A, 2A) raw log-std; eps (A x B) standard normal noise. Writes
// u = mean + std * eps (pre-tanh), a = tanh(u) and log_prob (B) with the tanh correction.
void squashed_gaussian(int action_dim, int batch, const float* out, const float* eps, float* u,
                       float* a, float* log_prob);
// Gradient of sum_j (alpha * log_prob_j * w_log_prob) + dL/da_j . a_j w.r.t. the actor output,
// given dL/da (A x B, already weighted): writes d_out (2A x B).
void squashed_gaussian_backward(int action_dim, int batch, const float* out, const float* eps,
                                const float* a, const float* d_action, float d_log_prob,
                                float* d_out);
// Soft TD target y = r + (1 - terminated) gamma (min(q1, q2) - alpha log_prob_next).
void sac_target(int batch, const float* rewards, const float* terminated, const float* q1,
                const float* q2, const float* next_log_prob, float alpha, float gamma, float* y);

// Sets one SacConfig field from "name=value" (a command line's --sac; learners/config_options.h
// gives the parsing and the error texts, e.g. "--sac 'tau=x': 'x' is not a number"). Applied
// after the preset, so it overrides the preset's value.
void set_sac_option(SacConfig& config, const std::string& assignment);
// The names set_sac_option knows, in SacConfig's order.
std::vector<std::string> sac_option_names();
// Throws std::invalid_argument naming the first field out of its range ("SAC: tau must be in
// (0, 1], got 2"); SacLearner checks its config with it, and `run` before it starts.
void check_sac_config(const SacConfig& config);

class SacLearner : public Learner {
 public:
  // `pool` (optional) runs the two critics' forward and backward passes of a gradient step as two
  // tasks; each critic's arithmetic is the same either way, so results do not depend on it.
  SacLearner(const EnvSpec& spec, int begin, int end, const SacConfig& config, uint64_t seed,
             int group, ThreadPool* pool = nullptr, const ShardPlacement& placement = {});
  ~SacLearner() override;

  Algo algo() const override { return Algo::kSac; }
  void act(const BatchEnv& batch, float* actions) override;
  void observe(const BatchEnv& batch) override;
  bool update_due() const override;
  void update() override;
  const std::vector<std::string>& loss_names() const override;
  const std::vector<double>& losses() const override { return losses_; }
  double last_update_flops() const override { return last_flops_; }
  double last_update_samples() const override { return last_samples_; }
  int data_parallel_ranks() const override { return layout_.collective ? cluster_size() : 1; }
  Policy policy() const override;
  void save(const std::string& path) const override;
  void load(const std::string& path) override;
  void init_from(const std::string& path) override;

  // One gradient step on a batch sampled from the replay buffer.
  void gradient_step();
  double gradient_step_flops() const;
  const SacConfig& config() const { return config_; }
  float ent_coef() const;
  const ReplayBuffer& replay() const { return replay_; }
  ReplayBuffer& replay() { return replay_; }
  const FloatBuffer& actor_params() const { return actor_params_; }
  const FloatBuffer& critic_params() const { return critic_params_; }
  const FloatBuffer& target_params() const { return target_params_; }
  int64_t gradient_steps() const { return gradient_steps_; }
  const AdamState& actor_adam() const { return actor_adam_; }
  const AdamState& critic_adam() const { return critic_adam_; }
  const AdamState& alpha_adam() const { return alpha_adam_; }

 private:
  void sample_batch();
  struct Shard;
  Rng& shard_rng(int local);
  void act_block(const float* obs, int count, Rng& rng, ReplayBuffer& replay, float* out);
  void observe_block(const BatchEnv& batch, int first, int count, ReplayBuffer& replay,
                     uint8_t* done);
  bool her_ready();
  void gradient_step_sharded();
  double entropy_step(double mean);
  double actor_loss_terms(int count, const float* logp, float alpha);
  void action_gradients(int count);
  void finish_gradient_step(double critic_loss, double actor_loss, float alpha, double ent_loss);
  void persist_shards(CheckpointFields& f);
  // Every field of a checkpoint after its header and policy, in file order, for save and load
  // (CheckpointFields). Without `exact_resume`, what a fine-tune carries (init_from).
  void checkpoint_fields(CheckpointFields& f, bool exact_resume);

  const EnvSpec& spec_;
  SacConfig config_;
  ThreadPool* pool_;
  int obs_dim_, action_dim_;
  float target_entropy_;
  Mlp actor_, critic_;  // critic_ is one Q net; the block holds Q1 then Q2
  size_t q_params_;
  FloatBuffer actor_params_, critic_params_, target_params_;
  FloatBuffer actor_grads_, critic_grads_;
  AdamState actor_adam_, critic_adam_, alpha_adam_;
  float log_alpha_;
  ObsNormalizer normalizer_;
  Rng rng_;
  ReplayBuffer replay_;
  HerRelabelling her_;  // when config_.her
  double update_credit_ = 0;
  int64_t gradient_steps_ = 0;
  // scratch (B = batch_size, n = num_envs)
  SampledBatch batch_;
  MlpWorkspace actor_ws_, actor_next_ws_, q_ws_[2], act_ws_;
  FloatBuffer q_in_, q_in_next_, q_in_pi_;  // ((O + A) x B)
  FloatBuffer eps_, eps_next_, u_, a_pi_, u_next_, a_next_, logp_, logp_next_;
  FloatBuffer y_, dq_[2], d_action_, d_out_, dx_[2], q1_, q2_;
  FloatBuffer act_in_, act_eps_, act_u_, act_a_, act_logp_;
  std::vector<uint8_t> done_;
  std::vector<double> losses_;
  std::vector<double> loss_sums_;
  double last_flops_ = 0, last_samples_ = 0;
  // shards (see the header comment); empty when S = 1
  ShardLayout layout_;
  std::vector<std::unique_ptr<Shard>> shards_;
  ShardedMoments moments_;
  std::vector<double> shard_values_, shard_gathered_;
  std::vector<int64_t> fixed_actor_, fixed_critic_;
  FloatBuffer shard_grads_;
  bool her_ready_ = false;
  // init_from was called; kept in exact checkpoints ("sac.fine_tune") so that a resumed fine-tune
  // goes on with its warm-up and learning rate.
  bool fine_tuned_ = false;
  bool policy_warmup() const {
    return fine_tuned_ && (config_.finetune_warmup > 0 || config_.finetune_replay);
  }
  // init_from carried a replay whose rewards are its old task code's: the first observe
  // recomputes them with the batch's reward kernel for this learner's envs.
  bool relabel_pending_ = false;
  float learning_rate() const {
    return fine_tuned_ && config_.finetune_learning_rate > 0 ? config_.finetune_learning_rate
                                                             : config_.learning_rate;
  }
  // Env steps before the updates start, and whether the actions are still uniform random.
  int64_t warmup_steps() const {
    return policy_warmup() ? config_.finetune_warmup : config_.learning_starts;
  }
  bool random_actions() const { return !policy_warmup() && env_steps_ < config_.learning_starts; }
};

}  // namespace curricullm
