#include "bench/env_bench.h"

#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "bench/mujoco_ant.h"
#include "bench/mujoco_fetch.h"
#include "core/batch_env.h"
#include "core/json_line.h"
#include "kernels/reward_kernel.h"
#include "learners/learner.h"
#include "robots/registry.h"

namespace curricullm {

namespace {

using clock_type = std::chrono::steady_clock;

double elapsed(clock_type::time_point start) {
  return std::chrono::duration<double>(clock_type::now() - start).count();
}

size_t heap_in_use() {
  struct mallinfo2 mi = mallinfo2();
  return mi.uordblks + mi.hblkhd;
}

// A ring of seeded random action buffers shared by every measurement.
struct ActionRing {
  std::vector<std::vector<float>> buffers;
  ActionRing(int num_envs, int action_dim, uint64_t seed, bool gaussian) {
    Rng rng(seed, 0xac7105);
    buffers.resize(8);
    for (auto& b : buffers) {
      b.resize(static_cast<size_t>(num_envs) * action_dim);
      for (float& a : b) a = gaussian ? rng.normal() : rng.uniform(-1, 1);
    }
  }
  const std::vector<float>& at(int step) const { return buffers[step % buffers.size()]; }
};

// Where one batch's actions come from: the ring, or the policy on the batch's own observations
// (into `buffer`; the policy's inference is outside the timed step).
class BatchActions {
 public:
  BatchActions(const ActionRing& ring, const Policy* policy, int num_envs) : ring_(ring) {
    if (!policy) return;
    runner_ = std::make_unique<PolicyRunner>(*policy, num_envs);
    buffer_.assign(static_cast<size_t>(num_envs) * policy->action_dim, 0.0f);
  }
  const std::vector<float>& at(const BatchEnv& batch, int step) {
    if (!runner_) return ring_.at(step);
    runner_->act(batch.obs(), batch.num_envs(), batch.spec().obs_dim(), buffer_.data());
    return buffer_;
  }

 private:
  const ActionRing& ring_;
  std::unique_ptr<PolicyRunner> runner_;
  std::vector<float> buffer_;
};

std::unique_ptr<BatchEnv> make_batch(const EnvBenchConfig& c, ThreadPool& pool) {
  auto batch = std::make_unique<BatchEnv>(make_env(c.env, c.num_envs, {c.robot_urdf, ""}), pool,
                                          BatchConfig{c.seed, c.block_size});
  const EnvSpec& spec = batch->spec();
  if (!spec.human_reward.empty()) batch->set_reward(builtin_reward_kernel(spec.human_reward).fn());
  batch->reset();
  return batch;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

const std::vector<std::string>& action_source_names() {
  static const std::vector<std::string> names = {"uniform", "gaussian", "policy"};
  return names;
}

const std::string& action_source_name(ActionSource source) {
  return action_source_names()[static_cast<size_t>(source)];
}

RawEnvLoop::RawEnvLoop(const EnvBenchConfig& c)
    : envs_(make_env(c.env, c.num_envs, {c.robot_urdf, ""})),
      goals_(envs_->spec().target_ranges()),
      lengths_(c.num_envs, 0) {
  for (int i = 0; i < c.num_envs; ++i) rngs_.emplace_back(c.seed, static_cast<uint64_t>(i));
  for (int i = 0; i < c.num_envs; ++i) envs_->reset(i, rngs_[i], goals_);
}

RawEnvLoop::~RawEnvLoop() = default;

void RawEnvLoop::step(const std::vector<float>& a) {
  const EnvSpec& spec = envs_->spec();
  // The batch's clamp, so that both step the same torques.
  clamped_.resize(a.size());
  for (size_t k = 0; k < a.size(); ++k)
    clamped_[k] = std::clamp(a[k], -spec.action_bound, spec.action_bound);
  for (int i = 0; i < envs_->num_envs(); ++i) {
    envs_->step(i, clamped_.data() + static_cast<size_t>(i) * spec.action_dim, rngs_[i], goals_);
    if (envs_->status(i).cause != kCauseRunning || ++lengths_[i] >= spec.max_episode_steps) {
      envs_->reset(i, rngs_[i], goals_);
      lengths_[i] = 0;
    }
  }
}

void RawEnvLoop::write_obs(int env, float* obs) {
  envs_->write_obs(env, obs);
}

void check_mujoco_peer(const EnvBenchConfig& c) {
  if (c.vs_mujoco && c.env != "ant" && c.env != "antmaze-umaze" && c.env != "fetch-push")
    throw std::invalid_argument(
        "--vs mujoco is available for --env ant, antmaze-umaze and fetch-push only (got '" + c.env +
        "')");
}

EnvBenchResult run_env_bench(const EnvBenchConfig& c) {
  check_mujoco_peer(c);  // before the timed runs, not after them
  if (c.num_envs <= 0)
    throw std::invalid_argument("--num-envs must be >= 1 (got " + std::to_string(c.num_envs) + ")");
  if (c.steps <= 0)
    throw std::invalid_argument("--steps must be >= 1 (got " + std::to_string(c.steps) + ")");
  const EnvSpec& spec = find_env_spec(c.env);
  EnvBenchResult r;
  r.env = c.env;
  r.num_envs = c.num_envs;
  r.substeps = spec.physics_substeps;
  if ((c.actions == ActionSource::kPolicy) != (c.policy != nullptr))
    throw std::invalid_argument("bench env: a policy is needed exactly for --policy actions");
  r.actions = action_source_name(c.actions);
  ActionRing ring(c.num_envs, spec.action_dim, c.seed, c.actions == ActionSource::kGaussian);

  // The three loops run interleaved in rounds (raw, batch on 1 thread, batch on T threads, then
  // again) and each rate is the median over rounds, so a slow spell of a shared machine hits all
  // three alike instead of biasing the ratios.
  RawEnvLoop raw(c);
  ThreadPool one(1), many(c.threads);
  r.threads = many.threads();
  size_t before = heap_in_use();
  std::unique_ptr<BatchEnv> batch_one = make_batch(c, one);
  r.bytes_per_env = static_cast<double>(heap_in_use() - before) / c.num_envs;
  std::unique_ptr<BatchEnv> batch_many = make_batch(c, many);
  BatchActions one_actions(ring, c.policy, c.num_envs), many_actions(ring, c.policy, c.num_envs);
  // The actions the 1-thread batch took in the current round, which the raw loop replays.
  std::vector<std::vector<float>> taken;
  auto step_batch = [&](BatchEnv& batch, BatchActions& source, int s, bool record) {
    const std::vector<float>& a = source.at(batch, s);
    if (record) taken.push_back(a);
    auto start = clock_type::now();
    batch.step(a);
    return elapsed(start);
  };
  step_batch(*batch_one, one_actions, 0, true);  // warm-up
  raw.step(taken[0]);
  step_batch(*batch_many, many_actions, 0, false);
  const int rounds = std::min(5, c.steps);
  std::vector<double> raw_rate, one_rate, many_rate;
  int step = 1;
  for (int round = 0; round < rounds; ++round) {
    const int n = c.steps / rounds + (round < c.steps % rounds ? 1 : 0);
    const double envs = static_cast<double>(c.num_envs) * n;
    double seconds = 0;
    taken.clear();
    for (int s = 0; s < n; ++s) seconds += step_batch(*batch_one, one_actions, step + s, true);
    one_rate.push_back(envs / seconds);
    auto start = clock_type::now();
    for (int s = 0; s < n; ++s) raw.step(taken[s]);
    raw_rate.push_back(envs / elapsed(start));
    seconds = 0;
    for (int s = 0; s < n; ++s) seconds += step_batch(*batch_many, many_actions, step + s, false);
    many_rate.push_back(envs / seconds);
    step += n;
  }
  r.raw_physics_steps_per_s = median(raw_rate) * r.substeps;
  r.env_steps_per_s_1thread = median(one_rate);
  r.env_steps_per_s = median(many_rate);
  r.physics_steps_per_s = r.env_steps_per_s * r.substeps;
  r.overhead = 1.0 - r.env_steps_per_s_1thread * r.substeps / r.raw_physics_steps_per_s;
  r.scaling = r.env_steps_per_s / r.env_steps_per_s_1thread;

  if (c.vs_mujoco) {
    auto peer = c.env == "fetch-push" ? &run_mujoco_fetch_push : &run_mujoco_ant;
    MujocoBenchResult rk4 = peer(c.num_envs, c.steps, r.threads, c.block_size, "RK4", c.seed);
    if (!rk4.available) throw std::runtime_error(rk4.error);
    MujocoBenchResult euler = peer(c.num_envs, c.steps, r.threads, c.block_size, "Euler", c.seed);
    r.has_mujoco = true;
    r.mujoco_rk4_steps_per_s = rk4.physics_steps_per_s;
    r.mujoco_euler_steps_per_s = euler.physics_steps_per_s;
    r.ratio_vs_mujoco_rk4 = r.physics_steps_per_s / r.mujoco_rk4_steps_per_s;
    r.ratio_vs_mujoco_euler = r.physics_steps_per_s / r.mujoco_euler_steps_per_s;
  }
  return r;
}

std::string EnvBenchResult::json() const {
  JsonLine j;
  j.add("env", env).add("num_envs", num_envs).add("threads", threads).add("actions", actions);
  j.add("env_steps_per_s", env_steps_per_s).add("physics_steps_per_s", physics_steps_per_s);
  j.add("env_steps_per_s_1thread", env_steps_per_s_1thread);
  j.add("raw_physics_steps_per_s", raw_physics_steps_per_s);
  j.add("overhead", overhead).add("scaling", scaling).add("bytes_per_env", bytes_per_env);
  if (has_mujoco) {
    j.add("mujoco_rk4_steps_per_s", mujoco_rk4_steps_per_s);
    j.add("mujoco_euler_steps_per_s", mujoco_euler_steps_per_s);
    j.add("ratio_vs_mujoco_rk4", ratio_vs_mujoco_rk4);
    j.add("ratio_vs_mujoco_euler", ratio_vs_mujoco_euler);
  }
  return j.str();
}

std::string EnvBenchResult::text() const {
  char buf[1024];
  std::ostringstream out;
  std::snprintf(buf, sizeof buf,
                "env %s: %d envs, %d threads\n"
                "  batch         %12.0f env-steps/s  %12.0f physics-steps/s\n"
                "  batch 1 thread%12.0f env-steps/s  %12.0f physics-steps/s\n"
                "  raw loop      %12.0f env-steps/s  %12.0f physics-steps/s\n"
                "  overhead %.3f (1 - batch_1thread / raw)   scaling %.2fx   %.1f kB per env\n",
                env.c_str(), num_envs, threads, env_steps_per_s, physics_steps_per_s,
                env_steps_per_s_1thread, env_steps_per_s_1thread * substeps,
                raw_physics_steps_per_s / substeps, raw_physics_steps_per_s, overhead, scaling,
                bytes_per_env / 1024.0);
  out << buf;
  if (has_mujoco) {
    std::snprintf(buf, sizeof buf,
                  "  MuJoCo RK4    %12.0f physics-steps/s  (ratio %.2f)\n"
                  "  MuJoCo Euler  %12.0f physics-steps/s  (ratio %.2f)\n",
                  mujoco_rk4_steps_per_s, ratio_vs_mujoco_rk4, mujoco_euler_steps_per_s,
                  ratio_vs_mujoco_euler);
    out << buf;
  }
  return out.str();
}

}  // namespace curricullm
