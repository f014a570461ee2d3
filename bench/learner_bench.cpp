#include "bench/learner_bench.h"
#include "core/clock.h"

#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <functional>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "core/json_line.h"
#include "kernels/reward_kernel.h"
#include "learners/group_trainer.h"
#include "learners/matmul_bf16.h"
#include "learners/ppo.h"
#include "robots/humanoid_spec.h"
#include "robots/pendulum.h"
#include "robots/registry.h"

namespace curricullm {

namespace {

using clock_type = SteadyClock;

// One sgemm of the update: C (m x n) = op(A) op(B) with k the inner size.
struct Gemm {
  int m, n, k;
  bool trans_a, trans_b;
};

// The products of `count` forward passes, `param_bwd` backward passes with parameter gradients
// and `input_bwd` backward passes with input gradients only, at width `batch`.
void add_gemms(std::vector<Gemm>& out, const Mlp& mlp, int batch, int forward, int param_bwd,
               int input_bwd) {
  for (int l = 0; l < mlp.num_layers(); ++l) {
    int i = mlp.layer_in(l), o = mlp.layer_out(l);
    for (int c = 0; c < forward; ++c) out.push_back({o, batch, i, false, false});
    for (int c = 0; c < param_bwd; ++c) {
      out.push_back({o, i, batch, false, true});             // dW = dZ X^T
      if (l > 0) out.push_back({i, batch, o, true, false});  // dX = W^T dZ
    }
    for (int c = 0; c < input_bwd; ++c) out.push_back({i, batch, o, true, false});
  }
}

double gemm_flops(const std::vector<Gemm>& gemms) {
  double f = 0;
  for (const Gemm& g : gemms) f += 2.0 * g.m * g.n * g.k;
  return f;
}

struct GemmOperands {
  std::vector<Eigen::MatrixXf> a, b, c;
};

GemmOperands make_operands(const std::vector<Gemm>& gemms) {
  GemmOperands ops;
  for (const Gemm& g : gemms) {
    ops.a.push_back(g.trans_a ? Eigen::MatrixXf::Random(g.k, g.m)
                              : Eigen::MatrixXf::Random(g.m, g.k));
    ops.b.push_back(g.trans_b ? Eigen::MatrixXf::Random(g.n, g.k)
                              : Eigen::MatrixXf::Random(g.k, g.n));
    ops.c.push_back(Eigen::MatrixXf::Zero(g.m, g.n));
  }
  return ops;
}

void run_gemms(const std::vector<Gemm>& gemms, GemmOperands& ops) {
  for (size_t q = 0; q < gemms.size(); ++q) {
    const Gemm& g = gemms[q];
    if (g.trans_a)
      ops.c[q].noalias() = ops.a[q].transpose() * ops.b[q];
    else if (g.trans_b)
      ops.c[q].noalias() += ops.a[q] * ops.b[q].transpose();
    else
      ops.c[q].noalias() = ops.a[q] * ops.b[q];
  }
}

struct Rate {
  double wall = 0;  // GFLOP/s of wall time
  double cpu = 0;   // GFLOP per process-CPU second (per core busy)
};

// sgemm rates of the list on `threads` threads, each running the whole list on its own operands
// at once, repeated for blocks of at least `block_seconds` (about the length of one timed update,
// so that both see the same share of a loaded machine); the best of 3 blocks.
Rate gemm_rate(const std::vector<Gemm>& gemms, int threads, double block_seconds) {
  ThreadPool pool(threads);
  std::vector<GemmOperands> ops;
  for (int t = 0; t < threads; ++t) ops.push_back(make_operands(gemms));
  const double flops = gemm_flops(gemms) * threads;
  GemmOperands* all = ops.data();
  const std::vector<Gemm>* list = &gemms;
  auto round = [&] {
    pool.parallel_for(threads, 1, [all, list](int64_t b, int64_t e) {
      for (int64_t t = b; t < e; ++t) run_gemms(*list, all[t]);
    });
  };
  round();  // warm-up
  Rate best;
  for (int block = 0; block < 3; ++block) {
    auto t0 = clock_type::now();
    double c0 = process_cpu_seconds();
    int rounds = 0;
    do {
      round();
      ++rounds;
    } while (seconds_since(t0) < block_seconds);
    double wall = seconds_since(t0), cpu = process_cpu_seconds() - c0;
    best.wall = std::max(best.wall, flops * rounds / wall / 1e9);
    best.cpu = std::max(best.cpu, flops * rounds / cpu / 1e9);
  }
  return best;
}

// The sgemm peak for an update whose batch of `width` columns is processed in chunks of
// `chunk`: the better of the full-width products and the chunk-width products the update
// actually runs (so cache-friendly chunking is not credited to the update).
struct GemmPeak {
  Rate one, all;
};
GemmPeak gemm_peak(const std::function<void(std::vector<Gemm>&, int)>& shapes, int width, int chunk,
                   int threads, double block_seconds) {
  GemmPeak p;
  for (int w : {width, std::min(width, chunk)}) {
    std::vector<Gemm> one, per_thread;
    shapes(one, w);
    shapes(per_thread, std::max(1, w / (w == width ? threads : 1)));
    Rate r1 = gemm_rate(one, 1, block_seconds), rt = gemm_rate(per_thread, threads, block_seconds);
    p.one.wall = std::max(p.one.wall, r1.wall), p.one.cpu = std::max(p.one.cpu, r1.cpu);
    p.all.wall = std::max(p.all.wall, rt.wall), p.all.cpu = std::max(p.all.cpu, rt.cpu);
  }
  return p;
}

LearnerBenchResult bench_ppo(const LearnerBenchConfig& c) {
  ThreadPool pool(c.threads);
  PpoConfig cfg;
  cfg.steps_per_env = c.steps_per_env;
  const EnvSpec& spec = humanoid_velocity_spec();
  PpoLearner ppo(spec, 0, c.num_envs, cfg, c.seed, 0, pool);
  // Best wall and CPU seconds of `repeats` updates after a warm-up, on the same rollouts.
  auto time_updates = [&](PpoLearner& learner, double& wall, double& cpu) {
    learner.fill_synthetic_rollout(c.seed);
    learner.update();  // warm-up
    wall = cpu = 1e30;
    for (int r = 0; r < std::max(1, c.repeats); ++r) {
      learner.fill_synthetic_rollout(c.seed + r + 1);
      auto t0 = clock_type::now();
      double c0 = process_cpu_seconds();
      learner.update();
      wall = std::min(wall, seconds_since(t0));
      cpu = std::min(cpu, process_cpu_seconds() - c0);
    }
  };
  double best = 0, best_cpu = 0;
  time_updates(ppo, best, best_cpu);
  LearnerBenchResult res;
  if (c.bf16) {
    PpoConfig fast = cfg;
    fast.bf16 = true;
    PpoLearner ppo_bf16(spec, 0, c.num_envs, fast, c.seed, 0, pool);
    double wall = 0, cpu = 0;
    time_updates(ppo_bf16, wall, cpu);
    res.has_bf16 = true;
    res.bf16_kernel = bf16_kernel_name(bf16_kernel());
    res.bf16_samples_per_s = ppo_bf16.last_update_samples() / wall;
    res.bf16_speedup = best / wall;
  }
  res.algo = Algo::kPpo;
  res.threads = pool.threads();
  res.update_threads = pool.threads();
  int m = c.num_envs * c.steps_per_env / cfg.minibatches;
  res.batch = m;
  res.samples_per_s = ppo.last_update_samples() / best;
  res.gflops = ppo.last_update_flops() / best / 1e9;
  res.gflops_per_cpu_s = ppo.last_update_flops() / best_cpu / 1e9;
  GemmPeak peak = gemm_peak(
      [&](std::vector<Gemm>& g, int w) {
        add_gemms(g, ppo.actor(), w, 1, 1, 0);
        add_gemms(g, ppo.critic(), w, 1, 1, 0);
      },
      m, cfg.chunk, pool.threads(), std::min(best, 1.0));
  res.gemm_1thread_gflops = peak.one.wall;
  res.gemm_all_threads_gflops = peak.all.wall;
  res.gemm_peak_gflops = peak.all.wall;
  res.ratio_vs_gemm = res.gflops / res.gemm_peak_gflops;
  res.gemm_gflops_per_cpu_s = peak.all.cpu;
  res.ratio_vs_gemm_cpu = res.gflops_per_cpu_s / peak.all.cpu;
  return res;
}

LearnerBenchResult bench_sac(const LearnerBenchConfig& c) {
  SacConfig cfg = SacConfig::preset(c.preset);
  const EnvSpec& spec = pendulum_spec();
  ThreadPool all(c.threads);
  // The update runs the two critics' passes as two tasks when the pool has 2+ threads.
  SacLearner sac(spec, 0, 1, cfg, c.seed, 0, &all);
  ThreadPool one(1);
  // Best wall and CPU seconds of 3 blocks of gradient steps, on a replay filled with random
  // pendulum transitions.
  auto time_steps = [&](SacLearner& learner, double& wall, double& cpu) {
    BatchEnv batch(make_env("pendulum", 1), one, BatchConfig{c.seed, 64});
    batch.set_reward(builtin_reward_kernel(spec.human_reward).fn());
    batch.reset();
    std::vector<float> actions(1);
    for (int s = 0; s < std::max<int64_t>(2000, cfg.batch_size); ++s) {
      learner.act(batch, actions.data());
      batch.step(actions);
      learner.observe(batch);
    }
    for (int s = 0; s < 50; ++s) learner.gradient_step();  // warm-up
    wall = cpu = 1e30;
    for (int r = 0; r < 3; ++r) {
      auto t0 = clock_type::now();
      double c0 = process_cpu_seconds();
      for (int s = 0; s < c.sac_gradient_steps; ++s) learner.gradient_step();
      wall = std::min(wall, seconds_since(t0));
      cpu = std::min(cpu, process_cpu_seconds() - c0);
    }
  };
  double secs = 0, cpu = 0;
  time_steps(sac, secs, cpu);
  LearnerBenchResult res;
  if (c.bf16) {
    SacConfig fast = cfg;
    fast.bf16 = true;
    SacLearner sac_bf16(spec, 0, 1, fast, c.seed, 0, &all);
    double wall = 0, wall_cpu = 0;
    time_steps(sac_bf16, wall, wall_cpu);
    res.has_bf16 = true;
    res.bf16_kernel = bf16_kernel_name(bf16_kernel());
    res.bf16_samples_per_s = static_cast<double>(cfg.batch_size) * c.sac_gradient_steps / wall;
    res.bf16_speedup = secs / wall;
  }
  res.algo = Algo::kSac;
  res.preset = c.preset;
  res.threads = all.threads();
  res.update_threads = std::min(2, all.threads());
  res.batch = cfg.batch_size;
  const double flops = sac.gradient_step_flops() * c.sac_gradient_steps;
  res.samples_per_s = static_cast<double>(cfg.batch_size) * c.sac_gradient_steps / secs;
  res.gflops = flops / secs / 1e9;
  res.gflops_per_cpu_s = flops / cpu / 1e9;
  // The GEMMs of one gradient step (see SacLearner::gradient_step).
  Mlp actor(sac.policy().actor);
  std::vector<int> critic_sizes = {spec.obs_dim() + spec.action_dim};
  critic_sizes.insert(critic_sizes.end(), cfg.critic_hidden.begin(), cfg.critic_hidden.end());
  critic_sizes.push_back(1);
  Mlp critic(critic_sizes, cfg.activation);
  auto shapes = [&](std::vector<Gemm>& g, int w) {
    add_gemms(g, actor, w, 2, 1, 0);
    add_gemms(g, critic, w, 6, 2, 2);
  };
  std::vector<Gemm> gemms;
  shapes(gemms, cfg.batch_size);
  const double block = std::min(secs, 1.0);
  Rate one_rate = gemm_rate(gemms, 1, block), all_rate = gemm_rate(gemms, all.threads(), block);
  res.gemm_1thread_gflops = one_rate.wall;
  res.gemm_all_threads_gflops = all_rate.wall;  // T copies at once
  // The update's peak: one thread's sgemm, or two threads' when the critics run as two tasks.
  res.gemm_peak_gflops = res.update_threads > 1 ? gemm_rate(gemms, 2, block).wall : one_rate.wall;
  res.ratio_vs_gemm = res.gflops / res.gemm_peak_gflops;
  res.gemm_gflops_per_cpu_s = one_rate.cpu;
  res.ratio_vs_gemm_cpu = res.gflops_per_cpu_s / one_rate.cpu;
  if (c.solve) {
    // Median over seeds; an unsolved seed counts as slower than every solved one.
    std::vector<PendulumSolve> runs;
    for (int k = 0; k < std::max(1, c.solve_seeds); ++k)
      runs.push_back(solve_pendulum(cfg, c.seed + k, c.max_solve_steps));
    std::sort(runs.begin(), runs.end(), [](const PendulumSolve& a, const PendulumSolve& b) {
      if (a.solved != b.solved) return a.solved;
      return a.seconds < b.seconds;
    });
    const PendulumSolve& median = runs[runs.size() / 2];
    res.has_solve = true;
    res.pendulum_solve_seeds = static_cast<int>(runs.size());
    for (const PendulumSolve& r : runs) res.pendulum_solved_seeds += r.solved ? 1 : 0;
    res.pendulum_solve_s = median.solved ? median.seconds : -1;
    res.pendulum_solve_steps = median.solved ? median.steps : -1;
    res.pendulum_solve_cpu_s = median.solved ? median.cpu_seconds : -1;
    res.pendulum_final_return = median.evals.empty() ? 0 : median.evals.back().mean_return;
  }
  return res;
}

}  // namespace

void check_learner_bench(const LearnerBenchConfig& c) {
  if (c.algo == Algo::kPpo) {
    if (c.num_envs < 1 || c.steps_per_env < 1)
      throw std::invalid_argument("--num-envs and --steps-per-env must be >= 1");
    return;
  }
  SacConfig::preset(c.preset);  // validates the name
}

LearnerBenchResult run_learner_bench(const LearnerBenchConfig& c) {
  check_learner_bench(c);
  return c.algo == Algo::kPpo ? bench_ppo(c) : bench_sac(c);
}

std::string LearnerBenchResult::json() const {
  JsonLine j;
  j.add("algo", algo_name(algo));
  if (!preset.empty()) j.add("preset", preset);
  j.add("threads", threads).add("update_threads", update_threads).add("batch", batch);
  j.add("samples_per_s", samples_per_s).add("gflops", gflops);
  j.add("gemm_peak_gflops", gemm_peak_gflops).add("ratio_vs_gemm", ratio_vs_gemm);
  j.add("gemm_1thread_gflops", gemm_1thread_gflops);
  j.add("gemm_all_threads_gflops", gemm_all_threads_gflops);
  j.add("gflops_per_cpu_s", gflops_per_cpu_s).add("gemm_gflops_per_cpu_s", gemm_gflops_per_cpu_s);
  j.add("ratio_vs_gemm_cpu", ratio_vs_gemm_cpu);
  if (has_bf16)
    j.add("bf16_kernel", bf16_kernel)
        .add("bf16_samples_per_s", bf16_samples_per_s)
        .add("bf16_speedup", bf16_speedup);
  if (has_solve) {
    j.add("pendulum_solve_s", pendulum_solve_s);
    j.add("pendulum_solve_steps", pendulum_solve_steps);
    j.add("pendulum_solve_cpu_s", pendulum_solve_cpu_s);
    j.add("pendulum_final_return", pendulum_final_return);
    j.add("pendulum_solve_seeds", pendulum_solve_seeds);
    j.add("pendulum_solved_seeds", pendulum_solved_seeds);
  }
  return j.str();
}

std::string LearnerBenchResult::text() const {
  std::ostringstream s;
  s << algo_name(algo) << (preset.empty() ? "" : " (" + preset + ")")
    << " update: " << samples_per_s << " samples/s, " << gflops << " GFLOP/s on " << update_threads
    << " thread(s), batch " << batch << "\n"
    << "  sgemm, same shapes: " << gemm_1thread_gflops << " GFLOP/s (1 thread), "
    << gemm_all_threads_gflops << " GFLOP/s (" << threads << " threads); ratio " << ratio_vs_gemm
    << "\n"
    << "  per busy CPU second (contention-free): update " << gflops_per_cpu_s << ", sgemm "
    << gemm_gflops_per_cpu_s << " GFLOP/s; ratio " << ratio_vs_gemm_cpu << "\n";
  if (has_bf16)
    s << "  bf16 products (" << bf16_kernel << "): " << bf16_samples_per_s << " samples/s, "
      << bf16_speedup << " x the float32 update\n";
  if (has_solve) {
    if (pendulum_solve_steps >= 0)
      s << "  pendulum solved (mean return >= -200 over 10 episodes; median of "
        << pendulum_solve_seeds << " seeds, " << pendulum_solved_seeds << " solved) after "
        << pendulum_solve_steps << " env steps, " << pendulum_solve_s << " s wall ("
        << pendulum_solve_cpu_s << " s CPU)\n";
    else
      s << "  pendulum not solved (last mean return " << pendulum_final_return << ")\n";
  }
  return s.str();
}

}  // namespace curricullm
