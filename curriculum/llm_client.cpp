#include "curriculum/llm_client.h"

#include <rapidjson/stringbuffer.h>
#include <rapidjson/writer.h>

#include <cstdio>

#include "core/schema.h"

namespace curricullm {

std::string canonical_request_json(const ChatRequest& request) {
  rapidjson::StringBuffer buffer;
  rapidjson::Writer<rapidjson::StringBuffer> w(buffer);
  w.StartObject();
  w.Key("model");
  w.String(request.model.c_str(), static_cast<rapidjson::SizeType>(request.model.size()));
  w.Key("messages");
  w.StartArray();
  for (const ChatMessage& m : request.messages) {
    w.StartObject();
    w.Key("role");
    w.String(m.role.c_str(), static_cast<rapidjson::SizeType>(m.role.size()));
    w.Key("content");
    w.String(m.content.c_str(), static_cast<rapidjson::SizeType>(m.content.size()));
    w.EndObject();
  }
  w.EndArray();
  w.Key("temperature");
  w.Double(request.temperature);
  w.Key("n");
  w.Int(request.n);
  if (request.max_tokens > 0) {
    w.Key("max_tokens");
    w.Int(request.max_tokens);
  }
  w.EndObject();
  return std::string(buffer.GetString(), buffer.GetSize());
}

std::string request_hash(const ChatRequest& request) {
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx",
                static_cast<unsigned long long>(fnv1a64(canonical_request_json(request))));
  return hex;
}

std::string describe_tag(const RequestTag& tag) {
  std::string out = tag.step.empty() ? std::string("request") : tag.step;
  if (tag.subtask > 0) out += " subtask " + std::to_string(tag.subtask);
  if (tag.sample > 0) out += " sample " + std::to_string(tag.sample);
  out += " attempt " + std::to_string(tag.attempt);
  return out;
}

std::string describe_request(const ChatRequest& request, size_t prefix_chars) {
  std::string prefix;
  if (!request.messages.empty()) {
    const std::string& last = request.messages.back().content;
    for (size_t i = 0; i < last.size() && prefix.size() < prefix_chars; ++i)
      prefix += (last[i] == '\n' || last[i] == '\r' || last[i] == '\t') ? ' ' : last[i];
    // never end inside a UTF-8 sequence
    size_t cut = prefix.size();
    if (cut < last.size())
      while (cut > 0 && (static_cast<unsigned char>(last[cut]) & 0xC0) == 0x80) --cut;
    prefix.resize(cut);
    if (cut < last.size()) prefix += "...";
  }
  return describe_tag(request.tag) + ": \"" + prefix + "\"";
}

}  // namespace curricullm
