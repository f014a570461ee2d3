#include "curriculum/replay_client.h"

#include <algorithm>
#include <cstdio>

namespace curricullm {

namespace {

// text[from, from + count) on one line, never cut inside a UTF-8 sequence, "..." where cut.
std::string excerpt(const std::string& text, size_t from, size_t count) {
  auto continuation = [&](size_t i) {
    return i < text.size() && (static_cast<unsigned char>(text[i]) & 0xC0) == 0x80;
  };
  size_t begin = std::min(from, text.size());
  while (begin > 0 && continuation(begin)) --begin;
  size_t end = std::min(text.size(), begin + count);
  while (end > begin && continuation(end)) --end;
  std::string out = begin > 0 ? "..." : "";
  for (size_t i = begin; i < end; ++i)
    out += (text[i] == '\n' || text[i] == '\r' || text[i] == '\t') ? ' ' : text[i];
  if (end < text.size()) out += "...";
  return out;
}

std::string number_text(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", v);
  return buffer;
}

std::string first_difference(const ChatRequest& recorded, const ChatRequest& now) {
  if (recorded.model != now.model)
    return "the model: recorded '" + recorded.model + "', this run '" + now.model + "'";
  if (recorded.temperature != now.temperature)
    return "the temperature: recorded " + number_text(recorded.temperature) + ", this run " +
           number_text(now.temperature);
  if (recorded.n != now.n)
    return "the number of samples: recorded " + std::to_string(recorded.n) + ", this run " +
           std::to_string(now.n);
  if (recorded.messages.size() != now.messages.size())
    return "the number of messages: recorded " + std::to_string(recorded.messages.size()) +
           ", this run " + std::to_string(now.messages.size());
  for (size_t m = 0; m < now.messages.size(); ++m) {
    const std::string& a = recorded.messages[m].content;
    const std::string& b = now.messages[m].content;
    if (recorded.messages[m].role == now.messages[m].role && a == b) continue;
    size_t at = 0;
    while (at < a.size() && at < b.size() && a[at] == b[at]) ++at;
    const size_t before = 30, width = 70;
    size_t from = at > before ? at - before : 0;
    return "message " + std::to_string(m + 1) + " (" + now.messages[m].role + ") at character " +
           std::to_string(at + 1) + ": recorded \"" + excerpt(a, from, width) + "\", this run \"" +
           excerpt(b, from, width) + "\"";
  }
  return "max_tokens";
}

}  // namespace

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
    if (std::string why = mismatch(request); !why.empty())
      throw LlmError(LlmErrorKind::kReplayMiss, why);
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

std::string ReplayClient::mismatch(const ChatRequest& request) const {
  const std::string hash = request_hash(request);
  if (by_hash_.count(hash)) return "";
  TagKey key{request.tag.step, request.tag.subtask, request.tag.sample, request.tag.attempt};
  if (by_tag_.count(key) || options_.match_tags_always) return "";
  const TranscriptRecord* same_step = recorded_for_tag(request.tag);
  if (!same_step) return "";
  return "replay: " + source_ + " was recorded for another env or configuration: its " +
         describe_tag(request.tag) + " request differs from this run's in " +
         first_difference(same_step->request, request) +
         " (a replay needs the env, flags and prompts it was recorded with)";
}

const TranscriptRecord* ReplayClient::recorded_for_tag(const RequestTag& tag) const {
  TagKey key{tag.step, tag.subtask, tag.sample, tag.attempt};
  auto it = hashed_by_tag_.find(key);
  if (it == hashed_by_tag_.end()) return nullptr;
  for (size_t i : it->second.records)
    if (records_[i].has_request) return &records_[i];
  return nullptr;
}

int64_t ReplayClient::served() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return served_;
}

}  // namespace curricullm
