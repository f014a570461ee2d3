// parse_decision on any reply, with the first byte choosing which of 1..8 agents are selectable:
// a parsed decision always names a selectable agent.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "curriculum/parsers.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const int agents = 1 + (data[0] & 7);
  std::vector<bool> selectable(agents);
  for (int k = 0; k < agents; ++k) selectable[k] = ((data[0] >> 3) + k) % 3 != 0;
  const std::string reply(reinterpret_cast<const char*>(data + 1), size - 1);
  auto r = curricullm::parse_decision(reply, selectable);
  if (!r.ok() && r.error.empty()) __builtin_trap();
  if (r.ok() && (r.value->agent < 1 || r.value->agent > agents || !selectable[r.value->agent - 1]))
    __builtin_trap();
  return 0;
}
