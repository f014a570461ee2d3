#include "curriculum/transcript.h"

#include <rapidjson/document.h>
#include <rapidjson/stringbuffer.h>
#include <rapidjson/writer.h>

#include <chrono>
#include <cstdio>
#include <sstream>

#include "core/io.h"
#include "curriculum/json_util.h"

namespace curricullm {

namespace {

using Writer = rapidjson::Writer<rapidjson::StringBuffer>;

// The request as its canonical JSON (llm_client.h), the text its hash is taken of.
void write_request(Writer& w, const ChatRequest& r) {
  std::string json = canonical_request_json(r);
  w.RawValue(json.c_str(), json.size(), rapidjson::kObjectType);
}

ChatRequest read_request(const rapidjson::Value& v, const std::string& where) {
  if (!v.IsObject()) throw std::runtime_error(where + ": \"request\" is not an object");
  ChatRequest r;
  r.model = json_get_string(v, "model", where, "");
  r.temperature = json_get_double(v, "temperature", where, 1.0);
  r.n = static_cast<int>(json_get_int(v, "n", where, 1));
  r.max_tokens = static_cast<int>(json_get_int(v, "max_tokens", where, 0));
  auto it = v.FindMember("messages");
  if (it == v.MemberEnd() || !it->value.IsArray())
    throw std::runtime_error(where + ": \"request\" has no \"messages\" array");
  for (const rapidjson::Value& m : it->value.GetArray()) {
    if (!m.IsObject()) throw std::runtime_error(where + ": a message is not an object");
    r.messages.push_back(
        {json_get_string(m, "role", where, ""), json_get_string(m, "content", where, "")});
  }
  return r;
}

}  // namespace

std::string transcript_line(const TranscriptRecord& rec) {
  rapidjson::StringBuffer buffer;
  Writer w(buffer);
  w.StartObject();
  if (rec.seq > 0) {
    w.Key("seq");
    w.Int64(rec.seq);
  }
  if (!rec.backend.empty()) json_key_string(w, "backend", rec.backend);
  json_key_string(w, "step", rec.tag.step);
  w.Key("subtask");
  w.Int(rec.tag.subtask);
  w.Key("sample");
  w.Int(rec.tag.sample);
  w.Key("attempt");
  w.Int(rec.tag.attempt);
  if (!rec.request_hash.empty()) json_key_string(w, "request_hash", rec.request_hash);
  if (rec.has_request) {
    w.Key("request");
    write_request(w, rec.request);
  }
  w.Key("responses");
  w.StartArray();
  for (const std::string& s : rec.responses)
    w.String(s.c_str(), static_cast<rapidjson::SizeType>(s.size()));
  w.EndArray();
  w.Key("usage");
  w.StartObject();
  w.Key("prompt_tokens");
  w.Int64(rec.usage.prompt_tokens);
  w.Key("completion_tokens");
  w.Int64(rec.usage.completion_tokens);
  w.Key("total_tokens");
  w.Int64(rec.usage.total_tokens);
  w.EndObject();
  w.Key("ms");
  w.Double(rec.ms);
  if (!rec.error.empty()) json_key_string(w, "error", rec.error);
  w.EndObject();
  return std::string(buffer.GetString(), buffer.GetSize());
}

TranscriptRecord parse_transcript_line(const std::string& line, const std::string& where) {
  rapidjson::Document d;
  json_parse(d, line, where);
  if (!d.IsObject()) throw std::runtime_error(where + ": not a JSON object");
  TranscriptRecord rec;
  rec.seq = json_get_int(d, "seq", where, 0);
  rec.backend = json_get_string(d, "backend", where, "");
  rec.tag.step = json_get_string(d, "step", where, "");
  if (rec.tag.step.empty()) throw std::runtime_error(where + ": missing \"step\"");
  rec.tag.subtask = static_cast<int>(json_get_int(d, "subtask", where, 0));
  rec.tag.sample = static_cast<int>(json_get_int(d, "sample", where, 0));
  rec.tag.attempt = static_cast<int>(json_get_int(d, "attempt", where, 0));
  rec.request_hash = json_get_string(d, "request_hash", where, "");
  if (auto it = d.FindMember("request"); it != d.MemberEnd()) {
    rec.request = read_request(it->value, where);
    rec.request.tag = rec.tag;
    rec.has_request = true;
  }
  rec.error = json_get_string(d, "error", where, "");
  auto it = d.FindMember("responses");
  if (it != d.MemberEnd()) {
    if (!it->value.IsArray()) throw std::runtime_error(where + ": \"responses\" is not an array");
    for (const rapidjson::Value& s : it->value.GetArray()) {
      if (!s.IsString())
        throw std::runtime_error(where + ": \"responses\" holds a non-string element");
      rec.responses.emplace_back(s.GetString(), s.GetStringLength());
    }
  }
  if (rec.responses.empty() && rec.error.empty())
    throw std::runtime_error(where + ": no \"responses\" and no \"error\"");
  if (auto u = d.FindMember("usage"); u != d.MemberEnd() && u->value.IsObject()) {
    rec.usage.prompt_tokens = json_get_int(u->value, "prompt_tokens", where, 0);
    rec.usage.completion_tokens = json_get_int(u->value, "completion_tokens", where, 0);
    rec.usage.total_tokens = json_get_int(u->value, "total_tokens", where, 0);
  }
  rec.ms = json_get_double(d, "ms", where, 0);
  return rec;
}

std::vector<TranscriptRecord> read_transcript(const std::string& path) {
  std::string text = read_file(path);
  std::vector<TranscriptRecord> out;
  std::istringstream in(text);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    out.push_back(parse_transcript_line(line, path + ":" + std::to_string(number)));
  }
  return out;
}

size_t drop_unterminated_last_line(const std::string& path) {
  std::string text = read_file(path);
  if (text.empty() || text.back() == '\n') return 0;
  const size_t newline = text.rfind('\n');
  const size_t keep = newline == std::string::npos ? 0 : newline + 1;
  write_file_atomic(path, std::string_view(text).substr(0, keep));
  return text.size() - keep;
}

RecordingClient::RecordingClient(LlmClient& inner, std::string path, Log log)
    : inner_(inner), path_(std::move(path)), log_(std::move(log)) {}

ChatResponse RecordingClient::complete(const ChatRequest& request) {
  TranscriptRecord rec;
  rec.backend = inner_.backend();
  rec.tag = request.tag;
  rec.request_hash = request_hash(request);
  rec.has_request = true;
  rec.request = request;
  auto start = std::chrono::steady_clock::now();
  ChatResponse response;
  try {
    response = inner_.complete(request);
  } catch (const LlmError& e) {
    std::string error = e.what();
    rec.error = error.empty() ? "unknown error" : error;
    rec.ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      rec.seq = next_seq_++;
      append_line_durable(path_, transcript_line(rec));
      ++exchanges_;
    }
    if (log_) log_("llm[" + rec.backend + "] " + describe_tag(request.tag) + " failed: " + error);
    throw;
  }
  rec.ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  rec.responses = response.choices;
  rec.usage = response.usage;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (response.replayed && !record_replayed_) {
      ++exchanges_;
      return response;
    }
    rec.seq = next_seq_++;
    append_line_durable(path_, transcript_line(rec));
    total_ += response.usage;
    ++exchanges_;
  }
  if (log_) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "llm[%s] %s: %zu choice(s), %lld+%lld tokens, %.1f s",
                  rec.backend.c_str(), describe_tag(request.tag).c_str(), response.choices.size(),
                  static_cast<long long>(response.usage.prompt_tokens),
                  static_cast<long long>(response.usage.completion_tokens), rec.ms / 1000.0);
    log_(buf);
  }
  return response;
}

Usage RecordingClient::total_usage() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return total_;
}

int64_t RecordingClient::exchanges() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return exchanges_;
}

void RecordingClient::set_record_replayed(bool record) {
  std::lock_guard<std::mutex> lock(mutex_);
  record_replayed_ = record;
}

void RecordingClient::set_next_seq(int64_t seq) {
  std::lock_guard<std::mutex> lock(mutex_);
  next_seq_ = seq;
}

}  // namespace curricullm
