// The checkpoint reader on any bytes: verified fields or a CheckpointError; every field it
// accepts can be read back within the file.
#include <cstddef>
#include <cstdint>
#include <string>

#include "learners/checkpoint.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    curricullm::CheckpointReader r("fuzz.ckpt",
                                   std::string(reinterpret_cast<const char*>(data), size));
    for (const char* name : {"policy.algo", "policy.env", "policy.params", "ppo.adam.m"})
      if (r.has(name) && r.bytes(name).size() > size) __builtin_trap();
  } catch (const curricullm::CheckpointError&) {
  }
  return 0;
}
