// RLtools' pendulum protocol as a function: SAC on `pendulum` (1 env, 1 thread) until 10
// deterministic evaluation episodes average a return of at least -200. The learner benchmark
// (`bench learner --algo sac`) reports it against RLtools' numbers, and the SAC learning test
// asserts that it is solved; it lives here so that tests need no benchmark code.
#pragma once

#include <cstdint>
#include <vector>

#include "learners/sac.h"

namespace curricullm {

// One evaluation of the protocol.
struct PendulumEval {
  int64_t steps = 0;
  double seconds = 0, mean_return = 0;
};
struct PendulumSolve {
  bool solved = false;
  int64_t steps = -1;
  double seconds = -1;
  double cpu_seconds = -1;  // process CPU time over the same span
  std::vector<PendulumEval> evals;
};
// Trains SAC (1 env, 1 thread) on pendulum, evaluating every `eval_every` env steps on 10
// deterministic episodes; stops at the first mean return >= threshold or after max_steps.
PendulumSolve solve_pendulum(const SacConfig& config, uint64_t seed, int64_t max_steps,
                             int eval_every = 1000, double threshold = -200.0);

}  // namespace curricullm
