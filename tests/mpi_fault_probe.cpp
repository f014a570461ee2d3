// Run by apps_mpi_test under `mpirun -np 2`: one data-parallel PPO learner (2 shards, one per
// rank) on pendulum whose reward kernel faults on rank 1's envs only, at its 4th call. Both ranks
// must leave training with the same failure (GroupTrainer agrees on it at every step) instead of
// rank 0 waiting for rank 1 in the next collective. Prints "rank R: <type>: <message>" and exits
// 0 when the failure was caught as a RewardKernelFault, 1 otherwise.
#include <atomic>
#include <cstdio>
#include <memory>

#include "core/cluster.h"
#include "core/thread_pool.h"
#include "learners/group_trainer.h"
#include "robots/registry.h"

namespace {

volatile int g_zero = 0;
std::atomic<int> g_calls{0};

__attribute__((no_sanitize("undefined", "address"))) void faulting_kernel(const float* const*,
                                                                          int64_t b, int64_t e,
                                                                          float* r) {
  const bool fault = curricullm::cluster_rank() == 1 && g_calls.fetch_add(1) >= 3;
  for (int64_t i = b; i < e; ++i) r[i] = fault ? static_cast<float>(7 / g_zero) : 0.0f;
}

int probe() {
  using namespace curricullm;
  const int ranks = cluster_size(), rank = cluster_rank(), envs = 8;
  const EnvSpec& spec = find_env_spec("pendulum");
  ThreadPool pool(1);
  BatchEnv batch(make_env("pendulum", envs, {}), pool, BatchConfig{1, envs});
  batch.set_groups({EnvGroup{envs, &faulting_kernel, {}}});
  batch.set_rng_states(env_stream_states(1, static_cast<uint64_t>(rank) * envs, envs));
  PpoConfig config;
  config.shards = ranks;
  config.steps_per_env = 8;
  std::vector<std::unique_ptr<Learner>> learners;
  learners.push_back(
      std::make_unique<PpoLearner>(spec, 0, envs, config, 1, 0, pool, ShardPlacement{rank, 1}));
  GroupTrainer trainer(batch, std::move(learners));
  try {
    trainer.train(int64_t{1} << 20);
    std::printf("rank %d: no failure\n", rank);
  } catch (const RewardKernelFault& f) {
    std::printf("rank %d: RewardKernelFault: %s\n", rank, f.what());
    return 0;
  } catch (const std::exception& e) {
    std::printf("rank %d: other: %s\n", rank, e.what());
  }
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  curricullm::cluster_init(&argc, &argv);
  const int code = probe();
  std::fflush(stdout);
  curricullm::cluster_finalize();
  return code;
}
