// Forked children that may crash or hang without taking the caller down (internal to jit/).
//
// run_in_child forks; the child runs `body`, which writes its answer into `reply`, and the
// child sends it back over a pipe and _exits (no destructors, atexit handlers or stdio flushes
// run in the child). The parent waits at most `timeout_ms` wall-clock, then kills the child
// with SIGKILL. The child closes every inherited descriptor but its pipe (so children of
// concurrent calls never hold each other's pipes), restores default signal dispositions, and
// gets CPU-time and address-space limits. Only the forking thread exists in the child: `body`
// must not use thread pools or locks other threads may have held (clang and a JIT kernel do
// neither). Progress notes written with `note` survive a crash of the child.
#pragma once

#include <functional>
#include <mutex>
#include <string>

#include "core/kernel_guard.h"  // signal_name

namespace curricullm::jit {

struct ChildOutcome {
  bool completed = false;  // the child sent its whole reply and exited normally
  bool timed_out = false;  // killed after timeout_ms
  int signal = 0;          // the signal that ended the child, 0 if none
  int exit_code = 0;
  std::string reply;      // valid when completed
  std::string last_note;  // the last progress note the child sent
  double wall_ms = 0;
};

struct ChildLimits {
  int timeout_ms = 10000;
  size_t extra_address_space_bytes = size_t(4) << 30;  // on top of the parent's mappings
};

// `note(text)` may be called by body any number of times before it returns.
using ChildBody =
    std::function<void(std::string& reply, const std::function<void(const std::string&)>& note)>;

ChildOutcome run_in_child(const ChildBody& body, const ChildLimits& limits);

// Held across every fork() of run_in_child. Code that takes LLVM-internal locks in the parent
// (the ORC linker) holds it too, so no child is forked while such a lock is taken: a child must
// never inherit a lock that its only thread will then wait for.
std::mutex& fork_mutex();

}  // namespace curricullm::jit
