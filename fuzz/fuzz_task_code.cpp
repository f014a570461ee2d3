// parse_task_code on any reply: goals stay inside the goal space's outer bounds when parsed.
#include <cstddef>
#include <cstdint>
#include <string>

#include "curriculum/parsers.h"
#include "fuzz/fuzz_spec.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const curricullm::EnvSpec& spec = curricullm::fuzz::fuzz_spec();
  const std::string reply(reinterpret_cast<const char*>(data), size);
  auto r = curricullm::parse_task_code(reply, spec);
  if (!r.ok()) {
    if (r.error.empty()) __builtin_trap();
    return 0;
  }
  for (size_t d = 0; d < spec.goal_space.size(); ++d) {
    const auto& g = spec.goal_space[d];
    if (!(r.value->goals.lo[d] >= g.outer_lo && r.value->goals.hi[d] <= g.outer_hi &&
          r.value->goals.lo[d] <= r.value->goals.hi[d]))
      __builtin_trap();
  }
  return 0;
}
