// The strict goal-range parser (`train --goal`) and the LLM goal block's parser on the same text:
// a clean error (std::invalid_argument) or ranges inside the outer bounds.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "core/goal_ranges.h"
#include "curriculum/parsers.h"
#include "fuzz/fuzz_spec.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const curricullm::EnvSpec& spec = curricullm::fuzz::fuzz_spec();
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    curricullm::GoalRanges r = curricullm::parse_goal_ranges(text, spec, "goal.txt");
    for (size_t d = 0; d < spec.goal_space.size(); ++d)
      if (!(r.lo[d] >= spec.goal_space[d].outer_lo && r.hi[d] <= spec.goal_space[d].outer_hi &&
            r.lo[d] <= r.hi[d]))
        __builtin_trap();
  } catch (const std::invalid_argument&) {
  }
  (void)curricullm::parse_goal_lines(text, spec);
  return 0;
}
