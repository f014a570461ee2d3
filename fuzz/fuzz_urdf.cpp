// The URDF loader on any XML: a robot description or a std::runtime_error naming the source.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string_view>

#include "robots/urdf.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    (void)curricullm::parse_urdf(std::string_view(reinterpret_cast<const char*>(data), size),
                                 "fuzz.urdf");
  } catch (const std::runtime_error&) {
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
