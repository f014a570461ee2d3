// The TensorBoard event-file reader on any bytes: events or a std::runtime_error.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string_view>

#include "curriculum/tfevents.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    (void)curricullm::decode_event_file(std::string_view(reinterpret_cast<const char*>(data), size),
                                        "fuzz.tfevents");
  } catch (const std::runtime_error&) {
  }
  return 0;
}
