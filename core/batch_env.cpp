#include "core/batch_env.h"

#include "core/clock.h"
#include "core/kernel_guard.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

namespace curricullm {

BatchEnv::BatchEnv(std::unique_ptr<EnvInstances> envs, ThreadPool& pool, BatchConfig config)
    : envs_(std::move(envs)), pool_(pool), config_(config) {
  if (!envs_) throw std::invalid_argument("BatchEnv: no env instances given");
  num_envs_ = envs_->num_envs();
  if (num_envs_ <= 0)
    throw std::invalid_argument("BatchEnv: num_envs must be >= 1 (got " +
                                std::to_string(num_envs_) + ")");
  if (config_.block_size <= 0)
    throw std::invalid_argument("BatchEnv: block_size must be >= 1 (got " +
                                std::to_string(config_.block_size) + ")");
  const EnvSpec& s = spec();
  target_goals_ = s.target_ranges();
  rngs_.reserve(num_envs_);
  for (int i = 0; i < num_envs_; ++i) rngs_.emplace_back(config_.seed, static_cast<uint64_t>(i));
  state_ = ColumnStore(s.schema.num_columns(), num_envs_);
  final_state_ = ColumnStore(s.schema.num_columns(), num_envs_);
  obs_.assign(static_cast<size_t>(num_envs_) * s.obs_dim(), 0.0f);
  final_obs_ = obs_;
  reward_.assign(num_envs_, 0.0f);
  reward_bonus_.assign(num_envs_, 0.0f);
  clamped_actions_.assign(static_cast<size_t>(num_envs_) * s.action_dim, 0.0f);
  terminated_.assign(num_envs_, 0);
  truncated_.assign(num_envs_, 0);
  success_.assign(num_envs_, 0);
  ever_success_.assign(num_envs_, 0);
  episode_return_.assign(num_envs_, 0.0f);
  episode_length_.assign(num_envs_, 0);
  last_episode_.assign(num_envs_, EpisodeRecord{});
  last_metrics_.assign(static_cast<size_t>(num_envs_) * s.metric_names.size(), 0.0f);
  int blocks = (num_envs_ + config_.block_size - 1) / config_.block_size;
  block_finished_.assign(blocks, 0);
  block_nonfinite_.assign(blocks, 0);
  block_fault_.assign(blocks, BlockFault{});
  block_seconds_.assign(blocks, StageSeconds{});
  set_groups({EnvGroup{num_envs_, nullptr, {}}});
}

void BatchEnv::set_groups(std::vector<EnvGroup> groups) {
  if (groups.empty()) throw std::invalid_argument("BatchEnv::set_groups: no groups given");
  int total = 0;
  size_t dims = spec().goal_space.size();
  for (size_t g = 0; g < groups.size(); ++g) {
    if (groups[g].num_envs <= 0)
      throw std::invalid_argument("BatchEnv::set_groups: group " + std::to_string(g) + " has " +
                                  std::to_string(groups[g].num_envs) + " envs (must be >= 1)");
    const GoalRanges& r = groups[g].goals;
    if (!(r.lo.empty() && r.hi.empty()) && (r.lo.size() != dims || r.hi.size() != dims))
      throw std::invalid_argument("BatchEnv::set_groups: group " + std::to_string(g) + " has " +
                                  std::to_string(r.lo.size()) + " goal ranges, env '" +
                                  spec().name + "' has " + std::to_string(dims));
    total += groups[g].num_envs;
  }
  if (total != num_envs_)
    throw std::invalid_argument("BatchEnv::set_groups: group sizes sum to " +
                                std::to_string(total) + ", batch has " + std::to_string(num_envs_) +
                                " envs");
  groups_ = std::move(groups);
  group_begins_.clear();
  env_group_.assign(num_envs_, 0);
  int begin = 0;
  for (size_t g = 0; g < groups_.size(); ++g) {
    group_begins_.push_back(begin);
    for (int i = begin; i < begin + groups_[g].num_envs; ++i) env_group_[i] = static_cast<int>(g);
    begin += groups_[g].num_envs;
  }
}

void BatchEnv::set_reward(RewardKernelFn reward, GoalRanges goals) {
  set_groups({EnvGroup{num_envs_, reward, std::move(goals)}});
}

int BatchEnv::group_of(int env) const {
  return env_group_.at(env);
}

const GoalRanges& BatchEnv::goals_of(int env) const {
  const GoalRanges& r = groups_[env_group_[env]].goals;
  return r.lo.empty() ? target_goals_ : r;
}

void BatchEnv::reset_env(int env) {
  envs_->reset(env, rngs_[env], goals_of(env));
  episode_return_[env] = 0.0f;
  episode_length_[env] = 0;
  ever_success_[env] = 0;
  StateRow row(state_, spec().schema, env);
  envs_->write_state(env, row);
  envs_->write_obs(env, obs_.data() + static_cast<size_t>(env) * obs_dim());
}

RewardKernelFault::RewardKernelFault(int group, int begin, int end, int signal)
    : std::runtime_error("reward kernel of env group " + std::to_string(group) + " stopped with " +
                         describe_fault_signal(signal) + " on envs [" + std::to_string(begin) +
                         ", " + std::to_string(end) + ")"),
      group(group),
      begin(begin),
      end(end),
      signal(signal) {}

void BatchEnv::reset() {
  pool_.parallel_for(num_envs_, config_.block_size, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) reset_env(static_cast<int>(i));
  });
  std::fill(terminated_.begin(), terminated_.end(), 0);
  std::fill(truncated_.begin(), truncated_.end(), 0);
  std::fill(success_.begin(), success_.end(), 0);
  std::fill(reward_.begin(), reward_.end(), 0.0f);
}

void BatchEnv::step(std::span<const float> actions) {
  const int a_dim = action_dim();
  const size_t expected = static_cast<size_t>(num_envs_) * a_dim;
  if (actions.size() != expected)
    throw std::invalid_argument("BatchEnv::step: expected " + std::to_string(num_envs_) + " x " +
                                std::to_string(a_dim) + " = " + std::to_string(expected) +
                                " actions, got " + std::to_string(actions.size()));
  const float bound = spec().action_bound;
  for (size_t k = 0; k < expected; ++k) {
    float a = actions[k];
    if (!std::isfinite(a))
      throw std::invalid_argument("BatchEnv::step: action " + std::to_string(k % a_dim) +
                                  " of env " + std::to_string(k / a_dim) + " is " +
                                  (std::isnan(a) ? "NaN" : "infinite"));
    clamped_actions_[k] = std::clamp(a, -bound, bound);
  }
  const int block = config_.block_size;
  pool_.parallel_for(num_envs_, block, [&](int64_t begin, int64_t end) {
    int b = static_cast<int>(begin / block);
    block_seconds_[b] = StageSeconds{};
    step_block(static_cast<int>(begin), static_cast<int>(end), clamped_actions_.data(),
               block_seconds_[b], block_finished_[b], block_nonfinite_[b], block_fault_[b]);
  });
  for (const BlockFault& f : block_fault_)
    if (f.signal != 0) throw RewardKernelFault(f.group, f.begin, f.end, f.signal);
  for (size_t b = 0; b < block_seconds_.size(); ++b) {
    stage_seconds_.physics += block_seconds_[b].physics;
    stage_seconds_.features += block_seconds_[b].features;
    stage_seconds_.reward += block_seconds_[b].reward;
    stage_seconds_.bookkeeping += block_seconds_[b].bookkeeping;
    episodes_finished_ += block_finished_[b];
    nonfinite_rewards_ += block_nonfinite_[b];
  }
}

void BatchEnv::step_block(int begin, int end, const float* actions, StageSeconds& seconds,
                          int64_t& finished, int64_t& nonfinite, BlockFault& fault) {
  using clock = std::chrono::steady_clock;
  const EnvSpec& s = spec();
  const int a_dim = s.action_dim, o_dim = s.obs_dim();
  finished = 0;
  nonfinite = 0;
  fault = BlockFault{};

  auto t0 = clock::now();
  for (int i = begin; i < end; ++i)
    envs_->step(i, actions + static_cast<size_t>(i) * a_dim, rngs_[i], goals_of(i));
  seconds.physics += seconds_since(t0);

  auto t1 = clock::now();
  EnvStatus status_buf[256];
  std::vector<EnvStatus> status_heap;
  EnvStatus* status = status_buf;
  if (end - begin > 256) status_heap.resize(end - begin), status = status_heap.data();
  for (int i = begin; i < end; ++i) {
    StateRow row(state_, s.schema, i);
    envs_->write_state(i, row);
    status[i - begin] = envs_->status(i);
  }
  seconds.features += seconds_since(t1);

  auto t2 = clock::now();
  for (int i = begin; i < end;) {  // one kernel call per group segment of the block
    int g = env_group_[i];
    int seg_end = std::min(end, group_begins_[g] + groups_[g].num_envs);
    if (groups_[g].reward) {
      int signal =
          call_guarded(groups_[g].reward, state_.column_pointers(), i, seg_end, reward_.data());
      if (signal != 0) {
        fault = BlockFault{signal, g, i, seg_end};
        return;
      }
    } else
      std::fill(reward_.begin() + i, reward_.begin() + seg_end, 0.0f);
    i = seg_end;
  }
  seconds.reward += seconds_since(t2);

  auto t3 = clock::now();
  for (int i = begin; i < end; ++i) {
    const EnvStatus& st = status[i - begin];
    reward_bonus_[i] = st.reward_bonus;
    float r = reward_[i] + st.reward_bonus;
    if (!std::isfinite(r)) r = 0.0f, ++nonfinite;
    reward_[i] = r;
    episode_return_[i] += r;
    episode_length_[i] += 1;
    success_[i] = st.success;
    ever_success_[i] |= st.success;
    bool term = st.cause != kCauseRunning;
    bool trunc = !term && episode_length_[i] >= s.max_episode_steps;
    terminated_[i] = term;
    truncated_[i] = trunc;
    float* obs = obs_.data() + static_cast<size_t>(i) * o_dim;
    envs_->write_obs(i, obs);
    if (term || trunc) {
      std::copy(obs, obs + o_dim, final_obs_.data() + static_cast<size_t>(i) * o_dim);
      last_episode_[i] = EpisodeRecord{episode_return_[i], episode_length_[i],
                                       term ? st.cause : static_cast<uint8_t>(kCauseTimeout),
                                       st.success, static_cast<bool>(ever_success_[i])};
      if (!s.metric_names.empty())
        envs_->episode_metrics(
            i, last_metrics_.data() + static_cast<size_t>(i) * s.metric_names.size());
      for (int c = 0; c < state_.num_columns(); ++c) final_state_.at(c, i) = state_.at(c, i);
      ++finished;
      reset_env(i);
    }
  }
  seconds.bookkeeping += seconds_since(t3);
}

std::vector<RngState> BatchEnv::rng_states() const {
  std::vector<RngState> out;
  out.reserve(rngs_.size());
  for (const Rng& r : rngs_) out.push_back(r.state());
  return out;
}

void BatchEnv::set_rng_states(const std::vector<RngState>& states) {
  if (states.size() != rngs_.size())
    throw std::invalid_argument("BatchEnv::set_rng_states: got " + std::to_string(states.size()) +
                                " states for " + std::to_string(rngs_.size()) + " envs");
  for (size_t i = 0; i < states.size(); ++i) rngs_[i] = Rng(states[i]);
}

}  // namespace curricullm
