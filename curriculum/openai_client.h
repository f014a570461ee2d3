// OpenAI-compatible chat completions over libcurl + RapidJSON (OpenAI, and the
// /v1/chat/completions endpoints of Ollama, vLLM and llama.cpp's server).
//
// POST {base_url}/chat/completions with {"model", "messages", "temperature", "n"[, "max_tokens"]}
// and "Authorization: Bearer KEY" when a key is set. Behaviour:
// - n samples; when the server returns fewer choices than asked (llama.cpp and Ollama ignore n),
//   the missing ones are asked for in further calls ("top-up"), at most n calls in all.
// - Connect and total timeouts per call; a status line every waiting_status_every_ms while a
//   call waits, and one before each retry.
// - Retries on connection errors (refused, reset, timed out, nothing received), HTTP 408, 409,
//   429 and 5xx, and on a 2xx body that is not valid chat-completion JSON: exponential backoff
//   base_delay * 2^(try-1), capped at max_delay, times a jitter factor in [1 - jitter, 1 + jitter]
//   (seeded); a Retry-After header (seconds or an HTTP date) replaces the backoff, capped at
//   max_retry_after.
// - No retry (immediate LlmError naming the status and the server's message) on 400, 401, 403,
//   404 and any other 4xx, and on a 429 whose error code/type is "insufficient_quota".
// - Token usage of every call is summed into the response (RecordingClient logs and totals it).
// The sleep function is injectable so tests run the retry logic without waiting.
#pragma once

#include <cstdint>
#include <functional>
#include <mutex>
#include <string>

#include "core/rng.h"
#include "curriculum/llm_client.h"

namespace curricullm {

// The waiting-status throttle (exposed for tests): whether a call that has waited `waited_ms`
// reports now (its next report was due at `next_ms`, first `every_ms`); if so, `next_ms` moves
// to the next whole interval after `waited_ms`, so a late progress call reports once, not once
// per interval it missed.
bool waiting_report_due(long waited_ms, long every_ms, long& next_ms);

struct RetryPolicy {
  int max_attempts = 6;  // HTTP calls per request (first try included; --llm-tries)
  int base_delay_ms = 1000;
  int max_delay_ms = 60000;
  double jitter = 0.25;
  int max_retry_after_ms = 120000;
};

struct OpenAiOptions {
  std::string base_url = "https://api.openai.com/v1";
  std::string api_key;                // empty: no Authorization header (local servers)
  std::string model = "gpt-4-turbo";  // used when a request has no model
  long connect_timeout_ms = 10000;
  long total_timeout_ms = 300000;  // per HTTP call (--llm-timeout)
  // While a call waits, a status line is logged this often (0: never), so a server that accepts
  // and does not answer is visible at once, not after the timeout.
  long waiting_status_every_ms = 15000;
  // A longer reply body is refused (no retry: a server that sends one would send it again);
  // a chat completion of a few task codes is tens of kilobytes.
  size_t max_reply_bytes = 1 << 20;
  RetryPolicy retry;
  uint64_t jitter_seed = 0;
  std::function<void(int ms)> sleep;            // default: std::this_thread::sleep_for
  std::function<void(const std::string&)> log;  // retries and top-ups are reported here
};

// OPENAI_API_KEY and OPENAI_BASE_URL (default https://api.openai.com/v1) from the environment,
// with `model`. Throws LlmError(kConfiguration) when the key is missing and the base URL is
// api.openai.com (local servers need no key).
OpenAiOptions openai_options_from_environment(const std::string& model);

class OpenAiClient : public LlmClient {
 public:
  explicit OpenAiClient(OpenAiOptions options);
  ChatResponse complete(const ChatRequest& request) override;
  std::string backend() const override { return "openai"; }
  std::string label() const override;

  const OpenAiOptions& options() const { return options_; }

 private:
  std::string endpoint() const;
  // One HTTP call with retries; returns the parsed choices and usage of one completion.
  void call_with_retries(const ChatRequest& request, int n, std::vector<std::string>& choices,
                         Usage& usage, int& calls);
  int backoff_ms(int attempt);

  OpenAiOptions options_;
  std::mutex rng_mutex_;
  Rng jitter_rng_;
};

}  // namespace curricullm
