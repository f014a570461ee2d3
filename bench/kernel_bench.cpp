#include "bench/kernel_bench.h"

#include <dlfcn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "core/columns.h"
#include "core/io.h"
#include "core/json_line.h"
#include "core/rng.h"
#include "jit/compile.h"
#include "kernels/builtin_kernels.h"
#include "kernels/codegen.h"
#include "robots/registry.h"

namespace curricullm {

const std::string& torch_reward_script();  // bench/torch_reward.py, embedded at build time

namespace {

using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

struct CommandOutput {
  int status = -1;
  std::string text;
};

CommandOutput run_command(const std::string& command) {
  CommandOutput out;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (!p) return out;
  std::array<char, 4096> buf;
  while (size_t n = fread(buf.data(), 1, buf.size(), p)) out.text.append(buf.data(), n);
  int status = pclose(p);
  out.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

class TempDir {
 public:
  TempDir() {
    char path[] = "/tmp/curricullm_kernel_bench_XXXXXX";
    if (!mkdtemp(path)) throw std::runtime_error("cannot create a temporary directory");
    path_ = path;
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// The AOT baseline: the snippet's translation unit compiled by the system compiler into a
// shared object.
class AotKernel {
 public:
  AotKernel(const Schema& schema, const std::string& source, const std::string& source_name,
            const TempDir& dir) {
    const char* cxx = std::getenv("CURRICULLM_AOT_CXX");
    std::string compiler = cxx && *cxx ? cxx : "g++";
    std::string cpp = dir.path() + "/kernel.cpp", so = dir.path() + "/kernel.so";
    write_file_atomic(dir.path() + "/reward_api.h", reward_api_header_text());
    write_file_atomic(cpp, kernel_translation_unit(schema, "reward_api.h", source, source_name,
                                                   "curricullm_aot_kernel"));
    command_ =
        compiler +
        " -O3 -march=native -ffp-contract=off -fno-math-errno -fno-semantic-interposition -fwrapv "
        "-shared -fPIC -o " +
        shell_quote(so) + " " + shell_quote(cpp);
    auto start = Clock::now();
    CommandOutput out = run_command(command_);
    compile_ms_ = ms_since(start);
    if (out.status != 0)
      throw std::runtime_error("the AOT compile failed (" + command_ + "):\n" + out.text);
    handle_ = dlopen(so.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle_) throw std::runtime_error(std::string("dlopen of the AOT kernel: ") + dlerror());
    fn_ = reinterpret_cast<RewardKernelFn>(dlsym(handle_, "curricullm_aot_kernel"));
    if (!fn_) throw std::runtime_error("the AOT kernel has no symbol curricullm_aot_kernel");
  }
  ~AotKernel() {
    if (handle_) dlclose(handle_);
  }
  AotKernel(const AotKernel&) = delete;
  AotKernel& operator=(const AotKernel&) = delete;

  RewardKernelFn fn() const { return fn_; }
  double compile_ms() const { return compile_ms_; }
  const std::string& command() const { return command_; }

 private:
  void* handle_ = nullptr;
  RewardKernelFn fn_ = nullptr;
  double compile_ms_ = 0;
  std::string command_;
};

ColumnStore random_states(const Schema& schema, int n, uint64_t seed) {
  ColumnStore cols(schema.num_columns(), n);
  Rng rng(seed, 0);
  for (int c = 0; c < schema.num_columns(); ++c)
    for (int i = 0; i < n; ++i) cols.at(c, i) = rng.uniform(-2.0f, 2.0f);
  return cols;
}

// Calls per timed batch so that one batch lasts about 0.2 ms: short enough to run between
// scheduler preemptions on a shared machine (a long batch absorbs other processes' time
// slices), long enough for the clock. Calibrated from the best of 20 single calls.
int calls_per_batch(RewardKernelFn fn, const ColumnStore& cols, float* out) {
  double best = 1e300;
  for (int i = 0; i < 20; ++i) {
    auto start = Clock::now();
    fn(cols.column_pointers(), 0, cols.num_rows(), out);
    best = std::min(best, ms_since(start));
  }
  return std::max(1, static_cast<int>(0.2 / std::max(best, 1e-6)));
}

double batch_seconds(RewardKernelFn fn, const ColumnStore& cols, float* out, int calls) {
  auto start = Clock::now();
  for (int c = 0; c < calls; ++c) fn(cols.column_pointers(), 0, cols.num_rows(), out);
  return ms_since(start) * 1e-3 / calls;
}

std::string layout_json(const Schema& schema) {
  std::string out = "{";
  for (int v = 0; v < schema.num_variables(); ++v) {
    const Variable& var = schema.variables()[v];
    out += (v ? ", " : "") + json_quote(var.name) + ": [" + std::to_string(schema.first_column(v)) +
           ", " + std::to_string(var.width) + "]";
  }
  return out + "}";
}

std::string python_for_torch() {
  if (const char* p = std::getenv("CURRICULLM_PYTHON"); p && *p) return p;
  // Debian's python3-torch is installed for the system interpreter.
  if (access("/usr/bin/python3", X_OK) == 0) return "/usr/bin/python3";
  return "python3";
}

// Runs the PyTorch baseline; fills the row's torch fields or returns why it could not run.
std::string run_torch(const Schema& schema, const ColumnStore& cols, const std::vector<float>& jit,
                      double min_seconds, const TempDir& dir, KernelBenchRow& row,
                      std::string& version) {
  int n = cols.num_rows(), c = cols.num_columns();
  std::string data = dir.path() + "/states.f32", out = dir.path() + "/torch_reward.f32";
  std::string script = dir.path() + "/torch_reward.py";
  std::string bytes;
  for (int col = 0; col < c; ++col)
    bytes.append(reinterpret_cast<const char*>(cols.column(col)), sizeof(float) * n);
  write_file_atomic(data, bytes);
  write_file_atomic(script, torch_reward_script());
  std::string command = shell_quote(python_for_torch()) + " " + shell_quote(script) + " --data " +
                        shell_quote(data) + " --rows " + std::to_string(n) + " --columns " +
                        std::to_string(c) + " --layout " + shell_quote(layout_json(schema)) +
                        " --out " + shell_quote(out) + " --min-seconds " +
                        std::to_string(min_seconds);
  CommandOutput r = run_command(command);
  if (r.status != 0) return "PyTorch baseline failed: " + r.text;
  size_t line = r.text.rfind("{\"torch_envs_per_s\": ");
  if (line == std::string::npos) return "PyTorch baseline printed no result: " + r.text;
  auto number = [&](const std::string& key) {
    size_t at = r.text.find("\"" + key + "\": ", line);
    return at == std::string::npos ? 0.0 : std::atof(r.text.c_str() + at + key.size() + 4);
  };
  row.torch_envs_per_s = number("torch_envs_per_s");
  row.torch_soa_envs_per_s = number("torch_soa_envs_per_s");
  size_t v = r.text.find("\"torch_version\": \"", line);
  if (v != std::string::npos) {
    size_t start = v + 18;
    version = r.text.substr(start, r.text.find('"', start) - start);
  }
  std::string rewards = read_file(out);
  if (rewards.size() != 2 * sizeof(float) * n)
    return "PyTorch baseline wrote the wrong reward count";
  const float* torch = reinterpret_cast<const float*>(rewards.data());
  for (int i = 0; i < 2 * n; ++i)
    row.max_abs_diff_jit_vs_torch = std::max(row.max_abs_diff_jit_vs_torch,
                                             static_cast<double>(std::fabs(torch[i] - jit[i % n])));
  row.has_torch = true;
  row.ratio_jit_vs_torch = row.jit_envs_per_s / row.torch_envs_per_s;
  row.ratio_jit_vs_torch_soa = row.jit_envs_per_s / row.torch_soa_envs_per_s;
  return "";
}

KernelBenchRow measure(RewardKernelFn jit, RewardKernelFn aot, const ColumnStore& cols,
                       double min_seconds) {
  int n = cols.num_rows();
  std::vector<float> out_jit(n), out_aot(n);
  KernelBenchRow row;
  row.num_envs = n;
  jit(cols.column_pointers(), 0, n, out_jit.data());
  aot(cols.column_pointers(), 0, n, out_aot.data());
  for (int i = 0; i < n; ++i)
    row.max_abs_diff_jit_vs_aot = std::max(row.max_abs_diff_jit_vs_aot,
                                           static_cast<double>(std::fabs(out_jit[i] - out_aot[i])));
  int calls_jit = calls_per_batch(jit, cols, out_jit.data());
  int calls_aot = calls_per_batch(aot, cols, out_aot.data());
  std::vector<double> t_jit, t_aot;
  auto deadline = Clock::now() + std::chrono::duration<double>(2 * min_seconds);
  while (Clock::now() < deadline || t_jit.size() < 7) {
    t_jit.push_back(batch_seconds(jit, cols, out_jit.data(), calls_jit));
    t_aot.push_back(batch_seconds(aot, cols, out_aot.data(), calls_aot));
  }
  row.jit_envs_per_s = n / median(t_jit);
  row.aot_envs_per_s = n / median(t_aot);
  // Each JIT batch and the AOT batch right after it saw the same machine load: the median of
  // their ratios is steadier than the ratio of the medians.
  std::vector<double> ratios;
  for (size_t i = 0; i < t_jit.size(); ++i) ratios.push_back(t_aot[i] / t_jit[i]);
  row.ratio_jit_vs_aot = median(ratios);
  return row;
}

// Medians of cold compiles (no cache), disk hits and memory hits.
void measure_compile_times(const Schema& schema, const std::string& source, int repeats,
                           const TempDir& dir, KernelBenchResult& r) {
  std::vector<double> cold, warm, memory;
  CompileOptions no_cache;
  no_cache.use_cache = false;
  for (int i = 0; i < repeats; ++i) {
    CompileResult c = compile_reward(schema, source, no_cache);
    if (!c.ok) throw std::runtime_error(c.diagnostics);
    cold.push_back(c.compile_ms);
  }
  CompileOptions cached;
  cached.cache_dir = dir.path() + "/cache";
  clear_compile_memory_cache();
  CompileResult first = compile_reward(schema, source, cached);  // fills the disk cache
  if (!first.ok) throw std::runtime_error(first.diagnostics);
  for (int i = 0; i < repeats; ++i) {
    clear_compile_memory_cache();
    CompileResult c = compile_reward(schema, source, cached);
    if (!c.ok || !c.cache_hit) throw std::runtime_error("the JIT disk cache did not hit");
    warm.push_back(c.compile_ms);
    CompileResult m = compile_reward(schema, source, cached);
    memory.push_back(m.compile_ms);
  }
  r.compile_ms_cold = median(cold);
  r.compile_ms_warm = median(warm);
  r.compile_ms_warm_memory = median(memory);
}

void add_row(JsonLine& j, const KernelBenchRow& row) {
  j.add("num_envs", row.num_envs)
      .add("jit_envs_per_s", row.jit_envs_per_s)
      .add("aot_envs_per_s", row.aot_envs_per_s)
      .add("ratio_jit_vs_aot", row.ratio_jit_vs_aot);
  if (row.has_torch) {
    j.add("torch_envs_per_s", row.torch_envs_per_s)
        .add("ratio_jit_vs_torch", row.ratio_jit_vs_torch);
    j.add("torch_soa_envs_per_s", row.torch_soa_envs_per_s)
        .add("ratio_jit_vs_torch_soa", row.ratio_jit_vs_torch_soa);
  }
  j.add("max_abs_diff_jit_vs_aot", row.max_abs_diff_jit_vs_aot);
  if (row.has_torch) j.add("max_abs_diff_jit_vs_torch", row.max_abs_diff_jit_vs_torch);
}

void add_compile(JsonLine& j, const KernelBenchResult& r) {
  j.add("compile_ms_cold", r.compile_ms_cold)
      .add("compile_ms_warm", r.compile_ms_warm)
      .add("compile_ms_warm_memory", r.compile_ms_warm_memory)
      .add("aot_compile_ms", r.aot_compile_ms);
}

}  // namespace

std::string basic_locomotion_source() {
  const BuiltinKernel* k = find_builtin_kernel("humanoid_basic_locomotion");
  if (!k) throw std::logic_error("built-in reward humanoid_basic_locomotion is missing");
  return std::string(k->source);
}

KernelBenchResult run_kernel_bench(const KernelBenchConfig& config) {
  const Schema& schema = find_env_spec(config.env).schema;
  KernelBenchResult result;
  result.env = config.env;
  CompileOptions no_cache;
  no_cache.use_cache = false;
  CompileResult jit = compile_reward(schema, config.source, no_cache);
  if (!jit.ok) throw std::runtime_error(jit.diagnostics);
  TempDir dir;
  AotKernel aot(schema, config.source, config.source_name, dir);
  result.aot_compile_ms = aot.compile_ms();
  result.aot_command = aot.command();
  measure_compile_times(schema, config.source, config.compile_repeats, dir, result);
  for (int n : config.num_envs) {
    ColumnStore cols = random_states(schema, n, config.seed);
    KernelBenchRow row = measure(jit.kernel.fn(), aot.fn(), cols, config.min_seconds);
    if (config.vs_torch && result.torch_error.empty()) {
      std::vector<float> rewards(n);
      jit.kernel.fn()(cols.column_pointers(), 0, n, rewards.data());
      result.torch_error =
          run_torch(schema, cols, rewards, config.min_seconds, dir, row, result.torch_version);
    }
    result.rows.push_back(row);
  }
  return result;
}

std::string KernelBenchResult::json_single() const {
  JsonLine j;
  j.add("env", env);
  if (!rows.empty()) add_row(j, rows.front());
  add_compile(j, *this);
  return j.str();
}

std::string KernelBenchResult::json_all() const {
  JsonLine j;
  j.add("env", env).add("reward", "humanoid_basic_locomotion");
  std::string list = "[";
  for (size_t i = 0; i < rows.size(); ++i) {
    JsonLine r;
    add_row(r, rows[i]);
    list += (i ? ", " : "") + r.str();
  }
  j.add_raw("results", list + "]");
  add_compile(j, *this);
  if (!torch_version.empty()) j.add("torch_version", torch_version).add("torch_threads", 1);
  if (!torch_error.empty()) j.add("torch_error", torch_error);
  return j.str();
}

std::string KernelBenchResult::text() const {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "reward kernel on %s (1 thread)\n", env.c_str());
  out += line;
  for (const KernelBenchRow& r : rows) {
    std::snprintf(line, sizeof line,
                  "  N=%-6d JIT %.3g envs/s | AOT (g++) %.3g envs/s | JIT/AOT %.3f | max |JIT-AOT| "
                  "%.2g\n",
                  r.num_envs, r.jit_envs_per_s, r.aot_envs_per_s, r.ratio_jit_vs_aot,
                  r.max_abs_diff_jit_vs_aot);
    out += line;
    if (r.has_torch) {
      std::snprintf(line, sizeof line,
                    "           PyTorch CPU (N x w tensors, Isaac Lab style) %.3g envs/s | "
                    "JIT/PyTorch %.1fx\n"
                    "           PyTorch CPU (SoA rows, its best case) %.3g envs/s | JIT/PyTorch "
                    "%.1fx | max |JIT-PyTorch| %.2g\n",
                    r.torch_envs_per_s, r.ratio_jit_vs_torch, r.torch_soa_envs_per_s,
                    r.ratio_jit_vs_torch_soa, r.max_abs_diff_jit_vs_torch);
      out += line;
    }
  }
  std::snprintf(line, sizeof line,
                "  compile: cold %.1f ms, warm (disk cache) %.2f ms, warm (memory) %.4f ms; AOT "
                "g++ %.0f ms\n",
                compile_ms_cold, compile_ms_warm, compile_ms_warm_memory, aot_compile_ms);
  out += line;
  if (!torch_error.empty()) out += "  " + torch_error + "\n";
  return out;
}

}  // namespace curricullm
