// The `--llm` backends by name: "builtin" (default), "openai", "replay:PATH".
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "core/env.h"
#include "curriculum/llm_client.h"

namespace curricullm {

struct LlmBackendOptions {
  std::string model = "gpt-4-turbo";  // openai
  uint64_t seed = 0;                  // builtin designer seed, openai jitter seed
  int max_tasks = 5;                  // builtin designer
  bool replay_match_tags_always = false;
  int timeout_s = 300;  // openai: per HTTP call
  int tries = 6;        // openai: HTTP calls per request, the first included
  std::function<void(const std::string&)> log;  // openai retries / top-ups
};

// Throws std::invalid_argument for an unknown name ("unknown --llm 'x' (expected builtin,
// openai or replay:PATH)") or an empty replay path, LlmError(kConfiguration) for a missing
// OPENAI_API_KEY, std::runtime_error for an unreadable transcript. `spec` must outlive the client.
std::unique_ptr<LlmClient> make_llm_client(const std::string& name, const EnvSpec& spec,
                                           const LlmBackendOptions& options);

}  // namespace curricullm
