#include "core/kernel_guard.h"

#include <csetjmp>
#include <csignal>
#include <mutex>

namespace curricullm {

namespace {

constexpr int kGuardedSignals[] = {SIGFPE, SIGSEGV, SIGBUS, SIGILL};

struct GuardFrame {
  sigjmp_buf jump;
  volatile sig_atomic_t signal = 0;
};

thread_local GuardFrame* t_frame = nullptr;
struct sigaction g_previous[NSIG];

void on_fault(int signal, siginfo_t* info, void* context) {
  GuardFrame* frame = t_frame;
  if (frame != nullptr) {
    t_frame = nullptr;
    frame->signal = signal;
    siglongjmp(frame->jump, 1);
  }
  // Not ours: hand the signal to whoever had it before.
  const struct sigaction& previous = g_previous[signal];
  if (previous.sa_flags & SA_SIGINFO) {
    if (previous.sa_sigaction != nullptr) {
      previous.sa_sigaction(signal, info, context);
      return;
    }
  } else if (previous.sa_handler != SIG_DFL && previous.sa_handler != SIG_IGN) {
    previous.sa_handler(signal);
    return;
  }
  // Default action: restore it; a real fault re-executes the instruction and gets it, a signal
  // sent by kill/raise (si_code <= 0) is raised again.
  sigaction(signal, &previous, nullptr);
  if (info == nullptr || info->si_code <= 0) raise(signal);
}

void install_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    struct sigaction action = {};
    action.sa_sigaction = on_fault;
    action.sa_flags = SA_SIGINFO | SA_NODEFER;
    sigemptyset(&action.sa_mask);
    for (int s : kGuardedSignals) sigaction(s, &action, &g_previous[s]);
  });
}

}  // namespace

int call_guarded(GuardedKernelFn fn, const float* const* columns, int64_t begin, int64_t end,
                 float* reward) {
  install_handlers();
  GuardFrame frame;
  // savemask 0: no system call per kernel call; SA_NODEFER leaves the mask as it was.
  if (sigsetjmp(frame.jump, 0) != 0) return frame.signal;
  t_frame = &frame;
  fn(columns, begin, end, reward);
  t_frame = nullptr;
  return 0;
}

std::string signal_name(int signal) {
  switch (signal) {
    case SIGSEGV:
      return "SIGSEGV";
    case SIGFPE:
      return "SIGFPE";
    case SIGBUS:
      return "SIGBUS";
    case SIGILL:
      return "SIGILL";
    case SIGABRT:
      return "SIGABRT";
    case SIGTRAP:
      return "SIGTRAP";
    case SIGKILL:
      return "SIGKILL";
    case SIGXCPU:
      return "SIGXCPU";
    case SIGTERM:
      return "SIGTERM";
    case SIGINT:
      return "SIGINT";
    case SIGHUP:
      return "SIGHUP";
    default:
      return "signal " + std::to_string(signal);
  }
}

std::string describe_fault_signal(int signal) {
  const char* what = signal == SIGFPE    ? " (arithmetic fault, e.g. integer division by zero)"
                     : signal == SIGSEGV ? " (invalid memory access)"
                     : signal == SIGBUS  ? " (misaligned or unmapped memory access)"
                     : signal == SIGILL  ? " (illegal instruction)"
                                         : "";
  return signal_name(signal) + what;
}

}  // namespace curricullm
