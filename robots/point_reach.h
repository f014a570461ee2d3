// The `point-reach` env: a 2-D point mass that must reach a sampled goal (sparse reward), the
// goal-conditioned learner test (HER) without physics engines.
//
// Arena [-1, 1]^2 with walls (position clamped, the velocity component into a wall zeroed).
// Dynamics, dt 0.1 s: v <- 0.8 v + 0.4 action (4 m/s^2 at full action, damping 2 /s),
// p <- p + 0.1 v. 50-step episodes; no termination (like Fetch, the task is to be at the goal
// when time runs out). Reset: p ~ U(-0.8, 0.8)^2, v = 0, goal from the group's goal ranges
// (target U(-0.8, 0.8)^2).
// Success: |position - goal| < 0.1. Sparse reward (built-in kernel `point_reach_sparse` and
// EnvSpec::goal): 0 on success, -1 otherwise. `point_reach_dense` is -|position - goal|.
// Observation (6): position (2), velocity (2), goal (2); achieved goal = obs[0:2], desired goal =
// obs[4:6] (EnvSpec::goal).
#pragma once

#include <vector>

#include "core/env.h"

namespace curricullm {

const EnvSpec& point_reach_spec();

class PointReachEnv : public EnvInstances {
 public:
  explicit PointReachEnv(int num_envs);
  const EnvSpec& spec() const override { return point_reach_spec(); }
  int num_envs() const override { return static_cast<int>(state_.size()); }
  void reset(int env, Rng& rng, const GoalRanges& goals) override;
  void step(int env, const float* action, Rng& rng, const GoalRanges& goals) override;
  void write_state(int env, StateRow& row) override;
  void write_obs(int env, float* obs) override;
  EnvStatus status(int env) override;
  void episode_metrics(int env, float* out) override;

  struct State {
    float position[2] = {0, 0}, velocity[2] = {0, 0}, goal[2] = {0, 0};
  };
  State& state(int env) { return state_[env]; }

 private:
  std::vector<State> state_;
};

}  // namespace curricullm
