#include "learners/ppo.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "learners/config_options.h"

namespace curricullm {

namespace {

constexpr double kLog2Pi = 1.8378770664093453;

std::vector<int> with_ends(int in, const std::vector<int>& hidden, int out) {
  std::vector<int> s{in};
  s.insert(s.end(), hidden.begin(), hidden.end());
  s.push_back(out);
  return s;
}

void copy_column(const float* src, int rows, int col, float* dst, int dst_col) {
  std::copy(src + static_cast<size_t>(col) * rows, src + static_cast<size_t>(col + 1) * rows,
            dst + static_cast<size_t>(dst_col) * rows);
}

}  // namespace

struct PpoLearner::Slice {
  MlpWorkspace actor_ws, critic_ws;
  FloatBuffer obs, actions, old_mu, old_logp, old_value, returns, adv;
  FloatBuffer d_mu, d_value;
  FloatBuffer grads;
  PpoLossSums sums;
};

float gaussian_log_prob(const float* a, const float* mu, const float* inv_sigma, double log_std_sum,
                        int action_dim) {
  double quad = 0;
  for (int k = 0; k < action_dim; ++k) {
    const float d = (a[k] - mu[k]) * inv_sigma[k];
    quad += static_cast<double>(d) * d;
  }
  return static_cast<float>(-0.5 * quad - log_std_sum - 0.5 * action_dim * kLog2Pi);
}

void ppo_loss_terms(const PpoConfig& cfg, const PpoLossInput& in, float weight, float* d_mu,
                    float* d_value, float* d_log_std, PpoLossSums& sums) {
  const int a_dim = in.action_dim;
  float sigma[64], inv_sigma[64], inv_var[64];
  if (a_dim > 64) throw std::invalid_argument("ppo_loss_terms: at most 64 action dimensions");
  double log_std_sum = 0;
  for (int k = 0; k < a_dim; ++k) {
    sigma[k] = std::exp(in.log_std[k]);
    inv_sigma[k] = 1.0f / sigma[k];
    inv_var[k] = 1.0f / (sigma[k] * sigma[k]);
    log_std_sum += in.log_std[k];
  }
  const float eps = cfg.clip, bound = in.action_bound;
  for (int j = 0; j < in.count; ++j) {
    const float* a = in.actions + static_cast<size_t>(j) * a_dim;
    const float* mu = in.mu + static_cast<size_t>(j) * a_dim;
    const float* old_mu = in.old_mu + static_cast<size_t>(j) * a_dim;
    double kl = 0;
    for (int k = 0; k < a_dim; ++k) {
      float so = in.old_sigma[k], dm = old_mu[k] - mu[k];
      // KL(old || new) of the diagonal Gaussians, rsl_rl's formula without its +1e-5 inside
      // the log (sigma = exp(log_std) > 0), so equal policies give exactly 0
      kl += std::log(sigma[k] / so) + (so * so + dm * dm) / (2.0f * sigma[k] * sigma[k]) - 0.5f;
    }
    float logp = gaussian_log_prob(a, mu, inv_sigma, log_std_sum, a_dim);
    const float log_ratio = logp - in.old_logp[j];
    sums.max_abs_log_ratio = std::max(sums.max_abs_log_ratio, std::fabs(double(log_ratio)));
    float ratio = std::exp(log_ratio);
    float adv = in.advantages[j];
    float s1 = -adv * ratio, s2 = -adv * std::clamp(ratio, 1.0f - eps, 1.0f + eps);
    sums.surrogate += std::max(s1, s2);
    sums.kl += kl;
    sums.clipped += std::fabs(ratio - 1.0f) > eps ? 1 : 0;
    float g_logp = s1 >= s2 ? -adv * ratio * weight : 0.0f;
    for (int k = 0; k < a_dim; ++k) {
      float d = a[k] - mu[k];
      float g_bounds = 0.0f;
      if (cfg.bounds_loss_coef > 0.0f && (mu[k] > bound || mu[k] < -bound)) {
        const float excess = mu[k] > bound ? mu[k] - bound : mu[k] + bound;
        sums.bounds += cfg.bounds_loss_coef * excess * excess;
        g_bounds = 2.0f * cfg.bounds_loss_coef * excess * weight;
      }
      d_mu[static_cast<size_t>(j) * a_dim + k] = g_logp * d * inv_var[k] + g_bounds;
      d_log_std[k] += g_logp * (d * d * inv_var[k] - 1.0f);
    }
    float v = in.value[j], r = in.returns[j];
    float l1 = (v - r) * (v - r), dv = 2.0f * (v - r);
    if (cfg.clipped_value_loss) {
      float vc = in.old_value[j] + std::clamp(v - in.old_value[j], -eps, eps);
      float l2 = (vc - r) * (vc - r);
      if (l2 > l1) l1 = l2, dv = 0.0f;
    }
    sums.value += l1;
    d_value[j] = weight * cfg.value_coef * dv;
  }
}

double gaussian_entropy(const float* log_std, int a_dim) {
  double e = 0;
  for (int k = 0; k < a_dim; ++k) e += log_std[k] + 0.5 + 0.5 * kLog2Pi;
  return e;
}

void compute_gae(int steps, int n, float gamma, float lambda, const float* rewards,
                 const float* dones, const float* values, const float* last_values,
                 float* advantages, float* returns) {
  for (int i = 0; i < n; ++i) {
    float adv = 0.0f;
    for (int t = steps - 1; t >= 0; --t) {
      size_t s = static_cast<size_t>(t) * n + i;
      float next_value = t == steps - 1 ? last_values[i] : values[s + n];
      float not_done = 1.0f - dones[s];
      float delta = rewards[s] + gamma * not_done * next_value - values[s];
      adv = delta + gamma * lambda * not_done * adv;
      advantages[s] = adv;
      returns[s] = adv + values[s];
    }
  }
}

PpoLearner::PpoLearner(const EnvSpec& spec, int begin, int end, const PpoConfig& config,
                       uint64_t seed, int group, ThreadPool& pool, const ShardPlacement& placement)
    : Learner(begin, end),
      spec_(spec),
      config_(config),
      pool_(pool),
      obs_dim_(spec.obs_dim()),
      action_dim_(spec.action_dim),
      lr_(config.learning_rate),
      rng_(seed, kLearnerStreamBase + static_cast<uint64_t>(group)) {
  if (end <= begin) throw std::invalid_argument("PpoLearner: empty env range");
  check_ppo_config(config_);
  if (config_.chunk < 1 || config_.slices < 1)
    throw std::invalid_argument("PpoLearner: chunk and slices must be >= 1");
  const int n = num_envs(), t = config_.steps_per_env;
  const size_t s = static_cast<size_t>(n) * t;
  layout_ = make_shard_layout("PpoLearner", config_.shards, placement, n);
  if (static_cast<size_t>(layout_.shard_envs) * t < static_cast<size_t>(config_.minibatches))
    throw std::invalid_argument("PpoLearner: rollout of " + std::to_string(s / layout_.local) +
                                " samples per shard is smaller than " +
                                std::to_string(config_.minibatches) + " minibatches");
  actor_ = Mlp(with_ends(obs_dim_, config_.actor_hidden, action_dim_), config_.activation);
  critic_ = Mlp(with_ends(obs_dim_, config_.critic_hidden, 1), config_.activation);
  actor_.set_bf16(config_.bf16);
  critic_.set_bf16(config_.bf16);
  critic_offset_ = actor_.num_params();
  log_std_offset_ = critic_offset_ + critic_.num_params();
  num_params_ = log_std_offset_ + action_dim_;
  params_.assign(num_params_, 0.0f);
  actor_.init(params_.data(), rng_);
  critic_.init(params_.data() + critic_offset_, rng_);
  for (int j = 0; j < layout_.local; ++j)
    shard_rngs_.emplace_back(seed, shard_stream(group, layout_.first + j));
  if (layout_.shards > 1) {
    fixed_grads_.assign(num_params_ + 1, 0);
    moments_.init(obs_dim_, layout_.local);
    shard_scratch_.reserve(6 * static_cast<size_t>(layout_.local));
  }
  std::fill(params_.begin() + log_std_offset_, params_.end(), std::log(config_.init_noise_std));
  grads_.assign(num_params_, 0.0f);
  adam_.resize(num_params_);
  normalizer_.init(obs_dim_, config_.normalize_obs);

  obs_.assign(s * obs_dim_, 0.0f);
  actions_.assign(s * action_dim_, 0.0f);
  mu_ = actions_;
  logp_.assign(s, 0.0f);
  values_ = rewards_ = dones_ = advantages_ = returns_ = logp_;
  sigma_.assign(action_dim_, 1.0f);
  inv_sigma_.assign(action_dim_, 1.0f);
  last_values_.assign(n, 0.0f);
  noise_.assign(static_cast<size_t>(n) * action_dim_, 0.0f);
  final_obs_.assign(static_cast<size_t>(n) * obs_dim_, 0.0f);
  timeout_envs_.reserve(n);
  permutation_.resize(s);
  for (int k = 0; k < config_.slices; ++k) {
    auto sl = std::make_unique<Slice>();
    const int c = config_.chunk;
    sl->actor_ws.resize(actor_, c);
    sl->critic_ws.resize(critic_, c);
    sl->obs.assign(static_cast<size_t>(c) * obs_dim_, 0.0f);
    sl->actions.assign(static_cast<size_t>(c) * action_dim_, 0.0f);
    sl->old_mu = sl->actions;
    sl->d_mu = sl->actions;
    sl->old_logp.assign(c, 0.0f);
    sl->old_value = sl->returns = sl->adv = sl->d_value = sl->old_logp;
    sl->grads.assign(num_params_, 0.0f);
    slices_.push_back(std::move(sl));
  }
  losses_.assign(loss_names().size(), 0.0);
}

PpoLearner::~PpoLearner() = default;

// Each is the mean over the update's epochs x minibatches (kl: of each minibatch's KL from the
// rollout policy, measured before its step), except entropy (after the update) and
// learning_rate (after the last minibatch). The adaptive schedule moves the rate every
// minibatch, up to x1.5^20 within one update, so a row's kl and learning_rate are not a pair:
// at a fixed 1e-5 the humanoid's KL per update is 3e-5..1e-4, not the ~0.015 rows show at a
// logged 1e-5.
const std::vector<std::string>& PpoLearner::loss_names() const {
  static const std::vector<std::string> names = {
      "surrogate_loss", "value_loss",    "entropy",   "kl",
      "learning_rate",  "clip_fraction", "grad_norm", "bounds_loss"};
  return names;
}

void PpoLearner::act(const BatchEnv& batch, float* actions) {
  const int n = num_envs(), t = step_in_rollout_;
  if (t >= config_.steps_per_env)
    throw std::logic_error("PpoLearner::act: rollout is full; call update() first");
  if (t == 0)
    for (int k = 0; k < action_dim_; ++k) {
      sigma_[k] = std::exp(params_[log_std_offset_ + k]);
      inv_sigma_[k] = 1.0f / sigma_[k];  // as ppo_loss_terms computes it
    }
  const float* obs = batch.obs() + static_cast<size_t>(begin_) * obs_dim_;
  update_normalizer(obs);
  normalizer_.normalize(obs, n, obs_dim_, obs_.data() + static_cast<size_t>(t) * n * obs_dim_);
  forward_rollout_step(t);
  const size_t base = static_cast<size_t>(t) * n;
  const float* log_std = params_.data() + log_std_offset_;
  double log_std_sum = 0;
  for (int k = 0; k < action_dim_; ++k) log_std_sum += log_std[k];
  float* out = actions + static_cast<size_t>(begin_) * action_dim_;
  for (int i = 0; i < n; ++i) {
    const size_t row = (base + i) * action_dim_;
    Rng& rng = shard_rng(i / layout_.shard_envs);
    for (int k = 0; k < action_dim_; ++k) {
      float a = mu_[row + k] + sigma_[k] * rng.normal();
      actions_[row + k] = a;
      out[static_cast<size_t>(i) * action_dim_ + k] = a;
    }
    logp_[base + i] = gaussian_log_prob(actions_.data() + row, mu_.data() + row, inv_sigma_.data(),
                                        log_std_sum, action_dim_);
  }
}

// Shards one after another, each in chunks from its own first env (as on its own rank).
void PpoLearner::forward_rollout_step(int t) {
  // Captured by reference: a closure of at most 16 bytes lives inside std::function, so the
  // rollout allocates nothing.
  struct Step {
    int slices, t, lo, hi;
  } step{slice_count(layout_.shard_envs), t, 0, 0};
  for (int j = 0; j < layout_.local; ++j) {
    step.lo = j * layout_.shard_envs;
    step.hi = step.lo + layout_.shard_envs;
    pool_.parallel_for(step.slices, 1, [this, &step](int64_t b, int64_t e) {
      for (int64_t s = b; s < e; ++s)
        infer_slice(static_cast<int>(s), step.slices, step.t, step.lo, step.hi);
    });
  }
}

// The normaliser sees each step's obs of all envs; with shards, as S batches whose moments are
// gathered and folded in shard order (the same on every rank).
void PpoLearner::update_normalizer(const float* obs) {
  if (layout_.shards == 1 || !normalizer_.enabled)
    normalizer_.update(obs, num_envs(), obs_dim_);
  else
    update_normalizer_sharded(normalizer_, obs, layout_, moments_);
}

// At most config_.slices slices of whole chunks (never by thread count, so sums stay in a fixed
// order).
int PpoLearner::slice_count(int samples) const {
  const int chunks = (samples + config_.chunk - 1) / config_.chunk;
  return std::min(config_.slices, chunks);
}

// Chunks s, s + slices, ... of rollout step t's envs [lo, hi): actor means and critic values.
void PpoLearner::infer_slice(int s, int slices, int t, int lo, int hi) {
  Slice& sl = *slices_[s];
  const int chunk = config_.chunk, n = num_envs();
  const float* params = params_.data();
  const size_t base = static_cast<size_t>(t) * n;
  for (int c0 = lo + s * chunk; c0 < hi; c0 += slices * chunk) {
    int c = std::min(chunk, hi - c0);
    const float* x = obs_.data() + (base + c0) * obs_dim_;
    const float* mu = mlp_forward(actor_, params, x, c, sl.actor_ws);
    std::copy(mu, mu + static_cast<size_t>(c) * action_dim_,
              mu_.data() + (base + c0) * action_dim_);
    const float* v = mlp_forward(critic_, params + critic_offset_, x, c, sl.critic_ws);
    std::copy(v, v + c, values_.data() + base + c0);
  }
}

// Slice s of `slices` of the minibatch `indices` (m samples): its loss sums and its share of the
// gradient, into the slice's own buffers (update_minibatch adds them in slice order).
void PpoLearner::update_slice(int s, int slices, const uint32_t* indices, int m, float weight) {
  Slice& sl = *slices_[s];
  const int chunk = config_.chunk;
  const float* params = params_.data();
  std::fill(sl.grads.begin(), sl.grads.end(), 0.0f);
  sl.sums = PpoLossSums{};
  const int lo = static_cast<int>(static_cast<int64_t>(s) * m / slices);
  const int hi = static_cast<int>(static_cast<int64_t>(s + 1) * m / slices);
  for (int c0 = lo; c0 < hi; c0 += chunk) {
    const int c = std::min(chunk, hi - c0);
    for (int j = 0; j < c; ++j) {
      uint32_t idx = indices[c0 + j];
      copy_column(obs_.data(), obs_dim_, idx, sl.obs.data(), j);
      copy_column(actions_.data(), action_dim_, idx, sl.actions.data(), j);
      copy_column(mu_.data(), action_dim_, idx, sl.old_mu.data(), j);
      sl.old_logp[j] = logp_[idx];
      sl.old_value[j] = values_[idx];
      sl.returns[j] = returns_[idx];
      sl.adv[j] = advantages_[idx];
    }
    const float* mu = mlp_forward(actor_, params, sl.obs.data(), c, sl.actor_ws);
    const float* v = mlp_forward(critic_, params + critic_offset_, sl.obs.data(), c, sl.critic_ws);
    PpoLossInput in;
    in.action_dim = action_dim_;
    in.action_bound = spec_.action_bound;
    in.count = c;
    in.mu = mu;
    in.log_std = params + log_std_offset_;
    in.value = v;
    in.actions = sl.actions.data();
    in.old_mu = sl.old_mu.data();
    in.old_sigma = sigma_.data();
    in.old_logp = sl.old_logp.data();
    in.old_value = sl.old_value.data();
    in.returns = sl.returns.data();
    in.advantages = sl.adv.data();
    ppo_loss_terms(config_, in, weight, sl.d_mu.data(), sl.d_value.data(),
                   sl.grads.data() + log_std_offset_, sl.sums);
    mlp_backward(actor_, params, sl.obs.data(), sl.d_mu.data(), c, sl.actor_ws, sl.grads.data(),
                 nullptr);
    mlp_backward(critic_, params + critic_offset_, sl.obs.data(), sl.d_value.data(), c,
                 sl.critic_ws, sl.grads.data() + critic_offset_, nullptr);
  }
}

void PpoLearner::bootstrap_timeouts(const BatchEnv& batch) {
  const int n = num_envs();
  const size_t base = static_cast<size_t>(step_in_rollout_) * n;
  timeout_envs_.clear();
  for (int i = 0; i < n; ++i)
    if (batch.truncated()[begin_ + i] && !batch.terminated()[begin_ + i])
      timeout_envs_.push_back(i);
  if (timeout_envs_.empty()) return;
  Slice& sl = *slices_[0];
  const size_t chunk = static_cast<size_t>(config_.chunk);
  // Chunks never span two shards (each shard's chunks as on its own rank).
  for (size_t c0 = 0; c0 < timeout_envs_.size();) {
    const int shard = timeout_envs_[c0] / layout_.shard_envs;
    size_t c1 = c0;
    while (c1 < timeout_envs_.size() && c1 - c0 < chunk &&
           timeout_envs_[c1] / layout_.shard_envs == shard)
      ++c1;
    const int c = static_cast<int>(c1 - c0);
    for (int j = 0; j < c; ++j) {
      int env = begin_ + timeout_envs_[c0 + j];
      normalizer_.normalize(batch.final_obs() + static_cast<size_t>(env) * obs_dim_, 1, obs_dim_,
                            sl.obs.data() + static_cast<size_t>(j) * obs_dim_);
    }
    const float* v =
        mlp_forward(critic_, params_.data() + critic_offset_, sl.obs.data(), c, sl.critic_ws);
    for (int j = 0; j < c; ++j) rewards_[base + timeout_envs_[c0 + j]] += config_.gamma * v[j];
    c0 = c1;
  }
}

void PpoLearner::observe(const BatchEnv& batch) {
  const int n = num_envs(), t = step_in_rollout_;
  const size_t base = static_cast<size_t>(t) * n;
  for (int i = 0; i < n; ++i) {
    rewards_[base + i] = config_.reward_scale * batch.reward()[begin_ + i];
    dones_[base + i] = batch.done(begin_ + i) ? 1.0f : 0.0f;
  }
  if (config_.bootstrap_timeouts) bootstrap_timeouts(batch);
  env_steps_ += static_cast<int64_t>(n) / layout_.local * layout_.shards;  // all ranks' envs
  step_in_rollout_ = t + 1;
  if (step_in_rollout_ < config_.steps_per_env) return;
  // V of the obs after the last step (stats not updated: they count it at the next act()).
  Slice& sl = *slices_[0];
  const float* obs = batch.obs() + static_cast<size_t>(begin_) * obs_dim_;
  for (int c0 = 0; c0 < n;) {
    const int c = std::min(config_.chunk, (c0 / layout_.shard_envs + 1) * layout_.shard_envs - c0);
    normalizer_.normalize(obs + static_cast<size_t>(c0) * obs_dim_, c, obs_dim_, sl.obs.data());
    const float* v =
        mlp_forward(critic_, params_.data() + critic_offset_, sl.obs.data(), c, sl.critic_ws);
    std::copy(v, v + c, last_values_.data() + c0);
    c0 += c;
  }
}

// The gradient of `m` samples (`indices`) into grads_, each weighted by `weight`; the loss
// sums into `sums`. Slices in parallel, summed in slice order.
void PpoLearner::minibatch_gradient(const uint32_t* indices, int m, float weight,
                                    PpoLossSums& sums) {
  const int slices = slice_count(m);
  // Captured by reference: a closure of at most 16 bytes lives inside std::function, so the
  // update allocates nothing.
  struct Minibatch {
    const uint32_t* indices;
    int m, slices;
    float weight;
  } mb{indices, m, slices, weight};
  pool_.parallel_for(slices, 1, [this, &mb](int64_t b, int64_t e) {
    for (int64_t s = b; s < e; ++s)
      update_slice(static_cast<int>(s), mb.slices, mb.indices, mb.m, mb.weight);
  });
  std::copy(slices_[0]->grads.begin(), slices_[0]->grads.end(), grads_.begin());
  sums = slices_[0]->sums;
  for (int s = 1; s < slices; ++s) {
    const float* g = slices_[s]->grads.data();
    for (size_t k = 0; k < num_params_; ++k) grads_[k] += g[k];
    sums.add(slices_[s]->sums);
  }
  last_flops_ += static_cast<double>(slices - 1) * num_params_;
}

// Minibatch b of every shard (m_shard samples each): gradients summed in fixed point over the
// local shards and then over the ranks; loss sums gathered and folded in shard order.
void PpoLearner::combine_shards(int b, int m_shard, float weight, PpoLossSums& sums) {
  constexpr size_t kSums = 6;
  std::fill(fixed_grads_.begin(), fixed_grads_.end(), 0);
  shard_scratch_.assign(kSums * layout_.local, 0.0);
  const size_t shard_samples = static_cast<size_t>(layout_.shard_envs) * config_.steps_per_env;
  for (int j = 0; j < layout_.local; ++j) {
    PpoLossSums part;
    minibatch_gradient(permutation_.data() + j * shard_samples + static_cast<size_t>(b) * m_shard,
                       m_shard, weight, part);
    add_fixed_point(grads_.data(), num_params_, fixed_grads_.data());
    double* out = shard_scratch_.data() + kSums * j;
    out[0] = part.surrogate, out[1] = part.value, out[2] = part.kl, out[3] = part.clipped;
    out[4] = part.bounds, out[5] = part.max_abs_log_ratio;
  }
  if (layout_.collective) allreduce_fixed_point(fixed_grads_.data(), fixed_grads_.size());
  from_fixed_point(fixed_grads_.data(), num_params_, grads_.data());
  const std::vector<double>& all = gather_shards(layout_, shard_scratch_, shard_gathered_);
  sums = PpoLossSums{};
  for (int g = 0; g < layout_.shards; ++g) {
    const double* in = all.data() + kSums * g;
    sums.add(PpoLossSums{in[0], in[1], in[2], in[3], in[4], in[5]});
  }
}

// Minibatch b: m samples in all (m / shards from each shard).
void PpoLearner::update_minibatch(int b, int m) {
  const float weight = 1.0f / static_cast<float>(m);
  PpoLossSums sums;
  if (layout_.shards == 1)
    minibatch_gradient(permutation_.data() + static_cast<size_t>(b) * m, m, weight, sums);
  else
    combine_shards(b, m / layout_.shards, weight, sums);
  double kl_mean = sums.kl / m;
  if (first_minibatch_) {
    first_kl_ = kl_mean;
    first_max_log_ratio_ = sums.max_abs_log_ratio;
    first_minibatch_ = false;
  }
  if (config_.adaptive_lr && config_.desired_kl > 0) {
    if (kl_mean > config_.desired_kl * 2.0)
      lr_ = std::max(1e-5f, lr_ / 1.5f);
    else if (kl_mean < config_.desired_kl / 2.0 && kl_mean > 0.0)
      lr_ = std::min(1e-2f, lr_ * 1.5f);
  }
  for (int k = 0; k < action_dim_; ++k) grads_[log_std_offset_ + k] -= config_.entropy_coef;
  double norm = config_.max_grad_norm > 0
                    ? clip_grad_norm(grads_.data(), num_params_, config_.max_grad_norm)
                    : grad_norm(grads_.data(), num_params_);
  adam_step(params_.data(), grads_.data(), num_params_, lr_, AdamConfig{}, adam_);
  losses_[0] += sums.surrogate / m;
  losses_[1] += sums.value / m;
  losses_[3] += kl_mean;
  losses_[5] += sums.clipped / m;
  losses_[6] += norm;
  losses_[7] += sums.bounds / m;
  last_flops_ += 3.0 * num_params_ + kAdamFlopsPerParam * num_params_;
}

void PpoLearner::normalize_advantages() {
  const int n = num_envs(), t = config_.steps_per_env;
  const size_t s = static_cast<size_t>(n) * t;
  double mean = 0, sq = 0;
  size_t total = s;
  if (layout_.shards == 1) {
    for (size_t k = 0; k < s; ++k) mean += advantages_[k];
    mean /= s;
    for (size_t k = 0; k < s; ++k) sq += (advantages_[k] - mean) * (advantages_[k] - mean);
  } else {
    // Each shard's sum over its own samples (step-major), folded in shard order.
    auto fold = [&](auto term) {
      shard_scratch_.assign(layout_.local, 0.0);
      for (int j = 0; j < layout_.local; ++j)
        for (int step = 0; step < t; ++step)
          for (int i = j * layout_.shard_envs; i < (j + 1) * layout_.shard_envs; ++i)
            shard_scratch_[j] += term(advantages_[static_cast<size_t>(step) * n + i]);
      const std::vector<double>& all = gather_shards(layout_, shard_scratch_, shard_gathered_);
      double sum = 0;
      for (double v : all) sum += v;
      return sum;
    };
    total = static_cast<size_t>(layout_.shard_envs) * t * layout_.shards;
    mean = fold([](float a) { return static_cast<double>(a); }) / total;
    sq = fold([mean](float a) { return (a - mean) * (a - mean); });
  }
  double std = total > 1 ? std::sqrt(sq / (total - 1)) : 0.0;
  float fm = static_cast<float>(mean), inv = static_cast<float>(1.0 / (std + 1e-8));
  for (size_t k = 0; k < s; ++k) advantages_[k] = (advantages_[k] - fm) * inv;
}

// One permutation per update, reused by every epoch (rsl_rl's mini_batch_generator); with
// shards, one per shard over its own samples (step-major), from its own stream, stored shard
// after shard.
void PpoLearner::shuffle() {
  const int n = num_envs(), t = config_.steps_per_env;
  const size_t per_shard = static_cast<size_t>(layout_.shard_envs) * t;
  for (int j = 0; j < layout_.local; ++j) {
    uint32_t* p = permutation_.data() + j * per_shard;
    for (size_t k = 0; k < per_shard; ++k)
      p[k] = static_cast<uint32_t>((k / layout_.shard_envs) * n + j * layout_.shard_envs +
                                   k % layout_.shard_envs);
    Rng& rng = shard_rng(j);
    for (size_t k = per_shard - 1; k > 0; --k)
      std::swap(p[k], p[rng.below(static_cast<uint32_t>(k + 1))]);
  }
}

void PpoLearner::update() {
  if (!update_due()) throw std::logic_error("PpoLearner::update: the rollout is not complete");
  const int n = num_envs(), t = config_.steps_per_env;
  const size_t s = static_cast<size_t>(n) * t;
  compute_gae(t, n, config_.gamma, config_.lambda, rewards_.data(), dones_.data(), values_.data(),
              last_values_.data(), advantages_.data(), returns_.data());
  normalize_advantages();
  shuffle();
  // Minibatch size over all shards (and ranks).
  const int m = static_cast<int>(s / layout_.local / config_.minibatches) * layout_.shards;
  std::fill(losses_.begin(), losses_.end(), 0.0);
  last_flops_ = 0;
  first_minibatch_ = true;
  for (int e = 0; e < config_.epochs; ++e)
    for (int b = 0; b < config_.minibatches; ++b) update_minibatch(b, m);
  const double passes = static_cast<double>(config_.epochs) * config_.minibatches;
  for (double& l : losses_) l /= passes;
  losses_[2] = gaussian_entropy(params_.data() + log_std_offset_, action_dim_);
  losses_[4] = lr_;
  last_samples_ = passes * (m / layout_.shards) * layout_.local;  // this process's samples
  const double per_sample = actor_.forward_flops_per_sample() +
                            actor_.backward_flops_per_sample(false) +
                            critic_.forward_flops_per_sample() +
                            critic_.backward_flops_per_sample(false) + 30.0 * action_dim_ + 20;
  last_flops_ += per_sample * last_samples_;
  step_in_rollout_ = 0;
  ++updates_;
}

void PpoLearner::fill_synthetic_rollout(uint64_t seed) {
  Rng r(seed, 99);
  for (float& x : obs_) x = r.normal();
  for (size_t k = 0; k < actions_.size(); ++k) {
    mu_[k] = 0.3f * r.normal();
    actions_[k] = mu_[k] + r.normal();
  }
  for (size_t k = 0; k < logp_.size(); ++k) {
    logp_[k] = -0.5f * action_dim_ * 2.0f + 0.1f * r.normal();
    values_[k] = r.normal();
    rewards_[k] = r.normal();
    dones_[k] = r.uniform() < 0.02f ? 1.0f : 0.0f;
  }
  for (float& v : last_values_) v = r.normal();
  for (int k = 0; k < action_dim_; ++k) sigma_[k] = inv_sigma_[k] = 1.0f;
  step_in_rollout_ = config_.steps_per_env;
}

Policy PpoLearner::policy() const {
  return make_policy(Algo::kPpo, spec_, actor_, params_.data(), normalizer_,
                     params_.data() + log_std_offset_);
}

void PpoLearner::checkpoint_fields(CheckpointFields& f, bool exact_resume) {
  persist_shape(f, "ppo.actor", "actor", actor_);
  persist_shape(f, "ppo.critic", "critic", critic_);
  f.vector("ppo.params", params_);
  persist(f, "ppo.norm", normalizer_);
  // A fine-tune carries these as rsl_rl's resume does: the optimiser's moments and the adaptive
  // learning rate go on, so the first steps of a fine-tune are not Adam's bias-corrected sign
  // steps of size lr on every parameter (a large jump of a trained policy).
  persist(f, "ppo.adam", adam_);
  float lr = lr_;
  f.value("ppo.lr", lr);
  if (exact_resume || config_.adaptive_lr) lr_ = lr;
  if (!exact_resume) return;
  persist(f, "ppo.rng", rng_);
  if (layout_.shards > 1) persist_shard_rngs(f);
  f.value("ppo.env_steps", env_steps_);
  f.value("ppo.updates", updates_);
}

void PpoLearner::persist_shard_rngs(CheckpointFields& f) {
  std::vector<uint64_t> all(static_cast<size_t>(layout_.shards) * 4);
  if (!f.loading()) {
    std::vector<std::string> mine;
    for (int j = 0; j < layout_.local; ++j) {
      const std::array<uint64_t, 4> v = rng_words(shard_rng(j));
      mine.emplace_back(reinterpret_cast<const char*>(v.data()), sizeof v);
    }
    const std::vector<std::string> every = gather_shard_bytes(layout_, mine);
    for (size_t g = 0; g < every.size(); ++g) std::memcpy(all.data() + 4 * g, every[g].data(), 32);
  }
  f.vector("ppo.shard_rngs", all);
  if (!f.loading()) return;
  for (int j = 0; j < layout_.local; ++j)
    shard_rng(j) = rng_from_words(all.data() + 4 * (layout_.first + j), f, "ppo.shard_rngs");
}

void PpoLearner::save(const std::string& path) const {
  if (step_in_rollout_ != 0)
    throw std::logic_error("PpoLearner::save: checkpoints are taken between iterations (" +
                           std::to_string(step_in_rollout_) + " rollout steps pending)");
  // Data-parallel ranks apply the same steps to the same parameters; a checkpoint checks it.
  if (layout_.collective)
    check_ranks_agree({{params_.data(), params_.size() * sizeof(float)},
                       {normalizer_.mean.data(), normalizer_.mean.size() * sizeof(double)}});
  auto* self = const_cast<PpoLearner*>(this);  // writing the fields changes nothing
  save_learner_checkpoint(
      path, Algo::kPpo, spec_, policy(),
      [self](CheckpointFields& f) { self->checkpoint_fields(f, true); }, layout_.collective);
}

void PpoLearner::load(const std::string& path) {
  load_learner_checkpoint(
      path, Algo::kPpo, spec_, [this](CheckpointFields& f) { checkpoint_fields(f, true); },
      layout_.collective);
  step_in_rollout_ = 0;
}

void PpoLearner::init_from(const std::string& path) {
  load_learner_checkpoint(
      path, Algo::kPpo, spec_, [this](CheckpointFields& f) { checkpoint_fields(f, false); },
      layout_.collective);
  normalizer_.enabled = normalizer_.enabled || config_.normalize_obs;
}

namespace {

// With each field's valid range (check_ppo_config). A zero desired_kl or max_grad_norm turns
// the adaptive learning rate or the gradient clipping off; zero coefficients drop their term.
const std::vector<ConfigOption<PpoConfig>>& ppo_options() {
  static const std::vector<ConfigOption<PpoConfig>> options = {
      {"init_noise_std", &PpoConfig::init_noise_std, {}, {}, {}, {0, kUnbounded, true}},
      {"steps_per_env", nullptr, &PpoConfig::steps_per_env, {}, {}, {1}},
      {"epochs", nullptr, &PpoConfig::epochs, {}, {}, {1}},
      {"minibatches", nullptr, &PpoConfig::minibatches, {}, {}, {1}},
      {"clip", &PpoConfig::clip, {}, {}, {}, {0, kUnbounded, true}},
      {"clipped_value_loss", nullptr, nullptr, nullptr, &PpoConfig::clipped_value_loss},
      {"value_coef", &PpoConfig::value_coef, {}, {}, {}, {0}},
      {"entropy_coef", &PpoConfig::entropy_coef, {}, {}, {}, {0}},
      {"bounds_loss_coef", &PpoConfig::bounds_loss_coef, {}, {}, {}, {0}},
      {"learning_rate", &PpoConfig::learning_rate, {}, {}, {}, {0, kUnbounded, true}},
      {"adaptive_lr", nullptr, nullptr, nullptr, &PpoConfig::adaptive_lr},
      {"desired_kl", &PpoConfig::desired_kl, {}, {}, {}, {0}},
      {"gamma", &PpoConfig::gamma, {}, {}, {}, {0, 1}},
      {"lambda", &PpoConfig::lambda, {}, {}, {}, {0, 1}},
      {"max_grad_norm", &PpoConfig::max_grad_norm, {}, {}, {}, {0}},
      {"normalize_obs", nullptr, nullptr, nullptr, &PpoConfig::normalize_obs},
      {"bootstrap_timeouts", nullptr, nullptr, nullptr, &PpoConfig::bootstrap_timeouts},
      {"reward_scale", &PpoConfig::reward_scale, {}, {}, {}, {0, kUnbounded, true}},
      {"bf16", nullptr, nullptr, nullptr, &PpoConfig::bf16},
  };
  return options;
}

}  // namespace

std::vector<std::string> ppo_option_names() {
  return option_names(ppo_options());
}

void check_ppo_config(const PpoConfig& config) {
  check_option_ranges(config, ppo_options(), "PPO");
}

void set_ppo_option(PpoConfig& config, const std::string& assignment) {
  set_option(config, ppo_options(), "--ppo", assignment);
}

}  // namespace curricullm
