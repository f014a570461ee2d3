// parse_curriculum on any reply: a ParseResult (ok or a message), never a crash.
#include <cstddef>
#include <cstdint>
#include <string>

#include "curriculum/parsers.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string reply(reinterpret_cast<const char*>(data), size);
  auto r = curricullm::parse_curriculum(reply, {5});
  if (!r.ok() && r.error.empty()) __builtin_trap();
  if (r.ok() && (r.value->empty() || r.value->size() > 5 || !r.value->back().is_target))
    __builtin_trap();
  return 0;
}
