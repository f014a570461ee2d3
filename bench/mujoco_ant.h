// The Ant of ../shared/reference/ant_facts.md written by this project as MJCF, stepped in MuJoCo
// 2.2.2 (Debian libmujoco-dev) as the peer baseline of `bench env --vs mujoco`.
#pragma once

#include <cstdint>
#include <string>

namespace curricullm {

const std::string& mujoco_ant_mjcf();

struct MujocoBenchResult {
  bool available = false;
  std::string error;
  double physics_steps_per_s = 0;
};

// The result every MuJoCo baseline returns in a build without MuJoCo.
MujocoBenchResult mujoco_unavailable();

// Steps `num_envs` Ant models for `steps` env steps of 5 physics steps each with seeded random
// controls, on `threads` threads (blocks of `block_size` worlds). integrator: "RK4" or "Euler".
MujocoBenchResult run_mujoco_ant(int num_envs, int steps, int threads, int block_size,
                                 const std::string& integrator, uint64_t seed);

}  // namespace curricullm
