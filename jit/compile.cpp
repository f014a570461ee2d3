#include "jit/compile.h"

#include <atomic>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <future>
#include <map>
#include <mutex>
#include <stdexcept>

#include "jit/cache.h"
#include "jit/orc_host.h"
#include "jit/probe.h"
#include "jit/testing.h"
#include "kernels/codegen.h"

namespace curricullm {

namespace {

using namespace jit;

std::atomic<int64_t> g_worker_launches{0};
constexpr size_t kMaxSourceBytes = kMaxRewardSourceBytes;

struct MemoryCache {
  std::mutex mutex;
  // One entry per key; a compile in flight is a future other callers of the same key wait on.
  std::map<std::string, std::shared_future<CompileResult>> entries;
};

MemoryCache& memory_cache() {
  static MemoryCache* cache = new MemoryCache();  // never destroyed (holds JIT code owners)
  return *cache;
}

double ms_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

std::string short_hash(std::string_view text) {
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fnv1a64(text)));
  return std::string(hex, 8);
}

std::string key_material(const Schema& schema, std::string_view source, const CompileOptions& o) {
  std::string m = "source\n" + std::string(source) + "\nstate\n" + state_struct_source(schema) +
                  "\nloop\n" + kernel_loop_source(schema, kKernelSymbol) + "\napi\n" +
                  reward_api_header_text() + "\ncompiler\n" + compiler_fingerprint() + "\nprobe " +
                  (o.probe ? "on" : "off") + "\n";
  return m;
}

}  // namespace

int default_compile_timeout_ms() {
  const char* env = std::getenv("CURRICULLM_COMPILE_TIMEOUT_MS");
  if (!env || !*env) return 20000;
  const std::string text = env;
  long long ms = 0;
  auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), ms);
  if (error != std::errc() || end != text.data() + text.size() || ms < 1000 || ms > 3600000)
    throw std::invalid_argument("CURRICULLM_COMPILE_TIMEOUT_MS=" + text +
                                ": not a whole number of milliseconds in [1000, 3600000]");
  return static_cast<int>(ms);
}

namespace {

struct Built {
  CompileResult result;
  std::string object;         // the linked object, for the disk cache
  bool deterministic = true;  // may be cached
};

// Compile worker -> ORC link -> probe. No cache involved.
Built build(const Schema& schema, std::string_view source, const CompileOptions& options,
            const TestSwitches& switches) {
  Built b;
  CompileRequest request = make_compile_request(schema, source);
  request.layers = switches.layers;
  request.use_libmvec = switches.use_libmvec;
  ++g_worker_launches;
  WorkerResult worker = run_compile_worker(request, options.compile_timeout_ms, switches.hooks);
  if (!worker.output.ok) {
    b.result.diagnostics = worker.output.diagnostics;
    b.deterministic = worker.deterministic;
    return b;
  }
  LinkedKernel linked = link_kernel_object(worker.output.object);
  if (!linked.fn) {
    b.result.diagnostics = linked.diagnostics;
    return b;
  }
  if (options.probe) {
    ProbeResult probe = probe_kernel(linked.fn, schema, options.probe_timeout_ms);
    if (!probe.diagnostics.empty()) {
      b.result.diagnostics = probe.diagnostics;
      b.deterministic = probe.deterministic;
      return b;
    }
  }
  b.result.ok = true;
  b.result.kernel = RewardKernel("jit:" + short_hash(source), linked.fn, linked.owner);
  b.object = std::move(worker.output.object);
  return b;
}

void warn_once(const std::string& message) {
  static std::once_flag once;
  std::call_once(once, [&] { std::fprintf(stderr, "curricullm: warning: %s\n", message.c_str()); });
}

// Disk lookup, else build; stores deterministic outcomes.
Built disk_or_build(const Schema& schema, std::string_view source, const CompileOptions& options,
                    const std::string& key, const std::string& material) {
  std::string dir = resolve_cache_dir(options);
  if (!dir.empty()) {
    if (std::optional<CacheEntry> entry = read_cache_entry(dir, key, material)) {
      Built b;
      b.result.cache_hit = true;
      if (!entry->ok) {
        b.result.diagnostics = entry->diagnostics;
        return b;
      }
      LinkedKernel linked = link_kernel_object(entry->object);
      if (linked.fn) {
        b.result.ok = true;
        b.result.kernel = RewardKernel("jit:" + short_hash(source), linked.fn, linked.owner);
        return b;
      }
      // An unusable cached object (e.g. written by another libm): compile afresh.
    }
  }
  Built b = build(schema, source, options, TestSwitches{});
  if (b.deterministic && !dir.empty()) {
    CacheEntry entry{b.result.ok, b.object, b.result.diagnostics};
    std::string error = write_cache_entry(dir, key, material, entry);
    if (!error.empty()) warn_once("JIT cache not written: " + error);
  }
  return b;
}

}  // namespace

std::string resolve_cache_dir(const CompileOptions& options) {
  if (!options.cache_dir.empty()) return options.cache_dir;
  if (const char* env = std::getenv("CURRICULLM_CACHE"); env && *env) return env;
  if (const char* home = std::getenv("HOME"); home && *home)
    return std::string(home) + "/.cache/curricullm";
  return "";
}

CompileResult compile_reward(const Schema& schema, std::string_view source,
                             const CompileOptions& options) {
  auto start = std::chrono::steady_clock::now();
  if (source.size() > kMaxSourceBytes) {
    CompileResult r;
    r.diagnostics = std::string(kSnippetName) + ": error: the snippet has " +
                    std::to_string(source.size()) + " bytes (limit " +
                    std::to_string(kMaxSourceBytes) + "); a reward function is much shorter\n";
    return r;
  }
  if (!options.use_cache || options.simulate_compiler_crash) {
    TestSwitches switches;
    switches.hooks.simulate_crash = options.simulate_compiler_crash;
    CompileResult r = build(schema, source, options, switches).result;
    r.compile_ms = ms_since(start);
    return r;
  }
  std::string material = key_material(schema, source, options);
  std::string key = cache_key(material);
  MemoryCache& cache = memory_cache();
  std::promise<CompileResult> promise;
  {
    std::unique_lock<std::mutex> lock(cache.mutex);
    auto it = cache.entries.find(key);
    if (it != cache.entries.end()) {
      std::shared_future<CompileResult> pending = it->second;
      lock.unlock();
      CompileResult r = pending.get();
      r.cache_hit = true;
      r.compile_ms = ms_since(start);
      return r;
    }
    cache.entries[key] = promise.get_future().share();
  }
  Built b;
  try {
    b = disk_or_build(schema, source, options, key, material);
  } catch (...) {
    promise.set_exception(std::current_exception());
    std::lock_guard<std::mutex> lock(cache.mutex);
    cache.entries.erase(key);
    throw;
  }
  promise.set_value(b.result);
  if (!b.deterministic) {
    std::lock_guard<std::mutex> lock(cache.mutex);
    cache.entries.erase(key);
  }
  b.result.compile_ms = ms_since(start);
  return b.result;
}

void clear_compile_memory_cache() {
  MemoryCache& cache = memory_cache();
  std::lock_guard<std::mutex> lock(cache.mutex);
  cache.entries.clear();
}

int64_t compile_worker_launches() {
  return g_worker_launches.load();
}

namespace jit {

CompileRequest make_compile_request(const Schema& schema, std::string_view source) {
  CompileRequest request;
  std::string snippet(source);
  request.translation_unit =
      kernel_translation_unit(schema, "reward_api.h", snippet, kSnippetName, kKernelSymbol);
  const std::string marker = std::string("#line 1 \"") + kSnippetName + "\"\n";
  size_t at = request.translation_unit.find(marker);
  if (at == std::string::npos)
    throw std::logic_error("kernel_translation_unit: no #line marker before the snippet");
  request.snippet_begin = at + marker.size();
  request.snippet_end = request.snippet_begin + snippet.size();
  if (request.translation_unit.compare(request.snippet_begin, snippet.size(), snippet) != 0)
    throw std::logic_error("kernel_translation_unit: the snippet is not where the marker says");
  return request;
}

CompileResult compile_reward_for_test(const Schema& schema, std::string_view source,
                                      const CompileOptions& options, const TestSwitches& switches) {
  auto start = std::chrono::steady_clock::now();
  CompileResult r = build(schema, source, options, switches).result;
  r.compile_ms = ms_since(start);
  return r;
}

KernelListing inspect_reward(const Schema& schema, std::string_view source, bool use_libmvec) {
  CompileRequest request = make_compile_request(schema, source);
  request.want_listing = true;
  request.use_libmvec = use_libmvec;
  ++g_worker_launches;
  WorkerResult worker = run_compile_worker(request, 60000);
  KernelListing listing;
  listing.ok = worker.output.ok;
  listing.diagnostics = worker.output.diagnostics;
  listing.optimized_ir = std::move(worker.output.optimized_ir);
  listing.assembly = std::move(worker.output.assembly);
  return listing;
}

}  // namespace jit

}  // namespace curricullm
