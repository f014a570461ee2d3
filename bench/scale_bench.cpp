#include "bench/scale_bench.h"

#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "core/cluster.h"
#include "core/json_line.h"
#include "kernels/reward_kernel.h"
#include "learners/group_trainer.h"
#include "learners/ppo.h"
#include "robots/registry.h"

namespace curricullm {

namespace {

using steady = std::chrono::steady_clock;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

double seconds_since(steady::time_point t) {
  return std::chrono::duration<double>(steady::now() - t).count();
}

// Network figures of the model (assumptions, written into the JSON): one-way latency of a
// small MPI message and link bandwidth per rank.
struct Network {
  const char* name;
  double latency_s, bytes_per_s;
};
constexpr Network kNetworks[] = {
    {"10GbE (TCP, 50 us, 1.25 GB/s)", 50e-6, 1.25e9},
    {"InfiniBand EDR (1.5 us, 12.5 GB/s)", 1.5e-6, 12.5e9},
};

// Allreduce of `bytes` (Rabenseifner: reduce-scatter + allgather), allreduce of one small value
// (recursive doubling) and allgather of `bytes` per rank (recursive doubling), on `ranks` ranks.
double allreduce_s(const Network& n, int ranks, double bytes) {
  if (ranks < 2) return 0;
  return 2 * std::log2(ranks) * n.latency_s + 2.0 * (ranks - 1) / ranks * bytes / n.bytes_per_s;
}
double small_allreduce_s(const Network& n, int ranks) {
  if (ranks < 2) return 0;
  return std::log2(ranks) * n.latency_s;
}
double allgather_s(const Network& n, int ranks, double bytes) {
  if (ranks < 2) return 0;
  return std::log2(ranks) * n.latency_s + (ranks - 1) * bytes / n.bytes_per_s;
}

PpoConfig bench_ppo(int shards) {
  PpoConfig c;
  c.shards = shards;
  return c;
}

// One timing of the data-parallel layout: `envs` envs of this process, shards [first, first +
// local) of `shards`, on `pool`; returns the wall seconds of train().
double time_data_parallel(const EnvSpec& spec, ThreadPool& pool, RewardKernelFn reward, int envs,
                          int first_env, int shards, int first, int local, int iterations,
                          uint64_t seed) {
  BatchEnv batch(make_env(spec.name, envs), pool, BatchConfig{seed, 64});
  batch.set_groups({EnvGroup{envs, reward, {}}});
  batch.set_rng_states(env_stream_states(seed, static_cast<uint64_t>(first_env), envs));
  std::vector<std::unique_ptr<Learner>> learners;
  learners.push_back(std::make_unique<PpoLearner>(spec, 0, envs, bench_ppo(shards), seed, 0, pool,
                                                  ShardPlacement{first, local}));
  GroupTrainer trainer(batch, std::move(learners));
  const int64_t steps = static_cast<int64_t>(iterations) * PpoConfig{}.steps_per_env * envs;
  steady::time_point t0 = steady::now();
  trainer.train(steps);
  return seconds_since(t0);
}

// One timing of `groups` candidates of `envs` envs each in one batch (the loop's layout).
double time_candidates(const EnvSpec& spec, ThreadPool& pool, RewardKernelFn reward, int groups,
                       int envs, int first_candidate, int iterations, uint64_t seed) {
  BatchEnv batch(make_env(spec.name, groups * envs), pool, BatchConfig{seed, 64});
  std::vector<EnvGroup> g(groups, EnvGroup{envs, reward, {}});
  batch.set_groups(g);
  std::vector<std::unique_ptr<Learner>> learners;
  for (int k = 0; k < groups; ++k)
    learners.push_back(std::make_unique<PpoLearner>(spec, k * envs, (k + 1) * envs, PpoConfig{},
                                                    seed + first_candidate + k, 0, pool));
  GroupTrainer trainer(batch, std::move(learners));
  const int64_t steps = static_cast<int64_t>(iterations) * PpoConfig{}.steps_per_env * envs;
  steady::time_point t0 = steady::now();
  trainer.train(steps);
  return seconds_since(t0);
}

int64_t checkpoint_size(const EnvSpec& spec, ThreadPool& pool, int envs) {
  PpoLearner learner(spec, 0, envs, PpoConfig{}, 1, 0, pool);
  char name[] = "/tmp/curricullm_scale_XXXXXX";
  const int fd = mkstemp(name);
  if (fd < 0) return 0;
  close(fd);
  learner.save(name);
  const int64_t size = static_cast<int64_t>(std::filesystem::file_size(name));
  std::filesystem::remove(name);
  return size;
}

}  // namespace

void check_scale_bench(const ScaleBenchConfig& c) {
  const EnvSpec& spec = find_env_spec(c.env);
  const int ranks = cluster_size();
  if (ranks < 2)
    throw std::invalid_argument(
        "bench scale: run it as mpirun -np R curricullm bench scale (R >= 2 ranks; this "
        "process is alone)");
  if (c.num_envs < 1 || c.iterations < 1 || c.repeats < 1)
    throw std::invalid_argument("bench scale: --num-envs, --iterations and --repeats must be >= 1");
  if (c.num_envs % ranks != 0)
    throw std::invalid_argument("bench scale: --num-envs " + std::to_string(c.num_envs) +
                                " does not split over " + std::to_string(ranks) + " ranks");
  if (spec.human_reward.empty())
    throw std::invalid_argument("bench scale: env '" + c.env + "' has no built-in reward");
  // mpirun binds each of 2 ranks to one core by default: the 1-rank baseline's threads would
  // then share one core.
  if (cluster_root() && ThreadPool::hardware_threads() < ranks)
    throw std::invalid_argument("bench scale: rank 0 may run on " +
                                std::to_string(ThreadPool::hardware_threads()) +
                                " core(s), and its 1-rank baseline needs " + std::to_string(ranks) +
                                " (mpirun binds ranks to cores): run mpirun --bind-to none -np " +
                                std::to_string(ranks) + " curricullm bench scale");
}

ScaleBenchResult run_scale_bench(const ScaleBenchConfig& c) {
  check_scale_bench(c);
  const EnvSpec& spec = find_env_spec(c.env);
  const int ranks = cluster_size();
  RewardKernel reward = builtin_reward_kernel(spec.human_reward);
  const int rank = cluster_rank(), local = c.num_envs / ranks;
  ScaleBenchResult r;
  r.env = c.env;
  r.ranks = ranks;
  r.num_envs = c.num_envs;
  r.iterations = c.iterations;
  r.steps_per_env = PpoConfig{}.steps_per_env;
  std::vector<double> dp_one, dp_all, cand_one, cand_all;
  ClusterTraffic before{}, after{};
  for (int rep = 0; rep < c.repeats; ++rep) {
    // Baselines: rank 0 alone with R threads.
    if (rank == 0) {
      ThreadPool pool(ranks);
      dp_one.push_back(time_data_parallel(spec, pool, reward.fn(), c.num_envs, 0, ranks, 0, ranks,
                                          c.iterations, c.seed));
      cand_one.push_back(
          time_candidates(spec, pool, reward.fn(), ranks, c.num_envs, 0, c.iterations, c.seed));
    }
    idle_barrier();
    ThreadPool pool(1);
    before = cluster_traffic();
    double t = time_data_parallel(spec, pool, reward.fn(), local, rank * local, ranks, rank, 1,
                                  c.iterations, c.seed);
    after = cluster_traffic();
    dp_all.push_back(allreduce_max(t));
    t = time_candidates(spec, pool, reward.fn(), 1, c.num_envs, rank, c.iterations, c.seed);
    cand_all.push_back(allreduce_max(t));
  }
  r.dp_one_rank_s = median(dp_one);
  r.dp_ranks_s = median(dp_all);
  r.candidates_one_rank_s = median(cand_one);
  r.candidates_ranks_s = median(cand_all);
  r.data_parallel_ratio = r.dp_ranks_s > 0 ? r.dp_one_rank_s / r.dp_ranks_s : 0;
  r.candidates_ratio =
      r.candidates_ranks_s > 0 ? r.candidates_one_rank_s / r.candidates_ranks_s : 0;
  const double dp_steps = static_cast<double>(c.iterations) * r.steps_per_env * c.num_envs;
  r.dp_steps_per_s = r.dp_ranks_s > 0 ? dp_steps / r.dp_ranks_s : 0;
  r.candidates_steps_per_s = r.candidates_ranks_s > 0 ? dp_steps * ranks / r.candidates_ranks_s : 0;
  // Communication of the last scaled data-parallel timing, per iteration.
  r.collectives_per_iteration = (after.collectives - before.collectives) / c.iterations;
  r.bytes_per_iteration = (after.bytes - before.bytes) / c.iterations;
  const PpoConfig ppo;
  {
    ThreadPool pool(1);
    PpoLearner shape(spec, 0, local, bench_ppo(ranks), c.seed, 0, pool, ShardPlacement{rank, 1});
    r.params = static_cast<int64_t>(shape.params().size());
    if (rank == 0) r.checkpoint_bytes = checkpoint_size(spec, pool, local);
  }
  const int64_t passes = static_cast<int64_t>(ppo.epochs) * ppo.minibatches;
  r.gradient_allreduces = passes;
  r.gradient_bytes = passes * (r.params + 1) * 8;
  const int obs = spec.obs_dim();
  const int64_t metrics = static_cast<int64_t>(spec.metric_names.size());
  // Per iteration: one normaliser gather per rollout step, one loss gather per minibatch, two
  // advantage gathers, one report gather (episode sums).
  r.gathers = ppo.steps_per_env + passes + 2 + 1;
  r.gather_bytes = (ppo.steps_per_env * (1 + 2 * obs) + passes * 6 + 2 + (6 + metrics)) * 8;
  r.step_agreements = ppo.steps_per_env;
  r.candidates_bytes_per_subtask = r.checkpoint_bytes * (1 + ranks);
  r.compute_s_per_iteration = r.dp_ranks_s / c.iterations;
  // Model (weak scaling: `local` envs per rank, the measured per-rank time per iteration as
  // compute; the shared-memory communication inside it is small next to a network's).
  for (const Network& net : kNetworks)
    for (int R : {8, 64, 512}) {
      ScaleModelRow row;
      row.network = net.name;
      row.ranks = R;
      row.comm_seconds = passes * allreduce_s(net, R, (r.params + 1) * 8.0) +
                         ppo.steps_per_env * allgather_s(net, R, (1 + 2.0 * obs) * 8) +
                         passes * allgather_s(net, R, 6 * 8.0) + 2 * allgather_s(net, R, 8.0) +
                         allgather_s(net, R, (6.0 + metrics) * 8) +
                         ppo.steps_per_env * small_allreduce_s(net, R);
      row.seconds_per_iteration = r.compute_s_per_iteration + row.comm_seconds;
      row.env_steps_per_s =
          static_cast<double>(R) * local * ppo.steps_per_env / row.seconds_per_iteration;
      row.efficiency = r.compute_s_per_iteration / row.seconds_per_iteration;
      r.model.push_back(row);
    }
  return r;
}

std::string ScaleBenchResult::json() const {
  JsonLine j;
  j.add("bench", "scale").add("env", env).add("ranks", ranks).add("num_envs", num_envs);
  j.add("iterations", iterations).add("steps_per_env", steps_per_env);
  j.add("dp_one_rank_s", dp_one_rank_s).add("dp_ranks_s", dp_ranks_s);
  j.add("data_parallel_ratio", data_parallel_ratio).add("dp_steps_per_s", dp_steps_per_s);
  j.add("candidates_one_rank_s", candidates_one_rank_s)
      .add("candidates_ranks_s", candidates_ranks_s);
  j.add("candidates_ratio", candidates_ratio).add("candidates_steps_per_s", candidates_steps_per_s);
  j.add("collectives_per_iteration", collectives_per_iteration);
  j.add("bytes_per_iteration", bytes_per_iteration).add("params", params);
  j.add("gradient_allreduces_per_iteration", gradient_allreduces);
  j.add("gradient_bytes_per_iteration", gradient_bytes);
  j.add("gathers_per_iteration", gathers).add("gather_bytes_per_iteration", gather_bytes);
  j.add("step_agreements_per_iteration", step_agreements);
  j.add("checkpoint_bytes", checkpoint_bytes);
  j.add("candidates_bytes_per_subtask", candidates_bytes_per_subtask);
  j.add("compute_s_per_iteration", compute_s_per_iteration);
  std::string rows = "[";
  for (const ScaleModelRow& m : model) {
    JsonLine row;
    row.add("network", m.network).add("ranks", m.ranks);
    row.add("seconds_per_iteration", m.seconds_per_iteration).add("comm_s", m.comm_seconds);
    row.add("env_steps_per_s", m.env_steps_per_s).add("efficiency", m.efficiency);
    rows += (rows.size() > 1 ? ", " : "") + row.str();
  }
  j.add_raw("model", rows + "]");
  return j.str();
}

std::string ScaleBenchResult::text() const {
  std::ostringstream o;
  char line[256];
  std::snprintf(line, sizeof line,
                "bench scale: %s, %d ranks x 1 thread vs 1 rank x %d threads, %d iterations of %d "
                "envs x %d steps\n",
                env.c_str(), ranks, ranks, iterations, num_envs, steps_per_env);
  o << line;
  std::snprintf(line, sizeof line,
                "  data-parallel PPO: %.3f s vs %.3f s  ratio %.3f  (%.0f env steps/s)\n",
                dp_ranks_s, dp_one_rank_s, data_parallel_ratio, dp_steps_per_s);
  o << line;
  std::snprintf(
      line, sizeof line, "  candidates:        %.3f s vs %.3f s  ratio %.3f  (%.0f env steps/s)\n",
      candidates_ranks_s, candidates_one_rank_s, candidates_ratio, candidates_steps_per_s);
  o << line;
  std::snprintf(line, sizeof line,
                "  per rank per PPO iteration: %lld collectives, %lld bytes (gradient: %lld "
                "allreduces, %lld bytes; %lld gathers, %lld bytes; %lld step agreements)\n",
                static_cast<long long>(collectives_per_iteration),
                static_cast<long long>(bytes_per_iteration),
                static_cast<long long>(gradient_allreduces), static_cast<long long>(gradient_bytes),
                static_cast<long long>(gathers), static_cast<long long>(gather_bytes),
                static_cast<long long>(step_agreements));
  o << line;
  for (const ScaleModelRow& m : model) {
    std::snprintf(line, sizeof line,
                  "  model %-36s %4d ranks: %.4f s/iteration (comm %.4f s), %.0f env steps/s, "
                  "efficiency %.2f\n",
                  m.network.c_str(), m.ranks, m.seconds_per_iteration, m.comm_seconds,
                  m.env_steps_per_s, m.efficiency);
    o << line;
  }
  return o.str();
}

}  // namespace curricullm
