// The timing loop shared by the MuJoCo peer baselines (bench/mujoco_*.cpp). Compiled only where
// MuJoCo is available (CURRICULLM_HAVE_MUJOCO).
//
// Loads an MJCF text, makes one mjData per world and times `steps` env steps, step-major like
// BatchEnv (one parallel pass over all worlds per env step, blocks of `block_size` worlds): per
// world and env step, `control` sets the controls from the world's own Rng stream, `substeps`
// mj_step calls run, and `after` may reset the world (episode end, unhealthy state).
#pragma once

#include <mujoco/mujoco.h>

#include <cstdint>
#include <functional>
#include <string>

#include "bench/mujoco_ant.h"  // MujocoBenchResult
#include "core/rng.h"

namespace curricullm {

struct MujocoWorldLoop {
  std::string label;  // for errors: "the Ant MJCF"
  std::string mjcf;
  int substeps = 1;
  std::function<void(const mjModel*, mjData*, Rng&)> control;
  std::function<void(const mjModel*, mjData*, int episode_step)> after;  // may reset
  std::function<void(const mjModel*, mjData*)> init;                     // after mj_makeData
};

MujocoBenchResult time_mujoco_worlds(const MujocoWorldLoop& loop, int num_envs, int steps,
                                     int threads, int block_size, const std::string& integrator,
                                     uint64_t seed);

}  // namespace curricullm
