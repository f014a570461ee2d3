// Env-stepping measurements behind `curricullm bench env` and the Google Benchmark suite.
//
// In one run: (1) the raw baseline, the same N physics worlds stepped in a plain sequential loop
// with no batch layer (env step, plus the env's own termination test and reset so the physics
// workload matches); (2) BatchEnv (with the env's human reward kernel) on 1 thread; (3) BatchEnv
// on T threads; optionally (4) an equivalent MuJoCo model (RK4 and Euler) on the same pool.
// The actions (ActionSource): the same random actions for all (a fixed ring of seeded action
// buffers), or a trained policy's: then each batch runs the policy on its own observations
// (deterministic mean actions, as evaluation; inference is not timed: the rates are the env's),
// the raw loop replays the actions the 1-thread batch took in the same round (it steps the same
// worlds from the same seeds, so it sees the same states), and the rates are those of the state
// distribution the policy drives the robots into, which for a trained gait can cost more
// physics (more contacts) than random actions.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/env.h"

namespace curricullm {

struct Policy;

// uniform: U(-1, 1) per component. gaussian: N(0, 1) per component, clamped by the batch (what
// an untrained PPO policy with init noise std 1 sends: early training's workload, more saturated
// torques than uniform). policy: EnvBenchConfig::policy's actions.
// kPolicy stays last: `bench env --actions` offers the sources before it.
enum class ActionSource { kUniform, kGaussian, kPolicy };
// The names, in enum order ("uniform", "gaussian", "policy").
const std::vector<std::string>& action_source_names();
const std::string& action_source_name(ActionSource source);

struct EnvBenchConfig {
  std::string env = "ant";
  int num_envs = 1024;
  int steps = 200;
  int threads = 0;  // 0: all cores
  int block_size = 64;
  bool vs_mujoco = false;
  uint64_t seed = 1;
  std::string robot_urdf;  // humanoid-velocity: robot from this URDF (EnvOptions::robot_urdf)
  ActionSource actions = ActionSource::kUniform;
  // With ActionSource::kPolicy: the policy (checked against the env by the caller; not owned).
  const Policy* policy = nullptr;
};

struct EnvBenchResult {
  std::string env, actions;  // actions: action_source_name of the config's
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

// Throws std::invalid_argument when vs_mujoco is set for an env with no MuJoCo peer (the peers:
// ant, antmaze-umaze (the Ant's model) and fetch-push).
void check_mujoco_peer(const EnvBenchConfig& config);

// The raw baseline: the same worlds in a plain sequential loop with no batch layer: the actions
// clamped to the env's bound as the batch clamps them, the env's own step, and its own
// termination test and reset (terminated, or max_episode_steps reached),
// from the batch's seeds, so that the physics workload is the batch's (fallen robots are reset
// in both) and, given the same actions, so are the states. No blocks, no SoA columns, no reward
// kernel, no observations, no episode statistics.
class RawEnvLoop {
 public:
  explicit RawEnvLoop(const EnvBenchConfig& config);
  ~RawEnvLoop();
  // One env step of every env: (num_envs x action_dim) actions, row-major.
  void step(const std::vector<float>& actions);
  // Env `env`'s observation (obs_dim floats), as the env writes it.
  void write_obs(int env, float* obs);

 private:
  std::unique_ptr<EnvInstances> envs_;
  GoalRanges goals_;
  std::vector<Rng> rngs_;
  std::vector<int> lengths_;
  std::vector<float> clamped_;  // the step's actions clamped to the env's bound, as the batch's
};

}  // namespace curricullm
