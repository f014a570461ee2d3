#include "jit/probe.h"

#include <signal.h>
#include <time.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "core/columns.h"
#include "core/rng.h"
#include "jit/compiler.h"
#include "jit/subprocess.h"

namespace curricullm::jit {

namespace {

constexpr int kSpecialRows = 3;  // all 0, all 1, all -1
constexpr int kRandomRows = 77;
constexpr int kRows = kSpecialRows + kRandomRows;
constexpr int kGuard = 16;  // guard floats on each side of the reward buffer
constexpr float kGuardValue = 12345.678f;

ColumnStore probe_inputs(const Schema& schema) {
  ColumnStore cols(schema.num_columns(), kRows);
  Rng rng(0x5eed, 0);
  for (int c = 0; c < schema.num_columns(); ++c) {
    cols.at(c, 0) = 0.0f;
    cols.at(c, 1) = 1.0f;
    cols.at(c, 2) = -1.0f;
  }
  for (int r = kSpecialRows; r < kRows; ++r)
    for (int c = 0; c < schema.num_columns(); ++c) cols.at(c, r) = rng.uniform(-2.0f, 2.0f);
  return cols;
}

double thread_cpu_us() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e6 + t.tv_nsec * 1e-3;
}

std::string format_value(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// "all variables = 0" or "command = {0.1, ...}, is_alive = 1.2".
std::string describe_row(const Schema& schema, const ColumnStore& cols, int row) {
  if (row == 0) return "all variables = 0";
  if (row == 1) return "all variables = 1";
  if (row == 2) return "all variables = -1";
  std::string out;
  for (int v = 0; v < schema.num_variables(); ++v) {
    const Variable& var = schema.variables()[v];
    int first = schema.first_column(v);
    out += (v ? ", " : "") + var.name + " = ";
    if (var.width == 1) {
      out += format_value(cols.at(first, row));
      continue;
    }
    out += "{";
    for (int k = 0; k < var.width; ++k)
      out += (k ? ", " : "") + format_value(cols.at(first + k, row));
    out += "}";
  }
  return out;
}

// Runs in the child. Reply: "ok", "nan R", "inf R", "-inf R", "guard", "slow US".
void probe_in_child(RewardKernelFn kernel, const ColumnStore& cols, std::string& reply,
                    const std::function<void(const std::string&)>& note) {
  std::vector<float> buffer(kRows + 2 * kGuard, kGuardValue);
  float* reward = buffer.data() + kGuard;  // reward[i] for row i
  for (int r = 0; r < kSpecialRows; ++r) {
    note(std::to_string(r));
    kernel(cols.column_pointers(), r, r + 1, reward);
  }
  note("random");
  double best_us = 1e300;
  for (int attempt = 0; attempt < 3; ++attempt) {
    double t0 = thread_cpu_us();
    kernel(cols.column_pointers(), kSpecialRows, kRows, reward);
    best_us = std::min(best_us, thread_cpu_us() - t0);
    if (best_us <= kProbeMaxMicrosecondsPerEnv * kRandomRows) break;
  }
  for (int i = 0; i < kGuard; ++i)
    if (buffer[i] != kGuardValue || buffer[kGuard + kRows + i] != kGuardValue) {
      reply = "guard";
      return;
    }
  for (int r = 0; r < kRows; ++r) {
    float x = reward[r];
    if (std::isnan(x))
      reply = "nan " + std::to_string(r);
    else if (std::isinf(x))
      reply = (x > 0 ? "inf " : "-inf ") + std::to_string(r);
    if (!reply.empty()) return;
  }
  double per_env = best_us / kRandomRows;
  if (per_env > kProbeMaxMicrosecondsPerEnv) {
    reply = "slow " + std::to_string(per_env);
    return;
  }
  reply = "ok";
}

std::string probe_message(const ChildOutcome& child, const Schema& schema, const ColumnStore& cols,
                          int timeout_ms) {
  const std::string where = std::string(kSnippetName) + ": error: ";
  auto example = [&](const std::string& note) {
    if (note == "random")
      return "one of " + std::to_string(kRandomRows) + " random inputs in [-2, 2]";
    return describe_row(schema, cols, std::atoi(note.c_str()));
  };
  if (child.timed_out || child.signal == SIGXCPU)
    return where + "reward_curriculum did not finish within " + std::to_string(timeout_ms) +
           " ms on " + std::to_string(kRows) + " probe inputs; it does too much work per env\n";
  if (child.signal == SIGFPE)
    return where + "integer division by zero (SIGFPE) in reward_curriculum (e.g. " +
           example(child.last_note) + ")\n";
  if (child.signal != 0)
    return where + "reward_curriculum crashed (" + signal_name(child.signal) + ") (e.g. " +
           example(child.last_note) + ")\n";
  if (!child.completed)
    return where + "the probe of reward_curriculum failed (exit code " +
           std::to_string(child.exit_code) + ")\n";
  const std::string& r = child.reply;
  if (r == "ok") return "";
  if (r == "guard") return where + "the kernel wrote outside its reward range\n";
  size_t space = r.find(' ');
  std::string kind = r.substr(0, space), arg = r.substr(space + 1);
  if (kind == "slow")
    return where + "reward_curriculum is too slow: " + format_value(std::stof(arg)) +
           " us of CPU per env on the probe inputs (limit " +
           format_value(static_cast<float>(kProbeMaxMicrosecondsPerEnv)) +
           " us); do less work per env\n";
  std::string what = kind == "nan" ? "NaN" : kind == "inf" ? "+Inf" : "-Inf";
  return where + "reward is " + what + " for some inputs (e.g. " +
         describe_row(schema, cols, std::stoi(arg)) + ")\n";
}

}  // namespace

ProbeResult probe_kernel(RewardKernelFn kernel, const Schema& schema, int timeout_ms) {
  ColumnStore cols = probe_inputs(schema);
  ChildLimits limits;
  limits.timeout_ms = timeout_ms;
  limits.extra_address_space_bytes = size_t(1) << 30;
  ChildOutcome child = run_in_child(
      [&](std::string& reply, const std::function<void(const std::string&)>& note) {
        probe_in_child(kernel, cols, reply, note);
      },
      limits);
  ProbeResult result;
  result.diagnostics = probe_message(child, schema, cols, timeout_ms);
  result.deterministic = !child.timed_out;
  return result;
}

}  // namespace curricullm::jit
