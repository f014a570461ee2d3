// The `ant` env: Gymnasium's Ant following random planar velocity commands.
//
// Command (lin_vel_x, lin_vel_y in m/s, ang_vel_z in rad/s; body frame) is drawn once per episode
// from the group's goal ranges (target: each in [-1, 1]). Physics dt 0.01 x frame skip 5 (20 Hz);
// 1000-step episodes; terminates when unhealthy as Gymnasium's Ant (torso z outside [0.2, 1.0]
// or a non-finite state) or upside down (torso up axis below the horizon; see ant_env.cpp). Reset:
// Gymnasium's (qpos0 + U(-0.1, 0.1), qvel = 0.1 N(0, 1)), except that the perturbed quaternion is
// renormalised.
//
// Policy observation (29): torso z (1), projected gravity (3), joint angles (8), torso linear
// velocity (3) and angular velocity (3) in the torso frame, joint velocities (8), command (3).
// Metrics per episode: tracking_error = mean |command_xy - base_lin_vel_xy| (m/s),
// yaw_rate_error = mean |command_yaw - base_ang_vel_z| (rad/s).
// This is Gymnasium's 27-d Ant state made heading-invariant (projected gravity replaces the
// quaternion; body-frame velocities), plus the command. Joint order: see ant_body.h.
#pragma once

#include <memory>
#include <vector>

#include "core/env.h"
#include "robots/ant_body.h"

namespace curricullm {

const EnvSpec& ant_spec();

class AntEnv : public EnvInstances {
 public:
  explicit AntEnv(int num_envs);
  ~AntEnv() override;
  const EnvSpec& spec() const override { return ant_spec(); }
  int num_envs() const override { return static_cast<int>(envs_.size()); }
  void reset(int env, Rng& rng, const GoalRanges& goals) override;
  void step(int env, const float* action, Rng& rng, const GoalRanges& goals) override;
  void write_state(int env, StateRow& row) override;
  void write_obs(int env, float* obs) override;
  EnvStatus status(int env) override;
  void episode_metrics(int env, float* out) override;

  // For tests and scripted checks.
  AntBody& body(int env) { return envs_[env]->body; }
  const float* command(int env) const { return envs_[env]->command; }

 private:
  struct Instance {
    BulletWorld world{kAntErp};
    AntBody body{world};
    AntState state;
    float command[3] = {0, 0, 0};
    double lin_error_sum = 0, yaw_error_sum = 0;  // over the episode's steps
    int steps = 0;
    Instance();
  };
  std::vector<std::unique_ptr<Instance>> envs_;
};

}  // namespace curricullm
