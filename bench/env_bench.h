// Env-stepping measurements behind `curricullm bench env` and the Google Benchmark suite.
//
// In one run: (1) the raw baseline, the same N physics worlds stepped in a plain sequential loop
// with no batch layer (env step, plus the env's own termination test and reset so the physics
// workload matches); (2) BatchEnv (with the env's human reward kernel) on 1 thread; (3) BatchEnv
// on T threads; optionally (4) an equivalent MuJoCo model (RK4 and Euler) on the same pool.
// All use the same random actions (a fixed ring of seeded action buffers).
#pragma once

#include <string>

namespace curricullm {

struct EnvBenchConfig {
  std::string env = "ant";
  int num_envs = 1024;
  int steps = 200;
  int threads = 0;  // 0: all cores
  int block_size = 64;
  bool vs_mujoco = false;
  uint64_t seed = 1;
  std::string robot_urdf;  // humanoid-velocity: robot from this URDF (EnvOptions::robot_urdf)
  // The actions stepped: "uniform" (U(-1, 1) per component) or "policy" (N(0, 1) per component,
  // clamped by the batch: what an untrained PPO policy with init noise std 1 sends, the
  // workload of early training; more saturated torques than uniform).
  std::string actions = "uniform";
};

struct EnvBenchResult {
  std::string env, actions;
  int num_envs = 0, threads = 0, substeps = 1;
  double env_steps_per_s = 0;      // batch, T threads
  double physics_steps_per_s = 0;  // env_steps_per_s * substeps
  double env_steps_per_s_1thread = 0;
  double raw_physics_steps_per_s = 0;  // raw sequential loop
  double overhead = 0;                 // 1 - batch_1thread / raw (physics steps)
  double scaling = 0;                  // T-thread / 1-thread
  double bytes_per_env = 0;
  bool has_mujoco = false;
  double mujoco_rk4_steps_per_s = 0, mujoco_euler_steps_per_s = 0;  // physics steps, T threads
  double ratio_vs_mujoco_rk4 = 0, ratio_vs_mujoco_euler = 0;
  std::string json() const;
  std::string text() const;
};

EnvBenchResult run_env_bench(const EnvBenchConfig& config);

}  // namespace curricullm
