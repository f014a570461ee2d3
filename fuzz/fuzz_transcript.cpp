// One transcript.jsonl line: a record or a std::runtime_error naming the line; a parsed record
// written back parses to the same line.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "curriculum/transcript.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string line(reinterpret_cast<const char*>(data), size);
  try {
    curricullm::TranscriptRecord r = curricullm::parse_transcript_line(line, "t.jsonl:1");
    const std::string again = curricullm::transcript_line(r);
    if (curricullm::transcript_line(curricullm::parse_transcript_line(again, "again")) != again)
      __builtin_trap();
  } catch (const std::runtime_error&) {
  }
  return 0;
}
