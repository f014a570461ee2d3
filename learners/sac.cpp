#include "learners/sac.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "learners/config_options.h"

namespace curricullm {

namespace {

// f(0) and f(1) (the two critics), as two tasks of the pool when it has > 1 thread. A template,
// not a std::function, so that the call allocates nothing.
template <class F>
void for_both_critics(ThreadPool* pool, F&& f) {
  if (!pool || pool->threads() < 2) {
    f(0);
    f(1);
    return;
  }
  pool->parallel_for(2, 1, [&f](int64_t b, int64_t e) {
    for (int64_t q = b; q < e; ++q) f(static_cast<int>(q));
  });
}

constexpr float kSquashEps = 1e-6f;
constexpr float kHalfLog2Pi = 0.91893853320467274f;

std::vector<int> with_ends(int in, const std::vector<int>& hidden, int out) {
  std::vector<int> s{in};
  s.insert(s.end(), hidden.begin(), hidden.end());
  s.push_back(out);
  return s;
}

// Columns [obs_j ; action_j] of the critic input ((O + A) x B).
void concat_columns(int o, int a, int b, const float* obs, const float* act, float* out) {
  for (int j = 0; j < b; ++j) {
    float* col = out + static_cast<size_t>(j) * (o + a);
    std::copy_n(obs + static_cast<size_t>(j) * o, o, col);
    std::copy_n(act + static_cast<size_t>(j) * a, a, col + o);
  }
}

}  // namespace

// The pendulum preset, chosen for wall-clock time to solve Pendulum-v1 on one core (measured
// with `curricullm bench learner --algo sac`, seeds 1-6): actor and critics [32, 32] ReLU,
// batch 64, lr 2e-3, UTD 1, 100 warm-up steps (uniform random actions), buffer 1e5, otherwise
// SB3's defaults. [64, 64] / batch 100 / lr 1e-3 (RLtools' sizes) also solves at ~4000 steps
// but costs about twice the time per gradient step.
SacConfig SacConfig::pendulum() {
  SacConfig c;
  c.actor_hidden = {32, 32};
  c.critic_hidden = {32, 32};
  c.learning_rate = 2e-3f;
  c.batch_size = 64;
  c.learning_starts = 100;
  c.buffer_size = 100000;
  c.utd_ratio = 1.0f;
  return c;
}

// Goal-reaching robotics tasks (Fetch, AntMaze), with or without HER: the settings that DDPG+HER
// and RL Baselines3 Zoo tune for the Fetch tasks (gamma 0.95 for their 50-step episodes, tau
// 0.05, lr 1e-3, observation normalisation), [128, 128] networks, batch 256 and 1 gradient step
// per 4 env transitions (SB3's default with 16 envs is 1 per 16). Measured on fetch-push with
// HER, seed 1, 16 envs: training success 0.94 at 162k env steps with [128, 128] (0.94 at 127k
// with [256, 256], at a third of the speed: 340 vs 1000 env steps/s on one core); SB3's
// defaults reach 0.11 at 1M.
SacConfig SacConfig::robotics() {
  SacConfig c;
  c.actor_hidden = c.critic_hidden = {128, 128};
  c.learning_rate = 1e-3f;
  c.gamma = 0.95f;
  c.tau = 0.05f;
  c.learning_starts = 1000;
  c.normalize_obs = true;
  c.utd_ratio = 0.25f;
  return c;
}

SacConfig SacConfig::preset(const std::string& name) {
  if (name == "sb3") return sb3();
  if (name == "pendulum") return pendulum();
  if (name == "robotics") return robotics();
  throw std::invalid_argument("unknown SAC preset '" + name + "' (known: sb3, pendulum, robotics)");
}

namespace {

// With each field's valid range (check_sac_config).
const std::vector<ConfigOption<SacConfig>>& sac_options() {
  static const std::vector<ConfigOption<SacConfig>> options = {
      {"learning_rate", &SacConfig::learning_rate, {}, {}, {}, {0, kUnbounded, true}},
      {"batch_size", nullptr, &SacConfig::batch_size, {}, {}, {1}},
      {"buffer_size", nullptr, nullptr, &SacConfig::buffer_size, {}, {1}},
      {"learning_starts", nullptr, nullptr, &SacConfig::learning_starts, {}, {0}},
      {"finetune_warmup", nullptr, nullptr, &SacConfig::finetune_warmup, {}, {0}},
      {"finetune_learning_rate", &SacConfig::finetune_learning_rate, {}, {}, {}, {0}},
      {"finetune_replay", nullptr, nullptr, nullptr, &SacConfig::finetune_replay},
      {"tau", &SacConfig::tau, {}, {}, {}, {0, 1, true}},
      {"gamma", &SacConfig::gamma, {}, {}, {}, {0, 1}},
      {"utd_ratio", &SacConfig::utd_ratio, {}, {}, {}, {0}},
      {"target_update_interval", nullptr, &SacConfig::target_update_interval, {}, {}, {1}},
      {"init_ent_coef", &SacConfig::init_ent_coef, {}, {}, {}, {0, kUnbounded, true}},
      {"auto_entropy", nullptr, nullptr, nullptr, &SacConfig::auto_entropy},
      {"normalize_obs", nullptr, nullptr, nullptr, &SacConfig::normalize_obs},
      {"her_k", nullptr, &SacConfig::her_k},
      {"bf16", nullptr, nullptr, nullptr, &SacConfig::bf16},
  };
  return options;
}

}  // namespace

std::vector<std::string> sac_option_names() {
  return option_names(sac_options());
}

void check_sac_config(const SacConfig& c) {
  check_option_ranges(c, sac_options(), "SAC");
}

void set_sac_option(SacConfig& config, const std::string& assignment) {
  set_option(config, sac_options(), "--sac", assignment);
}

void squashed_gaussian(int a_dim, int batch, const float* out, const float* eps, float* u, float* a,
                       float* log_prob) {
  for (int j = 0; j < batch; ++j) {
    const float* col = out + static_cast<size_t>(j) * 2 * a_dim;
    float lp = 0.0f;
    for (int k = 0; k < a_dim; ++k) {
      size_t idx = static_cast<size_t>(j) * a_dim + k;
      float log_std = std::clamp(col[a_dim + k], kSacLogStdMin, kSacLogStdMax);
      float e = eps[idx];
      float uu = col[k] + std::exp(log_std) * e;
      float aa = std::tanh(uu);
      u[idx] = uu;
      a[idx] = aa;
      lp += -0.5f * e * e - log_std - kHalfLog2Pi - std::log(1.0f - aa * aa + kSquashEps);
    }
    log_prob[j] = lp;
  }
}

void squashed_gaussian_backward(int a_dim, int batch, const float* out, const float* eps,
                                const float* a, const float* d_action, float d_log_prob,
                                float* d_out) {
  for (int j = 0; j < batch; ++j) {
    const float* col = out + static_cast<size_t>(j) * 2 * a_dim;
    float* d = d_out + static_cast<size_t>(j) * 2 * a_dim;
    for (int k = 0; k < a_dim; ++k) {
      size_t idx = static_cast<size_t>(j) * a_dim + k;
      float raw = col[a_dim + k];
      bool clamped = raw < kSacLogStdMin || raw > kSacLogStdMax;
      float s = std::exp(std::clamp(raw, kSacLogStdMin, kSacLogStdMax));
      float aa = a[idx], one = 1.0f - aa * aa;
      float h = 2.0f * aa * one / (one + kSquashEps);  // d(-log(1 - a^2 + eps))/du
      float ga = d_action[idx], se = s * eps[idx];
      d[k] = d_log_prob * h + ga * one;
      d[a_dim + k] = clamped ? 0.0f : d_log_prob * (-1.0f + h * se) + ga * one * se;
    }
  }
}

void sac_target(int batch, const float* rewards, const float* terminated, const float* q1,
                const float* q2, const float* next_log_prob, float alpha, float gamma, float* y) {
  for (int j = 0; j < batch; ++j) {
    float next_q = std::min(q1[j], q2[j]) - alpha * next_log_prob[j];
    y[j] = rewards[j] + (1.0f - terminated[j]) * gamma * next_q;
  }
}

// What a shard of a data-parallel SAC learner owns (see sac.h): its replay, its stream (global
// shard 0 uses the learner's) and the samples of a gradient step that live across its phases.
struct SacLearner::Shard {
  Rng rng;
  ReplayBuffer replay;
  SampledBatch batch;
  FloatBuffer eps, eps_next, u, a_pi, logp;
  MlpWorkspace actor_ws;
  const float* out = nullptr;  // actor output of the step's first phase (in actor_ws)
};

SacLearner::SacLearner(const EnvSpec& spec, int begin, int end, const SacConfig& config,
                       uint64_t seed, int group, ThreadPool* pool, const ShardPlacement& placement)
    : Learner(begin, end),
      spec_(spec),
      config_(config),
      pool_(pool),
      obs_dim_(spec.obs_dim()),
      action_dim_(spec.action_dim),
      rng_(seed, kLearnerStreamBase + static_cast<uint64_t>(group)) {
  if (end <= begin) throw std::invalid_argument("SacLearner: empty env range");
  check_sac_config(config_);
  if (config_.her) her_ = her_relabelling(spec, config_.her_k);  // throws for non-goal envs
  if (config_.finetune_replay && (config_.her || config_.shards > 1))
    throw std::invalid_argument(
        "SAC option finetune_replay=1 needs shards=1 and no HER (the carried replay is one "
        "buffer whose rewards its task code recomputes; HER's rewards are the env's own)");
  layout_ = make_shard_layout("SacLearner", config_.shards, placement, num_envs());
  if (config_.batch_size % layout_.shards != 0)
    throw std::invalid_argument("SacLearner: batch_size " + std::to_string(config_.batch_size) +
                                " does not split into " + std::to_string(layout_.shards) +
                                " shards");
  target_entropy_ =
      config_.auto_target_entropy ? -static_cast<float>(action_dim_) : config_.target_entropy;
  const int o = obs_dim_, a = action_dim_, b = config_.batch_size, n = num_envs();
  actor_ = Mlp(with_ends(o, config_.actor_hidden, 2 * a), config_.activation);
  critic_ = Mlp(with_ends(o + a, config_.critic_hidden, 1), config_.activation);
  actor_.set_bf16(config_.bf16);
  critic_.set_bf16(config_.bf16);
  q_params_ = critic_.num_params();
  actor_params_.assign(actor_.num_params(), 0.0f);
  critic_params_.assign(2 * q_params_, 0.0f);
  actor_.init(actor_params_.data(), rng_);
  critic_.init(critic_params_.data(), rng_);
  critic_.init(critic_params_.data() + q_params_, rng_);
  target_params_ = critic_params_;
  actor_grads_.assign(actor_params_.size(), 0.0f);
  critic_grads_.assign(critic_params_.size(), 0.0f);
  actor_adam_.resize(actor_params_.size());
  critic_adam_.resize(critic_params_.size());
  alpha_adam_.resize(1);
  log_alpha_ = std::log(config_.init_ent_coef);
  normalizer_.init(o, config_.normalize_obs);
  const int se = layout_.shard_envs;
  if (layout_.shards == 1) {
    replay_.init(o, a, n, std::max<int64_t>(config_.buffer_size, n));
    if (config_.finetune_replay) replay_.init_states(spec.schema.num_columns());
  } else {
    const int bs = b / layout_.shards;
    for (int j = 0; j < layout_.local; ++j) {
      auto sh = std::make_unique<Shard>();
      sh->rng = Rng(seed, shard_stream(group, layout_.first + j));
      sh->replay.init(o, a, se, std::max<int64_t>(config_.buffer_size / layout_.shards, se));
      sh->batch.resize(o, a, bs);
      sh->eps.assign(static_cast<size_t>(a) * bs, 0.0f);
      sh->eps_next = sh->u = sh->a_pi = sh->eps;
      sh->logp.assign(bs, 0.0f);
      sh->actor_ws.resize(actor_, bs);
      shards_.push_back(std::move(sh));
    }
    moments_.init(o, layout_.local);
    shard_values_.reserve(2 * static_cast<size_t>(layout_.local));
    fixed_actor_.assign(actor_params_.size() + 1, 0);
    fixed_critic_.assign(critic_params_.size() + 1, 0);
    shard_grads_.assign(critic_params_.size(), 0.0f);
  }

  batch_.resize(o, a, b);
  actor_ws_.resize(actor_, b);
  actor_next_ws_.resize(actor_, b);
  q_ws_[0].resize(critic_, b);
  q_ws_[1].resize(critic_, b);
  const int act_batch = std::min(se, 256);  // per shard (S = 1: all envs)
  act_ws_.resize(actor_, act_batch);
  const size_t qin = static_cast<size_t>(o + a) * b, ab = static_cast<size_t>(a) * b;
  q_in_.assign(qin, 0.0f);
  q_in_next_ = q_in_pi_ = dx_[0] = dx_[1] = q_in_;
  eps_.assign(ab, 0.0f);
  eps_next_ = u_ = a_pi_ = u_next_ = a_next_ = d_action_ = eps_;
  d_out_.assign(2 * ab, 0.0f);
  logp_.assign(b, 0.0f);
  logp_next_ = y_ = dq_[0] = dq_[1] = q1_ = q2_ = logp_;
  act_in_.assign(static_cast<size_t>(n) * o, 0.0f);
  act_eps_.assign(static_cast<size_t>(n) * a, 0.0f);
  act_u_ = act_a_ = act_eps_;
  act_logp_.assign(n, 0.0f);
  done_.assign(n, 0);
  losses_.assign(loss_names().size(), 0.0);
  loss_sums_ = losses_;
}

SacLearner::~SacLearner() = default;

const std::vector<std::string>& SacLearner::loss_names() const {
  static const std::vector<std::string> names = {"critic_loss", "actor_loss", "ent_coef",
                                                 "ent_coef_loss"};
  return names;
}

float SacLearner::ent_coef() const {
  return std::exp(log_alpha_);
}

Rng& SacLearner::shard_rng(int local) {
  return layout_.first + local == 0 ? rng_ : shards_[local]->rng;
}

void SacLearner::act(const BatchEnv& batch, float* actions) {
  const int n = num_envs(), o = obs_dim_, a = action_dim_;
  const float* obs = batch.obs() + static_cast<size_t>(begin_) * o;
  float* out = actions + static_cast<size_t>(begin_) * a;
  if (!shards_.empty()) {
    if (normalizer_.enabled) update_normalizer_sharded(normalizer_, obs, layout_, moments_);
    const int se = layout_.shard_envs;
    for (int j = 0; j < layout_.local; ++j)
      act_block(obs + static_cast<size_t>(j) * se * o, se, shard_rng(j), shards_[j]->replay,
                out + static_cast<size_t>(j) * se * a);
    return;
  }
  normalizer_.update(obs, n, o);
  act_block(obs, n, rng_, replay_, out);
}

// `count` envs' actions from `rng` (uniform before learning starts, else the policy's sample),
// written to `out` and, with their obs, to `replay`'s current slot.
void SacLearner::act_block(const float* obs, int count, Rng& rng, ReplayBuffer& replay,
                           float* out) {
  const int o = obs_dim_, a = action_dim_;
  const size_t values = static_cast<size_t>(count) * a;
  replay.prepare_slot();
  std::copy_n(obs, static_cast<size_t>(count) * o, replay.obs_rows());
  if (random_actions()) {
    for (size_t k = 0; k < values; ++k) act_a_[k] = rng.uniform(-1.0f, 1.0f);
  } else {
    normalizer_.normalize(obs, count, o, act_in_.data());
    for (size_t k = 0; k < values; ++k) act_eps_[k] = rng.normal();
    for (int c0 = 0; c0 < count; c0 += act_ws_.max_batch) {
      int c = std::min(act_ws_.max_batch, count - c0);
      const float* y = mlp_forward(actor_, actor_params_.data(),
                                   act_in_.data() + static_cast<size_t>(c0) * o, c, act_ws_);
      size_t off = static_cast<size_t>(c0) * a;
      squashed_gaussian(a, c, y, act_eps_.data() + off, act_u_.data() + off, act_a_.data() + off,
                        act_logp_.data() + c0);
    }
  }
  std::copy_n(act_a_.data(), values, out);
  std::copy_n(act_a_.data(), values, replay.action_rows());
}

// Every shard has a finished episode (HER can sample): the same answer on every rank.
bool SacLearner::her_ready() {
  if (her_ready_) return true;
  double mine = 1;
  for (const auto& sh : shards_)
    if (sh->replay.finished_episodes() == 0) mine = 0;
  if (layout_.collective) mine = -allreduce_max(-mine);  // min over the ranks
  her_ready_ = mine > 0;
  return her_ready_;
}

// Envs [first, first + count) of the batch into `replay` (next obs: the final obs where an
// episode ended; `done` gets their flags).
void SacLearner::observe_block(const BatchEnv& batch, int first, int count, ReplayBuffer& replay,
                               uint8_t* done) {
  const int o = obs_dim_;
  float* next = replay.next_obs_rows();
  for (int i = 0; i < count; ++i) {
    const int env = first + i;
    done[i] = batch.done(env) ? 1 : 0;
    const float* src = (done[i] ? batch.final_obs() : batch.obs()) + static_cast<size_t>(env) * o;
    std::copy_n(src, o, next + static_cast<size_t>(i) * o);
    if (replay.has_states())
      replay.store_state(i, done[i] ? batch.final_state() : batch.state(), env,
                         batch.reward_bonus()[env]);
  }
  replay.commit(batch.reward() + first, batch.terminated() + first, done);
}

void SacLearner::observe(const BatchEnv& batch) {
  const int n = num_envs();
  if (relabel_pending_) {
    const int group = batch.group_of(begin_);
    if (int signal = replay_.relabel(batch.group(group).reward))
      throw RewardKernelFault(group, begin_, end_, signal);
    relabel_pending_ = false;
  }
  if (shards_.empty()) {
    observe_block(batch, begin_, n, replay_, done_.data());
    env_steps_ += n;
    bool ready = env_steps_ > warmup_steps() && (!config_.her || replay_.finished_episodes() > 0);
    if (ready) update_credit_ += static_cast<double>(config_.utd_ratio) * n;
    return;
  }
  const int se = layout_.shard_envs;
  for (int j = 0; j < layout_.local; ++j)
    observe_block(batch, begin_ + j * se, se, shards_[j]->replay, done_.data() + j * se);
  const int64_t all = layout_.total_envs();  // every rank's envs
  env_steps_ += all;
  bool ready = env_steps_ > warmup_steps() && (!config_.her || her_ready());
  if (ready) update_credit_ += static_cast<double>(config_.utd_ratio) * all;
}

bool SacLearner::update_due() const {
  return update_credit_ >= 1.0;
}

void SacLearner::update() {
  int64_t steps = static_cast<int64_t>(update_credit_);
  update_credit_ -= static_cast<double>(steps);
  std::fill(loss_sums_.begin(), loss_sums_.end(), 0.0);
  for (int64_t s = 0; s < steps; ++s) gradient_step();
  for (size_t k = 0; k < losses_.size(); ++k)
    losses_[k] = steps > 0 ? loss_sums_[k] / static_cast<double>(steps) : 0.0;
  last_flops_ = gradient_step_flops() * static_cast<double>(steps);
  last_samples_ = static_cast<double>(config_.batch_size) * static_cast<double>(steps);
  if (steps > 0) ++updates_;
}

double SacLearner::gradient_step_flops() const {
  const double b = config_.batch_size, a = action_dim_;
  double per_sample =
      2 * actor_.forward_flops_per_sample() + actor_.backward_flops_per_sample(false) +
      6 * critic_.forward_flops_per_sample() + 2 * critic_.backward_flops_per_sample(false) +
      2 * critic_.backward_flops_per_sample(true, false) + 40 * a + 10;
  double params = actor_params_.size() + critic_params_.size();
  return per_sample * b + kAdamFlopsPerParam * params + 3.0 * critic_params_.size();
}

void SacLearner::sample_batch() {
  const int b = config_.batch_size;
  if (config_.her)
    replay_.sample_her(b, her_, rng_, batch_);
  else
    replay_.sample(b, rng_, batch_);
  if (normalizer_.enabled) {
    normalizer_.normalize(batch_.obs.data(), b, obs_dim_, batch_.obs.data());
    normalizer_.normalize(batch_.next_obs.data(), b, obs_dim_, batch_.next_obs.data());
  }
}

void SacLearner::gradient_step() {
  if (!shards_.empty()) {
    gradient_step_sharded();
    return;
  }
  const int b = config_.batch_size, o = obs_dim_, a = action_dim_;
  const float lr = learning_rate(), inv_b = 1.0f / static_cast<float>(b);
  sample_batch();
  for (float& e : eps_) e = rng_.normal();
  for (float& e : eps_next_) e = rng_.normal();

  // Actor sample on obs (kept for the actor step) and the entropy coefficient.
  const float* out = mlp_forward(actor_, actor_params_.data(), batch_.obs.data(), b, actor_ws_);
  squashed_gaussian(a, b, out, eps_.data(), u_.data(), a_pi_.data(), logp_.data());
  const float alpha = std::exp(log_alpha_);
  double ent_loss = 0;
  if (config_.auto_entropy) {
    double mean = 0;
    for (int j = 0; j < b; ++j) mean += logp_[j] + target_entropy_;
    ent_loss = entropy_step(mean / b);
  }

  // Soft TD target from the target critics.
  const float* out_next =
      mlp_forward(actor_, actor_params_.data(), batch_.next_obs.data(), b, actor_next_ws_);
  squashed_gaussian(a, b, out_next, eps_next_.data(), u_next_.data(), a_next_.data(),
                    logp_next_.data());
  concat_columns(o, a, b, batch_.next_obs.data(), a_next_.data(), q_in_next_.data());
  FloatBuffer* q_out[2] = {&q1_, &q2_};
  for_both_critics(pool_, [&](int q) {
    const float* t =
        mlp_forward(critic_, target_params_.data() + q * q_params_, q_in_next_.data(), b, q_ws_[q]);
    std::copy_n(t, b, q_out[q]->data());
  });
  sac_target(b, batch_.rewards.data(), batch_.terminated.data(), q1_.data(), q2_.data(),
             logp_next_.data(), alpha, config_.gamma, y_.data());

  // Critic step: 0.5 * sum over both critics of the mean squared TD error.
  concat_columns(o, a, b, batch_.obs.data(), batch_.actions.data(), q_in_.data());
  std::fill(critic_grads_.begin(), critic_grads_.end(), 0.0f);
  double critic_losses[2] = {0, 0};
  for_both_critics(pool_, [&](int q) {
    const float* p = critic_params_.data() + q * q_params_;
    const float* qv = mlp_forward(critic_, p, q_in_.data(), b, q_ws_[q]);
    for (int j = 0; j < b; ++j) {
      float d = qv[j] - y_[j];
      critic_losses[q] += 0.5 * d * d / b;
      dq_[q][j] = d * inv_b;
    }
    mlp_backward(critic_, p, q_in_.data(), dq_[q].data(), b, q_ws_[q],
                 critic_grads_.data() + q * q_params_, nullptr);
  });
  const double critic_loss = critic_losses[0] + critic_losses[1];
  adam_step(critic_params_.data(), critic_grads_.data(), critic_params_.size(), lr, AdamConfig{},
            critic_adam_);

  // Actor step through the updated critics: mean(alpha log_prob - min(Q1, Q2)).
  concat_columns(o, a, b, batch_.obs.data(), a_pi_.data(), q_in_pi_.data());
  for_both_critics(pool_, [&](int q) {
    const float* p =
        mlp_forward(critic_, critic_params_.data() + q * q_params_, q_in_pi_.data(), b, q_ws_[q]);
    std::copy_n(p, b, q_out[q]->data());
  });
  const double actor_loss = actor_loss_terms(b, logp_.data(), alpha);
  for_both_critics(pool_, [&](int q) {
    mlp_backward(critic_, critic_params_.data() + q * q_params_, q_in_pi_.data(), dq_[q].data(), b,
                 q_ws_[q], nullptr, dx_[q].data());
  });
  action_gradients(b);
  squashed_gaussian_backward(a, b, out, eps_.data(), a_pi_.data(), d_action_.data(), alpha * inv_b,
                             d_out_.data());
  std::fill(actor_grads_.begin(), actor_grads_.end(), 0.0f);
  mlp_backward(actor_, actor_params_.data(), batch_.obs.data(), d_out_.data(), b, actor_ws_,
               actor_grads_.data(), nullptr);
  adam_step(actor_params_.data(), actor_grads_.data(), actor_params_.size(), lr, AdamConfig{},
            actor_adam_);

  finish_gradient_step(critic_loss, actor_loss, alpha, ent_loss);
}

// The entropy coefficient's Adam step for mean(log_prob + target entropy); returns its loss.
double SacLearner::entropy_step(double mean) {
  const double loss = -log_alpha_ * mean;
  float g = static_cast<float>(-mean);
  adam_step(&log_alpha_, &g, 1, learning_rate(), AdamConfig{}, alpha_adam_);
  return loss;
}

// sum_j (alpha log_prob_j - min(Q1, Q2)_j) / batch_size over `count` samples of q1_ / q2_,
// with its gradient w.r.t. the two Qs in dq_ (it flows through the smaller Q only).
double SacLearner::actor_loss_terms(int count, const float* logp, float alpha) {
  const float inv_b = 1.0f / static_cast<float>(config_.batch_size);
  double loss = 0;
  for (int j = 0; j < count; ++j) {
    bool first = q1_[j] <= q2_[j];
    loss += (alpha * logp[j] - (first ? q1_[j] : q2_[j])) / config_.batch_size;
    dq_[0][j] = first ? -inv_b : 0.0f;
    dq_[1][j] = first ? 0.0f : -inv_b;
  }
  return loss;
}

// dL/da of `count` samples: the action rows of both critics' input gradients (dx_), summed.
void SacLearner::action_gradients(int count) {
  const int o = obs_dim_, a = action_dim_;
  for (int j = 0; j < count; ++j)
    for (int k = 0; k < a; ++k) {
      size_t x = static_cast<size_t>(j) * (o + a) + o + k;
      d_action_[static_cast<size_t>(j) * a + k] = dx_[0][x] + dx_[1][x];
    }
}

// Polyak averaging of the target critics and the step's losses.
void SacLearner::finish_gradient_step(double critic_loss, double actor_loss, float alpha,
                                      double ent_loss) {
  if (gradient_steps_ % config_.target_update_interval == 0) {
    const float tau = config_.tau, keep = 1.0f - config_.tau;
    for (size_t k = 0; k < target_params_.size(); ++k)
      target_params_[k] = target_params_[k] * keep + tau * critic_params_[k];
  }
  ++gradient_steps_;
  loss_sums_[0] += critic_loss;
  loss_sums_[1] += actor_loss;
  loss_sums_[2] += alpha;
  loss_sums_[3] += ent_loss;
}

// The plain step's phases, each over every local shard's batch_size / S samples; the entropy
// coefficient's mean, the critic and the actor gradients and the losses cross the shards.
void SacLearner::gradient_step_sharded() {
  const int o = obs_dim_, a = action_dim_, bs = config_.batch_size / layout_.shards;
  const int local = layout_.local;
  const float lr = learning_rate(), inv_b = 1.0f / static_cast<float>(config_.batch_size);
  shard_values_.assign(local, 0.0);
  for (int j = 0; j < local; ++j) {
    Shard& sh = *shards_[j];
    Rng& rng = shard_rng(j);
    if (config_.her)
      sh.replay.sample_her(bs, her_, rng, sh.batch);
    else
      sh.replay.sample(bs, rng, sh.batch);
    if (normalizer_.enabled) {
      normalizer_.normalize(sh.batch.obs.data(), bs, o, sh.batch.obs.data());
      normalizer_.normalize(sh.batch.next_obs.data(), bs, o, sh.batch.next_obs.data());
    }
    for (float& e : sh.eps) e = rng.normal();
    for (float& e : sh.eps_next) e = rng.normal();
    sh.out = mlp_forward(actor_, actor_params_.data(), sh.batch.obs.data(), bs, sh.actor_ws);
    squashed_gaussian(a, bs, sh.out, sh.eps.data(), sh.u.data(), sh.a_pi.data(), sh.logp.data());
    for (int k = 0; k < bs; ++k) shard_values_[j] += sh.logp[k] + target_entropy_;
  }
  const float alpha = std::exp(log_alpha_);
  double ent_loss = 0;
  if (config_.auto_entropy) {
    double sum = 0;
    for (double v : gather_shards(layout_, shard_values_, shard_gathered_)) sum += v;
    ent_loss = entropy_step(sum / config_.batch_size);
  }

  // Critic step.
  shard_values_.assign(2 * static_cast<size_t>(local), 0.0);  // critic, actor loss per shard
  std::fill(fixed_critic_.begin(), fixed_critic_.end(), 0);
  FloatBuffer* q_out[2] = {&q1_, &q2_};
  for (int j = 0; j < local; ++j) {
    Shard& sh = *shards_[j];
    const float* out_next =
        mlp_forward(actor_, actor_params_.data(), sh.batch.next_obs.data(), bs, actor_next_ws_);
    squashed_gaussian(a, bs, out_next, sh.eps_next.data(), u_next_.data(), a_next_.data(),
                      logp_next_.data());
    concat_columns(o, a, bs, sh.batch.next_obs.data(), a_next_.data(), q_in_next_.data());
    for_both_critics(pool_, [&](int q) {
      const float* t = mlp_forward(critic_, target_params_.data() + q * q_params_,
                                   q_in_next_.data(), bs, q_ws_[q]);
      std::copy_n(t, bs, q_out[q]->data());
    });
    sac_target(bs, sh.batch.rewards.data(), sh.batch.terminated.data(), q1_.data(), q2_.data(),
               logp_next_.data(), alpha, config_.gamma, y_.data());
    concat_columns(o, a, bs, sh.batch.obs.data(), sh.batch.actions.data(), q_in_.data());
    std::fill(shard_grads_.begin(), shard_grads_.end(), 0.0f);
    double losses[2] = {0, 0};
    for_both_critics(pool_, [&](int q) {
      const float* p = critic_params_.data() + q * q_params_;
      const float* qv = mlp_forward(critic_, p, q_in_.data(), bs, q_ws_[q]);
      for (int k = 0; k < bs; ++k) {
        float d = qv[k] - y_[k];
        losses[q] += 0.5 * d * d / config_.batch_size;
        dq_[q][k] = d * inv_b;
      }
      mlp_backward(critic_, p, q_in_.data(), dq_[q].data(), bs, q_ws_[q],
                   shard_grads_.data() + q * q_params_, nullptr);
    });
    shard_values_[2 * j] = losses[0] + losses[1];
    add_fixed_point(shard_grads_.data(), shard_grads_.size(), fixed_critic_.data());
  }
  if (layout_.collective) allreduce_fixed_point(fixed_critic_.data(), fixed_critic_.size());
  from_fixed_point(fixed_critic_.data(), critic_grads_.size(), critic_grads_.data());
  adam_step(critic_params_.data(), critic_grads_.data(), critic_params_.size(), lr, AdamConfig{},
            critic_adam_);

  // Actor step through the updated critics.
  std::fill(fixed_actor_.begin(), fixed_actor_.end(), 0);
  for (int j = 0; j < local; ++j) {
    Shard& sh = *shards_[j];
    concat_columns(o, a, bs, sh.batch.obs.data(), sh.a_pi.data(), q_in_pi_.data());
    for_both_critics(pool_, [&](int q) {
      const float* p = mlp_forward(critic_, critic_params_.data() + q * q_params_, q_in_pi_.data(),
                                   bs, q_ws_[q]);
      std::copy_n(p, bs, q_out[q]->data());
    });
    const double actor_loss = actor_loss_terms(bs, sh.logp.data(), alpha);
    for_both_critics(pool_, [&](int q) {
      mlp_backward(critic_, critic_params_.data() + q * q_params_, q_in_pi_.data(), dq_[q].data(),
                   bs, q_ws_[q], nullptr, dx_[q].data());
    });
    action_gradients(bs);
    squashed_gaussian_backward(a, bs, sh.out, sh.eps.data(), sh.a_pi.data(), d_action_.data(),
                               alpha * inv_b, d_out_.data());
    std::fill(actor_grads_.begin(), actor_grads_.end(), 0.0f);
    mlp_backward(actor_, actor_params_.data(), sh.batch.obs.data(), d_out_.data(), bs, sh.actor_ws,
                 actor_grads_.data(), nullptr);
    add_fixed_point(actor_grads_.data(), actor_grads_.size(), fixed_actor_.data());
    shard_values_[2 * j + 1] = actor_loss;
  }
  if (layout_.collective) allreduce_fixed_point(fixed_actor_.data(), fixed_actor_.size());
  from_fixed_point(fixed_actor_.data(), actor_grads_.size(), actor_grads_.data());
  adam_step(actor_params_.data(), actor_grads_.data(), actor_params_.size(), lr, AdamConfig{},
            actor_adam_);

  double critic_loss = 0, actor_loss = 0;
  const std::vector<double>& all = gather_shards(layout_, shard_values_, shard_gathered_);
  for (int g = 0; g < layout_.shards; ++g) critic_loss += all[2 * g], actor_loss += all[2 * g + 1];
  finish_gradient_step(critic_loss, actor_loss, alpha, ent_loss);
}

// Each shard's stream and replay as a nested container "sac.shard.<g>", gathered to rank 0.
void SacLearner::persist_shards(CheckpointFields& f) {
  if (!f.loading()) {
    std::vector<std::string> mine;
    for (int j = 0; j < layout_.local; ++j) {
      CheckpointWriter w;
      CheckpointFields nested(w);
      persist(nested, "rng", shard_rng(j));
      shards_[j]->replay.persist(nested, "replay");
      mine.push_back(w.bytes());
    }
    std::vector<std::string> every = gather_shard_bytes(layout_, mine);
    for (size_t g = 0; g < every.size(); ++g) f.text("sac.shard." + std::to_string(g), every[g]);
    return;
  }
  for (int j = 0; j < layout_.local; ++j) {
    const std::string name = "sac.shard." + std::to_string(layout_.first + j);
    std::string bytes;
    f.text(name, bytes);
    CheckpointReader r(name, std::move(bytes));
    CheckpointFields nested(r);
    persist(nested, "rng", shard_rng(j));
    shards_[j]->replay.persist(nested, "replay");
  }
}

Policy SacLearner::policy() const {
  return make_policy(Algo::kSac, spec_, actor_, actor_params_.data(), normalizer_);
}

void SacLearner::checkpoint_fields(CheckpointFields& f, bool exact_resume) {
  persist_shape(f, "sac.actor", "actor", actor_);
  persist_shape(f, "sac.critic", "critic", critic_);
  f.vector("sac.actor.params", actor_params_);
  f.vector("sac.critic.params", critic_params_);
  f.vector("sac.target.params", target_params_);
  f.value("sac.log_alpha", log_alpha_);
  persist(f, "sac.norm", normalizer_);
  // A fine-tune carries the three optimisers' states, as SB3's load does; not the replay.
  persist(f, "sac.adam.actor", actor_adam_);
  persist(f, "sac.adam.critic", critic_adam_);
  persist(f, "sac.adam.alpha", alpha_adam_);
  if (!exact_resume) return;
  persist(f, "sac.rng", rng_);
  f.value("sac.env_steps", env_steps_);
  f.value("sac.updates", updates_);
  f.value("sac.gradient_steps", gradient_steps_);
  f.value("sac.update_credit", update_credit_);
  // Whether it is a fine-tune (its warm-up and learning rate); absent from checkpoints written
  // before the field existed, which are fresh learners' or fine-tunes without those options.
  if (!f.loading() || f.has("sac.fine_tune")) {
    uint8_t fine_tune = fine_tuned_ ? 1 : 0;
    f.value("sac.fine_tune", fine_tune);
    fine_tuned_ = fine_tune != 0;
  }
  if (shards_.empty())
    replay_.persist(f, "sac.replay");
  else
    persist_shards(f);
}

void SacLearner::save(const std::string& path) const {
  if (layout_.collective)
    check_ranks_agree({{actor_params_.data(), actor_params_.size() * sizeof(float)},
                       {critic_params_.data(), critic_params_.size() * sizeof(float)}});
  auto* self = const_cast<SacLearner*>(this);  // writing the fields changes nothing
  save_learner_checkpoint(
      path, Algo::kSac, spec_, policy(),
      [self](CheckpointFields& f) { self->checkpoint_fields(f, true); }, layout_.collective);
}

void SacLearner::load(const std::string& path) {
  load_learner_checkpoint(
      path, Algo::kSac, spec_, [this](CheckpointFields& f) { checkpoint_fields(f, true); },
      layout_.collective);
  relabel_pending_ = false;  // an exact checkpoint's replay holds its own task code's rewards
}

void SacLearner::init_from(const std::string& path) {
  load_learner_checkpoint(
      path, Algo::kSac, spec_,
      [this](CheckpointFields& f) {
        checkpoint_fields(f, false);
        if (config_.finetune_replay) replay_.persist(f, "sac.replay");
      },
      layout_.collective);
  normalizer_.enabled = normalizer_.enabled || config_.normalize_obs;
  fine_tuned_ = true;
  relabel_pending_ = config_.finetune_replay;
}

}  // namespace curricullm
