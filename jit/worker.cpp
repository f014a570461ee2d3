#include "jit/worker.h"

#include <signal.h>
#include <unistd.h>

#include <llvm/Support/ErrorHandling.h>

#include <cstdint>
#include <cstring>

#include "jit/framing.h"
#include "jit/subprocess.h"

namespace curricullm::jit {

namespace {

std::string serialize(const CompilerOutput& o) {
  std::string out(1, o.ok ? '1' : '0');
  put_string(out, o.diagnostics);
  put_string(out, o.object);
  put_string(out, o.optimized_ir);
  put_string(out, o.assembly);
  return out;
}

bool deserialize(const std::string& in, CompilerOutput& o) {
  if (in.empty()) return false;
  o.ok = in[0] == '1';
  size_t pos = 1;
  return get_string(in, pos, o.diagnostics) && get_string(in, pos, o.object) &&
         get_string(in, pos, o.optimized_ir) && get_string(in, pos, o.assembly);
}

const std::function<void(const std::string&)>* g_note = nullptr;  // child only

void fatal_in_worker(void*, const char* reason, bool) {
  if (g_note) (*g_note)(std::string("LLVM fatal error: ") + reason);
  _exit(70);
}

}  // namespace

WorkerResult run_compile_worker(const CompileRequest& request, int timeout_ms,
                                const WorkerHooks& hooks) {
  initialize_llvm();  // in the parent, once: children inherit the initialised targets
  ChildLimits limits;
  limits.timeout_ms = timeout_ms;
  ChildOutcome child = run_in_child(
      [&](std::string& reply, const std::function<void(const std::string&)>& note) {
        g_note = &note;
        llvm::install_fatal_error_handler(fatal_in_worker, nullptr);
        note("compiling");
        if (hooks.simulate_crash) raise(SIGSEGV);
        if (hooks.simulate_hang)
          while (true) pause();
        reply = serialize(compile_translation_unit(request));
      },
      limits);

  WorkerResult result;
  const std::string where = std::string(kSnippetName) + ": error: ";
  if (child.completed && deserialize(child.reply, result.output)) return result;
  result.deterministic = false;
  result.output = CompilerOutput{};
  if (child.timed_out || child.signal == SIGXCPU) {
    result.output.diagnostics = where + "the compiler did not finish within " +
                                std::to_string(timeout_ms) +
                                " ms; the snippet is too large or too complex\n";
  } else if (child.signal != 0) {
    result.output.diagnostics = where + "internal compiler error: the compiler crashed (" +
                                signal_name(child.signal) +
                                ") on this snippet; write the reward more simply\n";
  } else {
    std::string detail = child.last_note == "compiling" ? "" : " (" + child.last_note + ")";
    result.output.diagnostics = where +
                                "internal compiler error: the compiler stopped with exit "
                                "code " +
                                std::to_string(child.exit_code) + detail + "\n";
  }
  return result;
}

}  // namespace curricullm::jit
