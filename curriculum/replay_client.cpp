#include "curriculum/replay_client.h"

namespace curricullm {

ReplayClient::ReplayClient(std::vector<TranscriptRecord> records, std::string source,
                           ReplayOptions options, LlmClient* fallback)
    : records_(std::move(records)),
      source_(std::move(source)),
      options_(options),
      fallback_(fallback) {
  for (size_t i = 0; i < records_.size(); ++i) {
    const TranscriptRecord& r = records_[i];
    if (!r.error.empty() || r.responses.empty()) continue;
    TagKey key{r.tag.step, r.tag.subtask, r.tag.sample, r.tag.attempt};
    if (r.request_hash.empty()) {
      by_tag_[key].records.push_back(i);
    } else {
      by_hash_[r.request_hash].records.push_back(i);
      hashed_by_tag_[key].records.push_back(i);
    }
  }
}

ReplayClient ReplayClient::from_file(const std::string& path, ReplayOptions options,
                                     LlmClient* fallback) {
  return ReplayClient(read_transcript(path), path, options, fallback);
}

std::string ReplayClient::label() const {
  std::string l = "replay of " + source_;
  if (fallback_) l += " (misses: " + fallback_->label() + ")";
  return l;
}

const TranscriptRecord* ReplayClient::take(Queue& q) {
  if (q.records.empty()) return nullptr;
  size_t i = q.records[std::min(q.next, q.records.size() - 1)];
  if (q.next < q.records.size()) ++q.next;
  return &records_[i];
}

ChatResponse ReplayClient::complete(const ChatRequest& request) {
  std::string hash = request_hash(request);
  const TranscriptRecord* hit = nullptr;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    TagKey key{request.tag.step, request.tag.subtask, request.tag.sample, request.tag.attempt};
    if (auto it = by_hash_.find(hash); it != by_hash_.end()) hit = take(it->second);
    if (!hit)
      if (auto it = by_tag_.find(key); it != by_tag_.end()) hit = take(it->second);
    if (!hit && options_.match_tags_always)
      if (auto it = hashed_by_tag_.find(key); it != hashed_by_tag_.end()) hit = take(it->second);
    if (hit) ++served_;
  }
  if (!hit) {
    if (fallback_) return fallback_->complete(request);
    throw LlmError(LlmErrorKind::kReplayMiss, "replay: " + source_ + " has no response for " +
                                                  describe_request(request) + " (request hash " +
                                                  hash + ")");
  }
  const int n = std::max(1, request.n);
  if (static_cast<int>(hit->responses.size()) < n)
    throw LlmError(LlmErrorKind::kReplayMiss,
                   "replay: " + source_ + " answers " + describe_tag(request.tag) + " with " +
                       std::to_string(hit->responses.size()) +
                       " response(s) but the request asks for " + std::to_string(n));
  ChatResponse r;
  r.choices.assign(hit->responses.begin(), hit->responses.begin() + n);
  r.replayed = true;
  // usage stays 0: replaying spends no tokens (the recorded usage is in the source transcript)
  return r;
}

int64_t ReplayClient::served() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return served_;
}

}  // namespace curricullm
