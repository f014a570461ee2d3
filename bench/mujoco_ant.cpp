#include "bench/mujoco_ant.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "core/io.h"
#include "core/rng.h"
#include "core/thread_pool.h"

#ifdef CURRICULLM_HAVE_MUJOCO
#include "bench/mujoco_runner.h"
#endif

namespace curricullm {

const std::string& mujoco_ant_mjcf() {
  // Numbers from ant_facts.md sections 1-3 (Gymnasium v0.29.1 Ant): capsule legs of radius 0.08,
  // density 5, armature 1, damping 1, gear 150, timestep 0.01, RK4.
  static const std::string xml = R"XML(<mujoco model="curricullm_ant">
  <compiler angle="degree" coordinate="local" inertiafromgeom="true"/>
  <option integrator="RK4" timestep="0.01"/>
  <default>
    <joint armature="1" damping="1" limited="true"/>
    <geom condim="3" conaffinity="0" density="5.0" friction="1 0.5 0.5" margin="0.01"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="40 40 40" pos="0 0 0" conaffinity="1" condim="3"/>
    <body name="torso" pos="0 0 0.75">
      <joint name="root" type="free" armature="0" damping="0" limited="false" margin="0.01"/>
      <geom name="torso_geom" type="sphere" size="0.25" pos="0 0 0"/>
      <body name="leg1" pos="0 0 0">
        <geom type="capsule" size="0.08" fromto="0 0 0 0.2 0.2 0"/>
        <body name="aux1" pos="0.2 0.2 0">
          <joint name="hip_1" type="hinge" pos="0 0 0" axis="0 0 1" range="-30 30"/>
          <geom type="capsule" size="0.08" fromto="0 0 0 0.2 0.2 0"/>
          <body pos="0.2 0.2 0">
            <joint name="ankle_1" type="hinge" pos="0 0 0" axis="-1 1 0" range="30 70"/>
            <geom type="capsule" size="0.08" fromto="0 0 0 0.4 0.4 0"/>
          </body>
        </body>
      </body>
      <body name="leg2" pos="0 0 0">
        <geom type="capsule" size="0.08" fromto="0 0 0 -0.2 0.2 0"/>
        <body name="aux2" pos="-0.2 0.2 0">
          <joint name="hip_2" type="hinge" pos="0 0 0" axis="0 0 1" range="-30 30"/>
          <geom type="capsule" size="0.08" fromto="0 0 0 -0.2 0.2 0"/>
          <body pos="-0.2 0.2 0">
            <joint name="ankle_2" type="hinge" pos="0 0 0" axis="1 1 0" range="-70 -30"/>
            <geom type="capsule" size="0.08" fromto="0 0 0 -0.4 0.4 0"/>
          </body>
        </body>
      </body>
      <body name="leg3" pos="0 0 0">
        <geom type="capsule" size="0.08" fromto="0 0 0 -0.2 -0.2 0"/>
        <body name="aux3" pos="-0.2 -0.2 0">
          <joint name="hip_3" type="hinge" pos="0 0 0" axis="0 0 1" range="-30 30"/>
          <geom type="capsule" size="0.08" fromto="0 0 0 -0.2 -0.2 0"/>
          <body pos="-0.2 -0.2 0">
            <joint name="ankle_3" type="hinge" pos="0 0 0" axis="-1 1 0" range="-70 -30"/>
            <geom type="capsule" size="0.08" fromto="0 0 0 -0.4 -0.4 0"/>
          </body>
        </body>
      </body>
      <body name="leg4" pos="0 0 0">
        <geom type="capsule" size="0.08" fromto="0 0 0 0.2 -0.2 0"/>
        <body name="aux4" pos="0.2 -0.2 0">
          <joint name="hip_4" type="hinge" pos="0 0 0" axis="0 0 1" range="-30 30"/>
          <geom type="capsule" size="0.08" fromto="0 0 0 0.2 -0.2 0"/>
          <body pos="0.2 -0.2 0">
            <joint name="ankle_4" type="hinge" pos="0 0 0" axis="1 1 0" range="30 70"/>
            <geom type="capsule" size="0.08" fromto="0 0 0 0.4 -0.4 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="hip_4" ctrllimited="true" ctrlrange="-1 1" gear="150"/>
    <motor joint="ankle_4" ctrllimited="true" ctrlrange="-1 1" gear="150"/>
    <motor joint="hip_1" ctrllimited="true" ctrlrange="-1 1" gear="150"/>
    <motor joint="ankle_1" ctrllimited="true" ctrlrange="-1 1" gear="150"/>
    <motor joint="hip_2" ctrllimited="true" ctrlrange="-1 1" gear="150"/>
    <motor joint="ankle_2" ctrllimited="true" ctrlrange="-1 1" gear="150"/>
    <motor joint="hip_3" ctrllimited="true" ctrlrange="-1 1" gear="150"/>
    <motor joint="ankle_3" ctrllimited="true" ctrlrange="-1 1" gear="150"/>
  </actuator>
</mujoco>
)XML";
  return xml;
}

MujocoBenchResult mujoco_unavailable() {
  MujocoBenchResult result;
  result.error = "built without MuJoCo (install libmujoco-dev and reconfigure)";
  return result;
}

MujocoBenchResult run_mujoco_ant(int num_envs, int steps, int threads, int block_size,
                                 const std::string& integrator, uint64_t seed) {
#ifndef CURRICULLM_HAVE_MUJOCO
  return mujoco_unavailable();
#else
  MujocoWorldLoop loop;
  loop.label = "the Ant MJCF";
  loop.mjcf = mujoco_ant_mjcf();
  loop.substeps = 5;
  loop.control = [](const mjModel* m, mjData* d, Rng& rng) {
    for (int a = 0; a < m->nu; ++a) d->ctrl[a] = rng.uniform(-1, 1);
  };
  loop.after = [](const mjModel* m, mjData* d, int) {
    // Gymnasium's healthy test: reset an ant that left the healthy z range.
    if (d->qpos[2] < 0.2 || d->qpos[2] > 1.0) mj_resetData(m, d);
  };
  return time_mujoco_worlds(loop, num_envs, steps, threads, block_size, integrator, seed);
#endif
}

}  // namespace curricullm
