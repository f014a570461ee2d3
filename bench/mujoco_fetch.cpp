#include "bench/mujoco_fetch.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <vector>

#include "core/io.h"
#include "core/rng.h"
#include "core/thread_pool.h"

#ifdef CURRICULLM_HAVE_MUJOCO
#include "bench/mujoco_runner.h"
#endif

namespace curricullm {

namespace {

// The numbers of robots/fetch_env.cpp (push task): initial grip g, grip-to-box-centre offset,
// reach box.
constexpr double kGrip[3] = {1.3482, 0.7489, 0.4136};
constexpr double kGripToBoxCentre = 0.0249;
constexpr double kReachXY = 0.35, kReachAbove = 0.45;
constexpr int kSubsteps = 20, kEpisodeSteps = 50;

}  // namespace

const std::string& mujoco_fetch_push_mjcf() {
  // Table, cube and gripper sizes from fetch_facts.md section 3 and robots/fetch_env.h; the
  // gripper box sits with its centre 0.0249 m above the grip point; contype/conaffinity let the
  // gripper (2/2) touch the cube (3/3) but not the table or the floor (1/1).
  static const std::string xml = R"XML(<mujoco model="curricullm_fetch_push">
  <option timestep="0.002" integrator="Euler"/>
  <worldbody>
    <geom name="floor" type="plane" size="3 3 0.1" pos="1.3 0.75 0" contype="1" conaffinity="1"/>
    <geom name="table" type="box" size="0.25 0.35 0.2" pos="1.3 0.75 0.2" contype="1" conaffinity="1"/>
    <body name="object0" pos="1.25 0.53 0.425">
      <joint name="object0:joint" type="free" damping="0.01"/>
      <geom type="box" size="0.025 0.025 0.025" mass="2" contype="3" conaffinity="3"/>
    </body>
    <body name="gripper" pos="1.3482 0.7489 0.4385">
      <joint name="gripper:joint" type="free"/>
      <geom type="box" size="0.0135 0.023 0.0385" mass="8" contype="2" conaffinity="2"/>
    </body>
    <body name="mocap" mocap="true" pos="1.3482 0.7489 0.4385"/>
  </worldbody>
  <equality>
    <weld body1="mocap" body2="gripper" solref="0.02 1" solimp="0.9 0.95 0.001"/>
  </equality>
</mujoco>
)XML";
  return xml;
}

MujocoBenchResult run_mujoco_fetch_push(int num_envs, int steps, int threads, int block_size,
                                        const std::string& integrator, uint64_t seed) {
#ifndef CURRICULLM_HAVE_MUJOCO
  return mujoco_unavailable();
#else
  MujocoWorldLoop loop;
  loop.label = "the fetch-push MJCF";
  loop.mjcf = mujoco_fetch_push_mjcf();
  loop.substeps = kSubsteps;
  loop.init = [](const mjModel* m, mjData* d) { mj_forward(m, d); };
  loop.control = [](const mjModel* m, mjData* d, Rng& rng) {
    // Gymnasium's step: re-seat the mocap on the gripper, then move it by 0.05 * action.
    const int gripper = mj_name2id(m, mjOBJ_BODY, "gripper");
    for (int k = 0; k < 3; ++k) {
      double grip = d->xpos[3 * gripper + k] - (k == 2 ? kGripToBoxCentre : 0.0);
      double target = grip + 0.05 * rng.uniform(-1, 1);
      double lo = k == 2 ? kGrip[2] : kGrip[k] - kReachXY;
      double hi = k == 2 ? kGrip[2] + kReachAbove : kGrip[k] + kReachXY;
      d->mocap_pos[k] = std::clamp(target, lo, hi) + (k == 2 ? kGripToBoxCentre : 0.0);
    }
  };
  loop.after = [](const mjModel* m, mjData* d, int episode_step) {
    if (episode_step == kEpisodeSteps) {
      mj_resetData(m, d);
      mj_forward(m, d);
    }
  };
  return time_mujoco_worlds(loop, num_envs, steps, threads, block_size, integrator, seed);
#endif
}

}  // namespace curricullm
