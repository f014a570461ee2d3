#include "learners/pendulum_solve.h"

#include "core/batch_env.h"
#include "core/clock.h"
#include "core/thread_pool.h"
#include "kernels/reward_kernel.h"
#include "learners/group_trainer.h"
#include "robots/pendulum.h"
#include "robots/registry.h"

namespace curricullm {

PendulumSolve solve_pendulum(const SacConfig& config, uint64_t seed, int64_t max_steps,
                             int eval_every, double threshold) {
  const EnvSpec& spec = pendulum_spec();
  RewardKernel reward = builtin_reward_kernel(spec.human_reward);
  ThreadPool one(1);
  BatchEnv train_env(make_env("pendulum", 1), one, BatchConfig{seed, 64});
  train_env.set_reward(reward.fn());
  BatchEnv eval_env(make_env("pendulum", 10), one, BatchConfig{seed + 1000003, 64});
  eval_env.set_reward(reward.fn());
  GroupTrainer trainer(train_env, make_group_learners(train_env, {Algo::kSac, {}, config}, seed),
                       eval_every);
  PendulumSolve out;
  auto start = SteadyClock::now();
  double cpu_start = process_cpu_seconds();
  trainer.train(max_steps, [&](const GroupMetrics& m) {
    EvalResult r = evaluate_policy(eval_env, trainer.learner(0).policy(), EvalOptions{1, 0});
    out.evals.push_back({m.env_steps, seconds_since(start), r.mean_return});
    if (r.mean_return >= threshold) {
      out.solved = true;
      out.steps = m.env_steps;
      out.seconds = out.evals.back().seconds;
      out.cpu_seconds = process_cpu_seconds() - cpu_start;
      return false;
    }
    return true;
  });
  return out;
}

}  // namespace curricullm
