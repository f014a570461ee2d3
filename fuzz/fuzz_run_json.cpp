// A run directory's config.json and progress.json readers: a value or a clean error.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "curriculum/run_dir.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string json(reinterpret_cast<const char*>(data), size);
  try {
    (void)curricullm::parse_run_config(json, "config.json");
  } catch (const std::runtime_error&) {
  } catch (const std::invalid_argument&) {
  }
  try {
    (void)curricullm::parse_run_progress(json, "progress.json");
  } catch (const std::runtime_error&) {
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
