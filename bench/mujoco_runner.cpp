#include "bench/mujoco_runner.h"

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <vector>

#include "core/io.h"
#include "core/thread_pool.h"

namespace curricullm {

MujocoBenchResult time_mujoco_worlds(const MujocoWorldLoop& loop, int num_envs, int steps,
                                     int threads, int block_size, const std::string& integrator,
                                     uint64_t seed) {
  MujocoBenchResult result;
  std::string path = (std::filesystem::temp_directory_path() /
                      ("curricullm_mjcf_" + std::to_string(::getpid()) + ".xml"))
                         .string();
  write_file_atomic(path, loop.mjcf);
  char error[1000] = "";
  mjModel* model = mj_loadXML(path.c_str(), nullptr, error, sizeof error);
  std::filesystem::remove(path);
  if (!model) {
    result.error = "MuJoCo could not load " + loop.label + ": " + error;
    return result;
  }
  model->opt.integrator = integrator == "Euler" ? mjINT_EULER : mjINT_RK4;
  std::vector<mjData*> data(num_envs);
  for (int i = 0; i < num_envs; ++i) {
    data[i] = mj_makeData(model);
    if (loop.init) loop.init(model, data[i]);
  }
  std::vector<Rng> rngs;
  for (int i = 0; i < num_envs; ++i) rngs.emplace_back(seed, static_cast<uint64_t>(i));
  std::vector<int> episode_step(num_envs, 0);
  ThreadPool pool(threads);
  auto run = [&](int n_steps) {
    for (int s = 0; s < n_steps; ++s) {
      pool.parallel_for(num_envs, block_size, [&](int64_t begin, int64_t end) {
        for (int64_t i = begin; i < end; ++i) {
          mjData* d = data[i];
          loop.control(model, d, rngs[i]);
          for (int k = 0; k < loop.substeps; ++k) mj_step(model, d);
          loop.after(model, d, ++episode_step[i]);
          if (d->time == 0) episode_step[i] = 0;  // `after` reset the world
        }
      });
    }
  };
  run(2);  // warm-up
  auto start = std::chrono::steady_clock::now();
  run(steps);
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  for (mjData* d : data) mj_deleteData(d);
  mj_deleteModel(model);
  result.available = true;
  result.physics_steps_per_s = static_cast<double>(num_envs) * steps * loop.substeps / seconds;
  return result;
}

}  // namespace curricullm
