// ReplayBuffer: preallocated struct-of-arrays transitions for n envs, and HER "future" sampling.
//
// Rows are slot-major: row = slot * n + env, slots = capacity / n, so each env's episodes are
// contiguous (mod the ring) and HER can find an episode's future steps.
//   obs        (rows x O)  raw observation the action was taken on (written at act time)
//   actions    (rows x A)  action taken (in [-1, 1])
//   next_obs   (rows x O)  raw observation after the step (the final obs where the episode ended)
//   rewards    (rows)      reward of the step
//   terminated (rows)      1 if the episode ended by an env cause (no bootstrap); timeouts are 0
//   ep_start   (rows)      slot of the first step of the row's episode
//   ep_length  (rows)      that episode's length once it has ended; 0 while it runs or after
//                          any of its rows has been overwritten (such rows are never relabelled)
// Writing a slot that holds part of an old episode first invalidates that whole episode.
// With init_states (every learner of a SacConfig::finetune_replay run, so that its checkpoint
// can seed a fine-tune's carried replay), also (C + 1 floats more per transition):
//   states     (C x rows) the env's state columns after the step (before an auto-reset), SoA as
//                         BatchEnv::state(): what a reward kernel reads, so relabel() can
//                         recompute every stored reward for another task code
//   bonus      (rows)      the env's fixed bonus within the stored reward
#pragma once

#include <cstdint>
#include <vector>

#include "core/batch_env.h"
#include "core/columns.h"
#include "core/env.h"
#include "core/rng.h"
#include "learners/checkpoint.h"
#include "learners/mlp.h"

namespace curricullm {

struct SampledBatch {               // B transitions, one column each
  FloatBuffer obs, next_obs;        // (O x B)
  FloatBuffer actions;              // (A x B)
  FloatBuffer rewards, terminated;  // (B)
  void resize(int obs_dim, int action_dim, int batch);
};

// What HER needs of a goal-conditioned env: its success test and sparse rewards
// (GoalConditioning::sparse_reward) and where the goals sit in the observation.
struct HerRelabelling {
  GoalConditioning goal;
  GoalObsOffsets offsets;
  int k = 4;  // relabelled goals per real one ("future", k/(k+1) of a batch relabelled)
};
// Throws std::invalid_argument naming the env when it is not goal-conditioned.
HerRelabelling her_relabelling(const EnvSpec& spec, int k);

class ReplayBuffer {
 public:
  void init(int obs_dim, int action_dim, int num_envs, int64_t capacity);
  int obs_dim() const { return obs_dim_; }
  int action_dim() const { return action_dim_; }
  int num_envs() const { return num_envs_; }
  int64_t slots() const { return slots_; }
  int64_t filled_slots() const { return full_ ? slots_ : pos_; }
  int64_t size() const { return filled_slots() * num_envs_; }
  int64_t finished_episodes() const { return finished_episodes_; }

  // Act time: invalidates old episodes in the current slot; returns its obs/action rows.
  void prepare_slot();
  float* obs_rows() { return obs_.data() + static_cast<size_t>(pos_) * num_envs_ * obs_dim_; }
  float* action_rows() {
    return actions_.data() + static_cast<size_t>(pos_) * num_envs_ * action_dim_;
  }
  // Observe time: next obs of env i (n rows), rewards, terminated and done flags; advances.
  float* next_obs_rows() {
    return next_obs_.data() + static_cast<size_t>(pos_) * num_envs_ * obs_dim_;
  }
  void commit(const float* rewards, const uint8_t* terminated, const uint8_t* done);

  // Keeps each transition's state columns and reward bonus (see the header comment); call after
  // init. `columns`: the env schema's column count.
  void init_states(int columns);
  bool has_states() const { return states_.num_columns() > 0; }
  // Observe time, before commit: env i's state row `src_row` of `src` and its bonus.
  void store_state(int i, const ColumnStore& src, int src_row, float bonus);
  // Every stored reward recomputed as reward(states) + bonus (non-finite -> 0, as BatchEnv
  // does); nullptr: the bonus alone. Returns 0, or the signal that stopped the kernel (the
  // rewards are then unspecified). Needs init_states.
  int relabel(RewardKernelFn reward);

  // Uniform over stored transitions.
  void sample(int batch, Rng& rng, SampledBatch& out) const;
  // HER "future" (Andrychowicz et al.; SB3's HerReplayBuffer): transitions of finished episodes
  // only; the last int(k/(k+1) * batch) get the desired goal replaced, in obs and next_obs, by
  // the achieved goal of next_obs at a uniformly drawn step t' in [t, episode end), and the
  // reward recomputed by the env's sparse test on next_obs's achieved goal. Needs one finished
  // episode (throws std::logic_error otherwise).
  void sample_her(int batch, const HerRelabelling& her, Rng& rng, SampledBatch& out) const;

  // Checkpoint fields "<prefix>.*" (CheckpointFields: one list for save and load); only the
  // filled slots are stored. Loading fails unless the file's slots per env are this buffer's,
  // and, for a buffer with states, unless the file holds them for the same column count.
  void persist(CheckpointFields& f, const std::string& prefix);

  // Direct access for tests.
  int64_t pos() const { return pos_; }
  float reward(int64_t row) const { return rewards_[row]; }
  const ColumnStore& states() const { return states_; }
  const float* next_obs_row(int64_t row) const {
    return next_obs_.data() + static_cast<size_t>(row) * obs_dim_;
  }
  int32_t episode_length(int64_t row) const { return ep_length_[row]; }
  int32_t episode_start(int64_t row) const { return ep_start_[row]; }

 private:
  int64_t pick_valid_row(Rng& rng) const;
  void copy_transition(int64_t row, int j, SampledBatch& out) const;

  int obs_dim_ = 0, action_dim_ = 0, num_envs_ = 0;
  int64_t slots_ = 0, pos_ = 0, finished_episodes_ = 0;
  bool full_ = false;
  FloatBuffer obs_, next_obs_, actions_, rewards_, terminated_;
  std::vector<int32_t> ep_start_, ep_length_, current_start_;
  ColumnStore states_;  // (C x rows) when has_states()
  FloatBuffer bonus_;   // (rows) when has_states()
};

}  // namespace curricullm
