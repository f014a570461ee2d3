// LLM clients: the one interface every backend implements (builtin designer, OpenAI-compatible
// HTTP, replay of a recorded transcript), the request/response value types, and the canonical
// request hash that keys transcripts.
//
// A request is what an OpenAI-style chat completion takes (model, messages, temperature, n) plus a
// RequestTag that says where in the CurricuLLM loop it was asked (step, subtask, sample, attempt).
// The tag is metadata: it is recorded in the transcript and lets a hand-written transcript be
// matched by position, but it is NOT part of the request hash.
//
// Request hash (documented contract of transcript.jsonl): FNV-1a 64 (core/schema.h fnv1a64) of the
// canonical request JSON, printed as 16 lower-case hex digits. The canonical JSON is compact
// (no whitespace), keys in this order:
//   {"model":M,"messages":[{"role":R,"content":C},...],"temperature":T,"n":N}
// with "max_tokens":X appended only when max_tokens > 0; strings are RapidJSON-escaped UTF-8 and
// T is printed in RapidJSON's shortest round-trip form (0.7 -> 0.7).
//
// Failures of a backend are thrown as LlmError (one exception type with a kind and, for HTTP, the
// status); the loop catches it and fails the run with its message. Parse failures of a reply are
// not errors of the client: parsers return values (parsers.h) and repair.h re-asks.
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace curricullm {

struct ChatMessage {
  std::string role;  // "system", "user" or "assistant"
  std::string content;
};

// Where in the loop a request was asked. subtask and sample are 1-based; 0 means "not
// applicable" (the curriculum request has subtask 0; a request for all K samples at once has
// sample 0). attempt 0 is the first ask, 1.. are re-asks (parse repair or compile repair).
struct RequestTag {
  std::string step;  // "curriculum", "taskcode" or "evaluation"
  int subtask = 0;
  int sample = 0;
  int attempt = 0;
  // The subtask is the curriculum's last, the target task (Subtask::is_target). The builtin
  // designer answers it with its plan's last stage whatever the subtask's number: zeroshot's one
  // subtask is numbered 1 and is the target. Not written to transcript.jsonl (replay matches by
  // step, subtask, sample and attempt).
  bool target = false;
};

struct ChatRequest {
  std::string model;
  std::vector<ChatMessage> messages;
  double temperature = 1.0;
  int n = 1;           // number of independent samples (choices) wanted
  int max_tokens = 0;  // 0: server default
  RequestTag tag;      // not hashed
};

struct Usage {
  int64_t prompt_tokens = 0;
  int64_t completion_tokens = 0;
  int64_t total_tokens = 0;
  Usage& operator+=(const Usage& o) {
    prompt_tokens += o.prompt_tokens;
    completion_tokens += o.completion_tokens;
    total_tokens += o.total_tokens;
    return *this;
  }
};

struct ChatResponse {
  std::vector<std::string> choices;  // exactly request.n texts on success
  Usage usage;                       // summed over every HTTP call made for this request
  int http_calls = 0;                // calls made (retries and top-ups included); 0 offline
  bool replayed = false;             // served from a recorded transcript (ReplayClient)
};

enum class LlmErrorKind {
  kConfiguration,  // missing API key, bad URL, unknown backend
  kRejected,       // the server refused the request (400, 401, 403, 404, other 4xx)
  kQuota,          // insufficient_quota: retrying cannot help
  kUnavailable,    // connection errors / 408 / 409 / 429 / 5xx, retries exhausted
  kBadResponse,    // malformed or empty response, retries exhausted
  kReplayMiss,     // replay: no recorded response for the request
  kUnsupported,    // the backend cannot answer this request (e.g. unknown step)
};

class LlmError : public std::runtime_error {
 public:
  LlmError(LlmErrorKind kind, const std::string& message, int http_status = 0)
      : std::runtime_error(message), kind_(kind), http_status_(http_status) {}
  LlmErrorKind kind() const { return kind_; }
  int http_status() const { return http_status_; }

 private:
  LlmErrorKind kind_;
  int http_status_;
};

class LlmClient {
 public:
  virtual ~LlmClient() = default;
  // Returns exactly request.n choices or throws LlmError.
  virtual ChatResponse complete(const ChatRequest& request) = 0;
  // Short backend name recorded in transcripts: "builtin", "openai", "replay".
  virtual std::string backend() const = 0;
  // Human label for logs and reports, e.g. "builtin designer (no LLM)".
  virtual std::string label() const = 0;
};

// The canonical JSON described above, and its hash (16 hex digits).
std::string canonical_request_json(const ChatRequest& request);
std::string request_hash(const ChatRequest& request);
// "taskcode subtask 2 sample 1 attempt 0: \"Write the reward ...\"" (prefix of the last message,
// at most `prefix_chars` characters, newlines shown as spaces): how errors name a request.
std::string describe_request(const ChatRequest& request, size_t prefix_chars = 80);
std::string describe_tag(const RequestTag& tag);

}  // namespace curricullm
