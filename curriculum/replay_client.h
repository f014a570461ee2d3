// Replay: answers requests from a recorded transcript (transcript.h), offline and exactly.
//
// Lookup, in this order:
//  1. by request hash: records that carry a request_hash answer the request with that hash;
//  2. by tag: records WITHOUT a request_hash (hand-written transcripts) answer the request whose
//     (step, subtask, sample, attempt) equals theirs; with ReplayOptions::match_tags_always,
//     hashed records are also matched by tag when no hash matches (for replaying a recorded run
//     after the prompt templates changed).
// Several records for the same key are served in recorded order, the last one repeating. Failed
// exchanges (records with "error") are skipped. A record must hold at least request.n responses
// (the first n are served).
//
// A miss is LlmError(kReplayMiss) naming the request: its tag, hash and the prefix of its last
// message; when the transcript holds a recorded request of the same tag (a transcript of another
// env or configuration), the message says so and shows where the two requests first differ. With a
// `fallback` client, a miss is answered by the fallback instead (resume with a live backend:
// completed exchanges come from the run's own transcript, the rest are asked).
#pragma once

#include <map>
#include <mutex>
#include <string>
#include <tuple>
#include <vector>

#include "curriculum/transcript.h"

namespace curricullm {

struct ReplayOptions {
  bool match_tags_always = false;
};

class ReplayClient : public LlmClient {
 public:
  ReplayClient(std::vector<TranscriptRecord> records, std::string source,
               ReplayOptions options = {}, LlmClient* fallback = nullptr);
  // Reads `path` (errors name the file and line).
  static ReplayClient from_file(const std::string& path, ReplayOptions options = {},
                                LlmClient* fallback = nullptr);

  ChatResponse complete(const ChatRequest& request) override;
  std::string backend() const override { return fallback_ ? fallback_->backend() : "replay"; }
  std::string label() const override;

  int64_t served() const;  // requests answered from the transcript
  // "" when `request` would be answered or its tag was never recorded with a request; else why
  // the transcript cannot answer it ("replay: P was recorded for another env or configuration:
  // ..."). Checked at the start of a run, before its directory is created.
  std::string mismatch(const ChatRequest& request) const;
  size_t num_records() const { return records_.size(); }

 private:
  using TagKey = std::tuple<std::string, int, int, int>;
  struct Queue {
    std::vector<size_t> records;
    size_t next = 0;
  };
  const TranscriptRecord* take(Queue& q);
  // A hashed record of `tag` that carries its request (to say how this run's request differs).
  const TranscriptRecord* recorded_for_tag(const RequestTag& tag) const;

  std::vector<TranscriptRecord> records_;
  std::string source_;
  ReplayOptions options_;
  LlmClient* fallback_;
  std::map<std::string, Queue> by_hash_;
  std::map<TagKey, Queue> by_tag_;         // records without a hash
  std::map<TagKey, Queue> hashed_by_tag_;  // records with a hash (match_tags_always)
  mutable std::mutex mutex_;
  int64_t served_ = 0;
};

}  // namespace curricullm
