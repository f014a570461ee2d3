#include "learners/replay.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>

#include "core/kernel_guard.h"

namespace curricullm {

void SampledBatch::resize(int o, int a, int b) {
  obs.assign(static_cast<size_t>(o) * b, 0.0f);
  next_obs = obs;
  actions.assign(static_cast<size_t>(a) * b, 0.0f);
  rewards.assign(b, 0.0f);
  terminated = rewards;
}

void ReplayBuffer::init(int o, int a, int n, int64_t capacity) {
  obs_dim_ = o, action_dim_ = a, num_envs_ = n;
  slots_ = std::max<int64_t>(1, capacity / n);
  pos_ = 0, full_ = false, finished_episodes_ = 0;
  const size_t rows = static_cast<size_t>(slots_) * n;
  obs_.assign(rows * o, 0.0f);
  next_obs_ = obs_;
  actions_.assign(rows * a, 0.0f);
  rewards_.assign(rows, 0.0f);
  terminated_ = rewards_;
  ep_start_.assign(rows, 0);
  ep_length_.assign(rows, 0);
  current_start_.assign(n, 0);
}

void ReplayBuffer::prepare_slot() {
  for (int i = 0; i < num_envs_; ++i) {
    int64_t row = pos_ * num_envs_ + i;
    int32_t len = ep_length_[row];
    if (len == 0) continue;
    int64_t start = ep_start_[row];
    for (int32_t k = 0; k < len; ++k) ep_length_[((start + k) % slots_) * num_envs_ + i] = 0;
  }
}

void ReplayBuffer::commit(const float* rewards, const uint8_t* terminated, const uint8_t* done) {
  for (int i = 0; i < num_envs_; ++i) {
    int64_t row = pos_ * num_envs_ + i;
    rewards_[row] = rewards[i];
    terminated_[row] = terminated[i] ? 1.0f : 0.0f;
    ep_start_[row] = current_start_[i];
    ep_length_[row] = 0;
    if (done[i]) {
      int64_t start = current_start_[i];
      int32_t len = static_cast<int32_t>((pos_ - start + slots_) % slots_ + 1);
      for (int32_t k = 0; k < len; ++k) ep_length_[((start + k) % slots_) * num_envs_ + i] = len;
      current_start_[i] = static_cast<int32_t>((pos_ + 1) % slots_);
      ++finished_episodes_;
    }
  }
  pos_ += 1;
  if (pos_ == slots_) pos_ = 0, full_ = true;
}

void ReplayBuffer::copy_transition(int64_t row, int j, SampledBatch& out) const {
  const size_t o = obs_dim_, a = action_dim_;
  std::copy_n(obs_.data() + row * o, o, out.obs.data() + j * o);
  std::copy_n(next_obs_.data() + row * o, o, out.next_obs.data() + j * o);
  std::copy_n(actions_.data() + row * a, a, out.actions.data() + j * a);
  out.rewards[j] = rewards_[row];
  out.terminated[j] = terminated_[row];
}

void ReplayBuffer::sample(int batch, Rng& rng, SampledBatch& out) const {
  const int64_t filled = filled_slots();
  if (filled == 0) throw std::logic_error("ReplayBuffer::sample: the buffer is empty");
  for (int j = 0; j < batch; ++j) {
    int64_t slot = static_cast<int64_t>(rng.uniform_double() * filled);
    int env = static_cast<int>(rng.below(static_cast<uint32_t>(num_envs_)));
    copy_transition(slot * num_envs_ + env, j, out);
  }
}

int64_t ReplayBuffer::pick_valid_row(Rng& rng) const {
  const int64_t filled = filled_slots();
  for (int attempt = 0; attempt < 100000; ++attempt) {
    int64_t slot = static_cast<int64_t>(rng.uniform_double() * filled);
    int env = static_cast<int>(rng.below(static_cast<uint32_t>(num_envs_)));
    int64_t row = slot * num_envs_ + env;
    if (ep_length_[row] > 0) return row;
  }
  throw std::logic_error("ReplayBuffer::sample_her: no transition of a finished episode found");
}

HerRelabelling her_relabelling(const EnvSpec& spec, int k) {
  if (spec.goal.dim <= 0)
    throw std::invalid_argument("HER needs a goal-conditioned env; '" + spec.name +
                                "' has no EnvSpec::goal");
  if (k < 1) throw std::invalid_argument("HER: k must be >= 1 (got " + std::to_string(k) + ")");
  return HerRelabelling{spec.goal, goal_obs_offsets(spec), k};
}

void ReplayBuffer::sample_her(int batch, const HerRelabelling& her, Rng& rng,
                              SampledBatch& out) const {
  if (finished_episodes_ == 0 || filled_slots() == 0)
    throw std::logic_error("ReplayBuffer::sample_her: no finished episode yet");
  const double her_ratio = 1.0 - 1.0 / (her.k + 1);
  const int virtual_count = static_cast<int>(her_ratio * batch);
  const int real_count = batch - virtual_count;
  const size_t o = obs_dim_;
  const int achieved = her.offsets.achieved, desired = her.offsets.desired;
  for (int j = 0; j < batch; ++j) {
    int64_t row = pick_valid_row(rng);
    copy_transition(row, j, out);
    if (j < real_count) continue;
    const int env = static_cast<int>(row % num_envs_);
    const int64_t slot = row / num_envs_;
    const int64_t start = ep_start_[row];
    const int32_t len = ep_length_[row];
    const int64_t t = (slot - start + slots_) % slots_;
    const int64_t future = t + rng.below(static_cast<uint32_t>(len - t));
    const int64_t goal_row = ((start + future) % slots_) * num_envs_ + env;
    const float* new_goal = next_obs_.data() + goal_row * o + achieved;
    float* obs = out.obs.data() + j * o;
    float* next = out.next_obs.data() + j * o;
    for (int c = 0; c < her.goal.dim; ++c) {
      obs[desired + c] = new_goal[c];
      next[desired + c] = new_goal[c];
    }
    out.rewards[j] = her.goal.sparse_reward(next + achieved, new_goal);
  }
}

void ReplayBuffer::init_states(int columns) {
  const int64_t rows = slots_ * num_envs_;
  if (rows > INT32_MAX)
    throw std::invalid_argument("ReplayBuffer: " + std::to_string(rows) +
                                " rows are too many to keep their env states");
  states_ = ColumnStore(columns, static_cast<int>(rows));
  bonus_.assign(static_cast<size_t>(rows), 0.0f);
}

void ReplayBuffer::store_state(int i, const ColumnStore& src, int src_row, float bonus) {
  const int row = static_cast<int>(pos_ * num_envs_ + i);
  for (int c = 0; c < states_.num_columns(); ++c) states_.at(c, row) = src.at(c, src_row);
  bonus_[row] = bonus;
}

int ReplayBuffer::relabel(RewardKernelFn reward) {
  const int64_t rows = size();
  if (reward) {
    if (int signal = call_guarded(reward, states_.column_pointers(), 0, rows, rewards_.data()))
      return signal;
  } else {
    std::fill(rewards_.begin(), rewards_.begin() + rows, 0.0f);
  }
  for (int64_t r = 0; r < rows; ++r) {
    const float v = rewards_[r] + bonus_[r];
    rewards_[r] = std::isfinite(v) ? v : 0.0f;
  }
  return 0;
}

void ReplayBuffer::persist(CheckpointFields& f, const std::string& p) {
  int64_t slots = slots_;
  f.value(p + ".slots", slots);
  if (slots != slots_)
    f.fail("replay buffer has " + std::to_string(slots) + " slots per env, this learner " +
           std::to_string(slots_) + " (its buffer_size / num_envs must be the writer's)");
  f.value(p + ".pos", pos_);
  uint8_t full = full_ ? 1 : 0;
  f.value(p + ".full", full);
  full_ = full != 0;
  f.value(p + ".finished", finished_episodes_);
  if (pos_ < 0 || pos_ >= slots_) f.fail("replay position out of range");
  const size_t rows = static_cast<size_t>(filled_slots()) * num_envs_;
  f.array(p + ".obs", std::span<float>(obs_.data(), rows * obs_dim_));
  f.array(p + ".next_obs", std::span<float>(next_obs_.data(), rows * obs_dim_));
  f.array(p + ".actions", std::span<float>(actions_.data(), rows * action_dim_));
  f.array(p + ".rewards", std::span<float>(rewards_.data(), rows));
  f.array(p + ".terminated", std::span<float>(terminated_.data(), rows));
  f.array(p + ".ep_start", std::span<int32_t>(ep_start_.data(), rows));
  f.array(p + ".ep_length", std::span<int32_t>(ep_length_.data(), rows));
  f.vector(p + ".current_start", current_start_);
  if (!has_states()) return;
  if (!f.has(p + ".state_columns"))
    f.fail(
        "its replay buffer holds no env states (it was written without --sac "
        "finetune_replay=1, which keeps them to recompute its rewards for another task code)");
  int32_t columns = states_.num_columns();
  f.value(p + ".state_columns", columns);
  if (columns != states_.num_columns())
    f.fail("replay buffer states have " + std::to_string(columns) + " columns, this env " +
           std::to_string(states_.num_columns()));
  for (int c = 0; c < columns; ++c)
    f.array(p + ".states." + std::to_string(c), std::span<float>(states_.column(c), rows));
  f.array(p + ".bonus", std::span<float>(bonus_.data(), rows));
}

}  // namespace curricullm
