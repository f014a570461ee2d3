// The `pendulum` env: Gymnasium's Pendulum-v1 (classic swing-up), for learner tests and benches.
//
// Dynamics (Gymnasium v0.29, in double precision): g = 10, m = 1, l = 1, dt = 0.05;
//   u = 2 * action (max torque 2), theta_dot += (3 g / (2 l) sin(theta) + 3 / (m l^2) u) dt,
//   theta_dot clipped to [-8, 8], theta += theta_dot dt. 200-step episodes, never terminates.
// Reset: theta ~ U(-pi, pi), theta_dot ~ U(-1, 1).
// Observation (3): cos(theta), sin(theta), theta_dot.
// Reward (built-in kernel `pendulum_gym`): Gymnasium's -(theta^2 + 0.1 theta_dot^2 + 0.001 u^2),
// computed, like Gymnasium's, on the state the torque was applied in. The schema therefore holds
// that pre-step state (theta normalised to [-pi, pi)) and the applied torque, so an episode's
// return equals Gymnasium's exactly.
#pragma once

#include <vector>

#include "core/env.h"

namespace curricullm {

const EnvSpec& pendulum_spec();

class PendulumEnv : public EnvInstances {
 public:
  explicit PendulumEnv(int num_envs);
  const EnvSpec& spec() const override { return pendulum_spec(); }
  int num_envs() const override { return static_cast<int>(theta_.size()); }
  void reset(int env, Rng& rng, const GoalRanges& goals) override;
  void step(int env, const float* action, Rng& rng, const GoalRanges& goals) override;
  void write_state(int env, StateRow& row) override;
  void write_obs(int env, float* obs) override;
  EnvStatus status(int env) override { return EnvStatus{}; }

  // Current state (for tests).
  double theta(int env) const { return theta_[env]; }
  double theta_dot(int env) const { return theta_dot_[env]; }
  void set_state(int env, double theta, double theta_dot);

 private:
  std::vector<double> theta_, theta_dot_;
  // The state and torque of the last step (what the reward is computed on).
  std::vector<double> prev_theta_, prev_theta_dot_, torque_;
};

}  // namespace curricullm
