// BatchEnv: N instances of one env stepped as a batch, in fused blocks of envs on a ThreadPool.
//
// One step runs, for each block of `block_size` consecutive envs, in one task:
//   physics (EnvInstances::step) -> features (write_state into the SoA columns, status)
//   -> reward kernel of the env's group over the block -> bookkeeping (returns, lengths,
//   termination, truncation, auto-reset of finished envs only, observation).
// Envs are split into contiguous groups (one per task code: its own reward kernel and goal
// ranges); the curriculum trains K candidates as K groups of one batch.
//
// Determinism: every env draws only from its own Rng stream (seed, env index); no state is
// shared between envs; nothing is reduced across envs inside step(). Results are bitwise
// identical for any thread count and block size.
//
// Buffers, grouped by the stage that writes them (N = num_envs, O = obs_dim, C = columns):
//   features:     state         (C x N)  schema variables, normalised, SoA (ColumnStore)
//                 obs           (N x O)  policy observation after the step (after auto-reset
//                                        for finished envs: the new episode's first obs)
//   reward:       reward        (N)      group kernel + env's fixed bonus; NaN/Inf -> 0, counted
//   bookkeeping:  terminated    (N)      1 if the episode ended by an env cause this step
//                 truncated     (N)      1 if it hit max_episode_steps (and did not terminate)
//                 success       (N)      1 if the success test held at this step
//                 final_obs     (N x O)  last obs of the finished episode (valid where done)
//                 final_state   (C x N)  state columns of that last step, before the auto-reset
//                                        rewrote them (valid where done; the reward's input)
//                 reward_bonus  (N)      the env's fixed bonus within this step's reward
//                 episode_return(N)      running undiscounted return of the current episode
//                 episode_length(N)      steps taken in the current episode
//                 last_episode  (N)      record of each env's most recently finished episode
//                 last_metrics  (N x M)  its env metrics (M = spec().metric_names.size())
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <vector>

#include "core/env.h"
#include "core/thread_pool.h"

namespace curricullm {

// A reward kernel: writes reward[i] for i in [begin, end) from the SoA columns (row i).
// JIT kernels and their ahead-of-time twins share this signature.
using RewardKernelFn = void (*)(const float* const* columns, int64_t begin, int64_t end,
                                float* reward);

// Thrown by BatchEnv::step when a group's reward kernel faults (a signal caught by
// core/kernel_guard.h): the batch's state is then unspecified and the batch is to be dropped.
// When several blocks fault in one step, the one with the lowest envs is reported.
class RewardKernelFault : public std::runtime_error {
 public:
  RewardKernelFault(int group, int begin, int end, int signal);
  int group, begin, end, signal;  // envs [begin, end) of `group` were being rewarded
};

struct EnvGroup {
  int num_envs = 0;
  RewardKernelFn reward = nullptr;  // nullptr: reward is only the env's fixed bonus
  GoalRanges goals;                 // empty: the env's target ranges
};

struct EpisodeRecord {
  float episode_return = 0;
  int length = 0;
  uint8_t cause = kCauseRunning;  // kCauseTimeout or an env cause
  bool success = false;           // success test held at the final step
  bool ever_success = false;      // ... at any step of the episode
};

struct StageSeconds {  // summed over all blocks (thread-seconds)
  double physics = 0, features = 0, reward = 0, bookkeeping = 0;
};

struct BatchConfig {
  uint64_t seed = 0;
  int block_size = 64;
};

class BatchEnv {
 public:
  // `envs` must hold at least one env; throws std::invalid_argument otherwise.
  BatchEnv(std::unique_ptr<EnvInstances> envs, ThreadPool& pool, BatchConfig config);

  const EnvSpec& spec() const { return envs_->spec(); }
  int num_envs() const { return num_envs_; }
  int obs_dim() const { return spec().obs_dim(); }
  int action_dim() const { return spec().action_dim; }
  EnvInstances& instances() { return *envs_; }
  ThreadPool& pool() { return pool_; }

  // Splits the envs into groups (sizes must sum to num_envs). Default: one group, no kernel.
  void set_groups(std::vector<EnvGroup> groups);
  // One group over all envs with this kernel and ranges.
  void set_reward(RewardKernelFn reward, GoalRanges goals = {});
  int group_of(int env) const;
  const EnvGroup& group(int g) const { return groups_[g]; }
  int group_begin(int g) const { return group_begins_[g]; }
  int num_groups() const { return static_cast<int>(groups_.size()); }

  // Starts a fresh episode in every env and writes obs and state.
  void reset();
  // One step. `actions` is (N x A) row-major; values are clamped to
  // [-spec().action_bound, spec().action_bound]; a wrong size or a
  // NaN/Inf entry throws std::invalid_argument naming it (nothing is stepped).
  void step(std::span<const float> actions);

  const float* obs() const { return obs_.data(); }
  const float* final_obs() const { return final_obs_.data(); }
  const float* reward() const { return reward_.data(); }
  const uint8_t* terminated() const { return terminated_.data(); }
  const uint8_t* truncated() const { return truncated_.data(); }
  const uint8_t* success() const { return success_.data(); }
  bool done(int env) const { return terminated_[env] || truncated_[env]; }
  const ColumnStore& state() const { return state_; }
  const ColumnStore& final_state() const { return final_state_; }
  const float* reward_bonus() const { return reward_bonus_.data(); }
  const float* episode_return() const { return episode_return_.data(); }
  const int* episode_length() const { return episode_length_.data(); }
  const EpisodeRecord& last_episode(int env) const { return last_episode_[env]; }
  // The env metrics (spec().metric_names) of env `env`'s most recently finished episode.
  const float* last_metrics(int env) const {
    return last_metrics_.data() + static_cast<size_t>(env) * spec().metric_names.size();
  }
  // Episodes finished so far, and non-finite rewards replaced by 0, over the batch's lifetime.
  int64_t episodes_finished() const { return episodes_finished_; }
  int64_t nonfinite_rewards() const { return nonfinite_rewards_; }
  const StageSeconds& stage_seconds() const { return stage_seconds_; }
  void reset_stage_seconds() { stage_seconds_ = {}; }
  // Per-env RNG streams (for checkpoints) and their restoration.
  std::vector<RngState> rng_states() const;
  void set_rng_states(const std::vector<RngState>& states);

 private:
  struct BlockFault {
    int signal = 0;  // 0: none
    int group = 0, begin = 0, end = 0;
  };
  void step_block(int begin, int end, const float* actions, StageSeconds& seconds,
                  int64_t& finished, int64_t& nonfinite, BlockFault& fault);
  void reset_env(int env);
  const GoalRanges& goals_of(int env) const;

  std::unique_ptr<EnvInstances> envs_;
  ThreadPool& pool_;
  BatchConfig config_;
  int num_envs_;
  std::vector<EnvGroup> groups_;
  std::vector<int> group_begins_;
  std::vector<int> env_group_;
  GoalRanges target_goals_;

  std::vector<Rng> rngs_;
  ColumnStore state_, final_state_;
  std::vector<float> obs_, final_obs_, reward_, reward_bonus_, clamped_actions_;
  std::vector<uint8_t> terminated_, truncated_, success_, ever_success_;
  std::vector<float> episode_return_;
  std::vector<int> episode_length_;
  std::vector<EpisodeRecord> last_episode_;
  std::vector<float> last_metrics_;
  std::vector<int64_t> block_finished_, block_nonfinite_;
  std::vector<BlockFault> block_fault_;
  std::vector<StageSeconds> block_seconds_;
  StageSeconds stage_seconds_;
  int64_t episodes_finished_ = 0, nonfinite_rewards_ = 0;
};

}  // namespace curricullm
