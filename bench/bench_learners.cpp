// Google Benchmark suite: learner building blocks (report: items_per_second = samples).
//   BM_MlpForwardBackward/{width}/{batch}/{bf16}: one fused forward + backward of a
//     [45, w, w, w, 12] ELU MLP (the PPO actor's shape) on `batch` samples, single thread, with
//     float32 Eigen GEMMs (bf16 = 0) or bfloat16 products (1; Mlp::set_bf16,
//     AMX or AVX512-BF16: the label names it);
//   BM_Sgemm/{width}/{batch}: the GEMMs of that pass alone (the baseline of the line above);
//   BM_PpoUpdate/{envs}: a full PPO update (humanoid recipe) on a synthetic rollout;
//   BM_SacGradientStep/{preset}: one SAC gradient step on pendulum (0 = pendulum, 1 = sb3);
//   BM_CheckpointSave/{MiB}: a checkpoint of 20 fields of that many MiB in all (a SAC replay's
//     shape: obs, next_obs, actions, ..., state columns) put and saved atomically (fsync), to
//     $TMPDIR; BM_WriteFileAtomic/{MiB}: the same file's bytes written by write_file_atomic alone,
//     the baseline (bytes_per_second of both).
#include <benchmark/benchmark.h>

#include <Eigen/Core>

#include <filesystem>
#include <string>
#include <vector>

#include "core/batch_env.h"
#include "core/io.h"
#include "kernels/reward_kernel.h"
#include "learners/checkpoint.h"
#include "learners/matmul_bf16.h"
#include "learners/mlp.h"
#include "learners/ppo.h"
#include "learners/sac.h"
#include "robots/humanoid_spec.h"
#include "robots/pendulum.h"
#include "robots/registry.h"

namespace {

using namespace curricullm;

void BM_MlpForwardBackward(benchmark::State& state) {
  int w = static_cast<int>(state.range(0)), b = static_cast<int>(state.range(1));
  Mlp mlp({45, w, w, w, 12}, Activation::kElu);
  if (state.range(2)) {
    if (!bf16_available()) {
      state.SkipWithError(bf16_unavailable_reason().c_str());
      return;
    }
    mlp.set_bf16(true);
    state.SetLabel(bf16_kernel_name(bf16_kernel()));
  }
  Rng rng(1, 0);
  FloatBuffer params(mlp.num_params()), grads(mlp.num_params(), 0.0f);
  mlp.init(params.data(), rng);
  std::vector<float> x(45 * b), d(12 * b);
  for (float& v : x) v = rng.normal();
  for (float& v : d) v = rng.normal();
  MlpWorkspace ws;
  ws.resize(mlp, b);
  for (auto _ : state) {
    mlp_forward(mlp, params.data(), x.data(), b, ws);
    mlp_backward(mlp, params.data(), x.data(), d.data(), b, ws, grads.data(), nullptr);
    benchmark::DoNotOptimize(grads.data());
  }
  double flops = (mlp.forward_flops_per_sample() + mlp.backward_flops_per_sample(false)) * b;
  state.SetItemsProcessed(state.iterations() * b);
  state.counters["GFLOPs"] =
      benchmark::Counter(flops * 1e-9 * state.iterations(), benchmark::Counter::kIsRate);
}

void BM_Sgemm(benchmark::State& state) {
  int w = static_cast<int>(state.range(0)), b = static_cast<int>(state.range(1));
  std::vector<int> sizes = {45, w, w, w, 12};
  std::vector<Eigen::MatrixXf> ws, xs, zs, ds, dws, dxs;
  for (size_t l = 0; l + 1 < sizes.size(); ++l) {
    int i = sizes[l], o = sizes[l + 1];
    ws.push_back(Eigen::MatrixXf::Random(o, i));
    xs.push_back(Eigen::MatrixXf::Random(i, b));
    zs.push_back(Eigen::MatrixXf::Zero(o, b));
    ds.push_back(Eigen::MatrixXf::Random(o, b));
    dws.push_back(Eigen::MatrixXf::Zero(o, i));
    dxs.push_back(Eigen::MatrixXf::Zero(i, b));
  }
  double flops = 0;
  for (size_t l = 0; l < ws.size(); ++l) flops += 2.0 * ws[l].size() * b * (l > 0 ? 3 : 2);
  for (auto _ : state) {
    for (size_t l = 0; l < ws.size(); ++l) {
      zs[l].noalias() = ws[l] * xs[l];
      dws[l].noalias() += ds[l] * xs[l].transpose();
      if (l > 0) dxs[l].noalias() = ws[l].transpose() * ds[l];
    }
    benchmark::DoNotOptimize(zs.data());
  }
  state.SetItemsProcessed(state.iterations() * b);
  state.counters["GFLOPs"] =
      benchmark::Counter(flops * 1e-9 * state.iterations(), benchmark::Counter::kIsRate);
}

void BM_PpoUpdate(benchmark::State& state) {
  ThreadPool pool(0);
  PpoConfig c;
  PpoLearner ppo(humanoid_velocity_spec(), 0, static_cast<int>(state.range(0)), c, 1, 0, pool);
  double flops = 0, samples = 0;
  for (auto _ : state) {
    state.PauseTiming();
    ppo.fill_synthetic_rollout(1);
    state.ResumeTiming();
    ppo.update();
    flops += ppo.last_update_flops();
    samples += ppo.last_update_samples();
  }
  state.SetItemsProcessed(static_cast<int64_t>(samples));
  state.counters["GFLOPs"] = benchmark::Counter(flops * 1e-9, benchmark::Counter::kIsRate);
}

void BM_SacGradientStep(benchmark::State& state) {
  SacConfig c = state.range(0) == 0 ? SacConfig::pendulum() : SacConfig::sb3();
  ThreadPool one(1);
  BatchEnv batch(make_env("pendulum", 1), one, BatchConfig{1, 64});
  batch.set_reward(builtin_reward_kernel("pendulum_gym").fn());
  batch.reset();
  SacLearner sac(pendulum_spec(), 0, 1, c, 1, 0);
  std::vector<float> a(1);
  for (int s = 0; s < 1000; ++s) sac.act(batch, a.data()), batch.step(a), sac.observe(batch);
  for (auto _ : state) sac.gradient_step();
  state.SetItemsProcessed(state.iterations() * c.batch_size);
  state.counters["GFLOPs"] = benchmark::Counter(
      sac.gradient_step_flops() * 1e-9 * state.iterations(), benchmark::Counter::kIsRate);
}

std::string bench_file() {
  return std::filesystem::temp_directory_path().string() + "/curricullm_bench_checkpoint.ckpt";
}

std::vector<char> replay_like_bytes(int64_t mib) {
  std::vector<char> data(static_cast<size_t>(mib) << 20);
  for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<char>((i * 2654435761u) >> 13);
  return data;
}

void put_fields(CheckpointWriter& w, const std::vector<char>& data) {
  const size_t field = data.size() / 20;
  for (int f = 0; f < 20; ++f)
    w.put_bytes("sac.replay.field" + std::to_string(f), data.data() + f * field, field);
}

void BM_CheckpointSave(benchmark::State& state) {
  const std::vector<char> data = replay_like_bytes(state.range(0));
  for (auto _ : state) {
    CheckpointWriter w;
    put_fields(w, data);
    w.save(bench_file());
  }
  state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(data.size()));
  std::filesystem::remove(bench_file());
}

void BM_WriteFileAtomic(benchmark::State& state) {
  CheckpointWriter w;
  put_fields(w, replay_like_bytes(state.range(0)));
  const std::string bytes = w.bytes();
  for (auto _ : state) write_file_atomic(bench_file(), bytes);
  state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(bytes.size()));
  std::filesystem::remove(bench_file());
}

BENCHMARK(BM_MlpForwardBackward)->ArgsProduct({{64, 128, 256}, {256, 512, 1024}, {0, 1}});
BENCHMARK(BM_Sgemm)->ArgsProduct({{64, 128, 256}, {256, 512, 1024}});
BENCHMARK(BM_PpoUpdate)->Arg(256)->Arg(1024)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_SacGradientStep)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CheckpointSave)->Arg(64)->Arg(320)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_WriteFileAtomic)->Arg(64)->Arg(320)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
