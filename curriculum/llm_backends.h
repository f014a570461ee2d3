// The `--llm` backends by name: "builtin" (default), "openai", "replay:PATH"; and RunLlm, the
// stack a run directory puts over its backend.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "core/env.h"
#include "curriculum/busy_clock.h"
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

class OwnTranscriptClient;
class RecordingClient;
class TimedClient;

// A run directory's LLM, as one client: backend (nullptr for methods that ask no LLM) <- the
// run's own transcript.jsonl (an interrupted run's answers, by request hash; only requests never
// answered reach the backend) <- recording (appends exactly the backend's new answers, durably)
// <- timing (`clock` counts the calls' wall time). A half-written last transcript line left by
// a kill is dropped first (and logged). `backend` and `clock` must outlive it.
class RunLlm : public LlmClient {
 public:
  RunLlm(LlmClient* backend, const std::string& transcript_path, BusyClock& clock,
         const std::function<void(const std::string&)>& log);
  ~RunLlm() override;
  ChatResponse complete(const ChatRequest& request) override;
  std::string backend() const override;
  std::string label() const override;

 private:
  std::unique_ptr<OwnTranscriptClient> own_;
  std::unique_ptr<RecordingClient> recording_;
  std::unique_ptr<TimedClient> timed_;
};

}  // namespace curricullm
