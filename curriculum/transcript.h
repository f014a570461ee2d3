// Transcripts: every LLM exchange of a run, one JSON object per line of transcript.jsonl, and the
// RecordingClient that writes them around any backend.
//
// Line format (keys in this order; absent keys are allowed on reading as marked):
//   {"seq": 3,                       number of the exchange in the run (optional)
//    "backend": "openai",            which backend answered (optional)
//    "step": "taskcode", "subtask": 2, "sample": 0, "attempt": 0,     the RequestTag
//    "request_hash": "0123abcd...",  see llm_client.h (optional: see matching below)
//    "request": {...},               the canonical request (optional)
//    "responses": ["...", ...],      the choices, in order
//    "usage": {"prompt_tokens": .., "completion_tokens": .., "total_tokens": ..},  (optional)
//    "ms": 812.5,                    wall time of the exchange (optional)
//    "error": "..."}                 set when the backend failed; such lines have no responses
//
// Matching (replay_client.h): a line with a request_hash answers exactly that request; a line
// without one (hand-written transcripts such as data/transcripts/ant.jsonl) answers the request
// whose tag (step, subtask, sample, attempt) equals its own.
#pragma once

#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "curriculum/llm_client.h"

namespace curricullm {

struct TranscriptRecord {
  int64_t seq = 0;
  std::string backend;
  RequestTag tag;
  std::string request_hash;  // empty: match by tag
  bool has_request = false;  // `request` holds the recorded request
  ChatRequest request;
  std::vector<std::string> responses;
  Usage usage;
  double ms = 0;
  std::string error;  // non-empty: the exchange failed
};

std::string transcript_line(const TranscriptRecord& record);
// Throws std::runtime_error("<where>: ...") naming the line when it is not a valid record.
TranscriptRecord parse_transcript_line(const std::string& line, const std::string& where);
// All records of a file; blank lines are skipped. Errors name "PATH:LINE".
std::vector<TranscriptRecord> read_transcript(const std::string& path);
// An append interrupted by a kill leaves a last line without its '\n': drops it (the exchange
// is asked again) and returns how many bytes were dropped (0 when the file ends cleanly).
size_t drop_unterminated_last_line(const std::string& path);

// Wraps a backend: every exchange (successful or failed) is appended durably to `path` before
// complete() returns, and token usage is summed. Thread-safe (the K task-code repairs of a subtask
// ask from several threads); lines never interleave.
class RecordingClient : public LlmClient {
 public:
  using Log = std::function<void(const std::string&)>;
  // `log` (optional) receives one line per exchange: backend, tag, choices, tokens, time.
  RecordingClient(LlmClient& inner, std::string path, Log log = {});
  ChatResponse complete(const ChatRequest& request) override;
  std::string backend() const override { return inner_.backend(); }
  std::string label() const override { return inner_.label(); }

  Usage total_usage() const;
  int64_t exchanges() const;
  // Continue numbering after an existing transcript (resume).
  void set_next_seq(int64_t seq);
  // Resume: the run's own transcript is replayed (ReplayClient with the live backend as
  // fallback) and only new exchanges must be appended; with false, responses flagged
  // `replayed` are passed through without a new line (they are counted in exchanges()).
  void set_record_replayed(bool record);

 private:
  LlmClient& inner_;
  std::string path_;
  Log log_;
  mutable std::mutex mutex_;
  Usage total_;
  int64_t next_seq_ = 1;
  int64_t exchanges_ = 0;
  bool record_replayed_ = true;
};

}  // namespace curricullm
