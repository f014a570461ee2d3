// The simplified fetch-push scene of robots/fetch_env.h written by this project as MJCF and
// stepped in MuJoCo 2.2.2 (Debian libmujoco-dev): the peer baseline of
// `bench env --env fetch-push --vs mujoco`.
//
// Same scene as the Bullet env: the table box, a 2 kg 5 cm cube on a free joint (damping 0.01),
// a floor, and the gripper box (8 kg) that collides with the cube only. The gripper is driven the
// way Gymnasium drives the Fetch arm: a mocap body welded to it (solref 0.02 1, solimp 0.9 0.95
// 0.001) is moved each env step to grip + 0.05 * action (clamped to the env's reach box), then 20
// physics steps of 0.002 s run. No arm, as in the Bullet scene.
#pragma once

#include <cstdint>
#include <string>

#include "bench/mujoco_ant.h"  // MujocoBenchResult

namespace curricullm {

const std::string& mujoco_fetch_push_mjcf();

// Steps `num_envs` scenes for `steps` env steps of 20 physics steps each with seeded random
// actions (episodes of 50 steps, reset to the initial state), on `threads` threads (blocks of
// `block_size` scenes). integrator: "RK4" or "Euler" (Gymnasium's Fetch uses Euler).
MujocoBenchResult run_mujoco_fetch_push(int num_envs, int steps, int threads, int block_size,
                                        const std::string& integrator, uint64_t seed);

}  // namespace curricullm
