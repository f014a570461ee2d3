#include "curriculum/openai_client.h"

#include <curl/curl.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <thread>

#include "curriculum/json_util.h"
#include "curriculum/text_util.h"

namespace curricullm {

namespace {

void global_curl_init() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

struct HttpResult {
  size_t max_body = 0;  // 0: no limit
  bool body_too_large = false;
  CURLcode code = CURLE_OK;
  std::string curl_error;
  long status = 0;
  std::string body;
  std::string retry_after;     // Retry-After header value
  std::string retry_after_ms;  // retry-after-ms header value (Azure, OpenAI)
};

}  // namespace

bool waiting_report_due(long waited_ms, long every_ms, long& next_ms) {
  if (waited_ms < next_ms) return false;
  next_ms = (waited_ms / every_ms + 1) * every_ms;
  return true;
}

namespace {

// Reports a call that is still waiting every `every_ms` (curl calls the progress function at
// least once a second while a transfer is open, so the reports are at most a second late).
struct WaitingStatus {
  long every_ms = 0;  // 0: no reports
  std::function<void(long waited_ms)> report;
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  long next_ms = 0;
};

int on_progress(void* user, curl_off_t, curl_off_t, curl_off_t, curl_off_t) {
  auto* w = static_cast<WaitingStatus*>(user);
  long waited = static_cast<long>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                      std::chrono::steady_clock::now() - w->start)
                                      .count());
  if (waiting_report_due(waited, w->every_ms, w->next_ms)) w->report(waited);
  return 0;
}

size_t on_body(char* data, size_t size, size_t count, void* user) {
  auto* r = static_cast<HttpResult*>(user);
  if (r->max_body > 0 && r->body.size() + size * count > r->max_body) {
    r->body_too_large = true;
    return 0;  // curl stops the transfer (CURLE_WRITE_ERROR)
  }
  r->body.append(data, size * count);
  return size * count;
}

size_t on_header(char* data, size_t size, size_t count, void* user) {
  auto* r = static_cast<HttpResult*>(user);
  std::string line(data, size * count);
  size_t colon = line.find(':');
  if (colon != std::string::npos) {
    std::string name = to_lower(trim(line.substr(0, colon)));
    std::string value = trim(line.substr(colon + 1));
    if (name == "retry-after") r->retry_after = value;
    if (name == "retry-after-ms") r->retry_after_ms = value;
  }
  return size * count;
}

HttpResult http_post(const std::string& url, const std::string& api_key, const std::string& body,
                     long connect_ms, long total_ms, size_t max_body, WaitingStatus& waiting) {
  global_curl_init();
  HttpResult r;
  r.max_body = max_body;
  CURL* curl = curl_easy_init();
  if (!curl) {
    r.code = CURLE_FAILED_INIT;
    r.curl_error = "curl_easy_init failed";
    return r;
  }
  char error[CURL_ERROR_SIZE] = {0};
  curl_slist* headers = nullptr;
  headers = curl_slist_append(headers, "Content-Type: application/json");
  headers = curl_slist_append(headers, "Expect:");  // no 100-continue round trip
  std::string auth = "Authorization: Bearer " + api_key;
  if (!api_key.empty()) headers = curl_slist_append(headers, auth.c_str());
  curl_easy_setopt(curl, CURLOPT_URL, url.c_str());
  curl_easy_setopt(curl, CURLOPT_POST, 1L);
  curl_easy_setopt(curl, CURLOPT_POSTFIELDS, body.data());
  curl_easy_setopt(curl, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(body.size()));
  curl_easy_setopt(curl, CURLOPT_HTTPHEADER, headers);
  curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, on_body);
  curl_easy_setopt(curl, CURLOPT_WRITEDATA, &r);
  curl_easy_setopt(curl, CURLOPT_HEADERFUNCTION, on_header);
  curl_easy_setopt(curl, CURLOPT_HEADERDATA, &r);
  curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT_MS, connect_ms);
  curl_easy_setopt(curl, CURLOPT_TIMEOUT_MS, total_ms);
  curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
  curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, error);
  curl_easy_setopt(curl, CURLOPT_ACCEPT_ENCODING, "");
  if (waiting.every_ms > 0 && waiting.report) {
    waiting.next_ms = waiting.every_ms;
    curl_easy_setopt(curl, CURLOPT_XFERINFOFUNCTION, on_progress);
    curl_easy_setopt(curl, CURLOPT_XFERINFODATA, &waiting);
    curl_easy_setopt(curl, CURLOPT_NOPROGRESS, 0L);
  }
  r.code = curl_easy_perform(curl);
  if (r.code != CURLE_OK) r.curl_error = error[0] ? error : curl_easy_strerror(r.code);
  curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &r.status);
  curl_slist_free_all(headers);
  curl_easy_cleanup(curl);
  return r;
}

bool retryable_curl_error(CURLcode c) {
  switch (c) {
    case CURLE_COULDNT_RESOLVE_HOST:
    case CURLE_COULDNT_RESOLVE_PROXY:
    case CURLE_COULDNT_CONNECT:
    case CURLE_OPERATION_TIMEDOUT:
    case CURLE_SEND_ERROR:
    case CURLE_RECV_ERROR:
    case CURLE_GOT_NOTHING:
    case CURLE_PARTIAL_FILE:
    case CURLE_SSL_CONNECT_ERROR:
    case CURLE_HTTP2:
    case CURLE_HTTP2_STREAM:
      return true;
    default:
      return false;
  }
}

bool retryable_status(long s) {
  return s == 408 || s == 409 || s == 429 || (s >= 500 && s < 600);
}

// The body is the canonical request JSON (llm_client.h) with this call's model and n (a top-up
// asks for fewer choices than the request).
std::string request_body(const ChatRequest& request, const std::string& model, int n) {
  ChatRequest call = request;
  call.model = model;
  call.n = n;
  return canonical_request_json(call);
}

// The server's error: "message (code)" from {"error": {...}}, else the start of the body.
struct ServerError {
  std::string message;
  std::string code;  // error.code or error.type
};

ServerError server_error(const std::string& body) {
  ServerError e;
  rapidjson::Document d;
  if (json_try_parse(d, body).empty() && d.IsObject()) {
    auto it = d.FindMember("error");
    if (it != d.MemberEnd()) {
      if (it->value.IsString()) {
        e.message = it->value.GetString();
      } else if (it->value.IsObject()) {
        const rapidjson::Value& o = it->value;
        if (auto m = o.FindMember("message"); m != o.MemberEnd() && m->value.IsString())
          e.message = m->value.GetString();
        for (const char* key : {"code", "type"})
          if (auto c = o.FindMember(key);
              c != o.MemberEnd() && c->value.IsString() && e.code.empty())
            e.code = c->value.GetString();
      }
    }
  }
  if (e.message.empty()) {
    e.message = trim(body.substr(0, 200));
    if (e.message.empty()) e.message = "(empty body)";
  }
  return e;
}

// Parses a chat completion; returns "" or what is wrong with it.
std::string parse_completion(const std::string& body, std::vector<std::string>& choices,
                             Usage& usage) {
  rapidjson::Document d;
  if (!json_try_parse(d, body).empty())
    return "the response is not valid JSON: " + trim(body.substr(0, 120));
  if (!d.IsObject()) return "the response is not a JSON object";
  auto it = d.FindMember("choices");
  if (it == d.MemberEnd() || !it->value.IsArray()) {
    if (d.HasMember("error")) return "the response is an error: " + server_error(body).message;
    return "the response has no \"choices\" array";
  }
  std::vector<std::pair<int64_t, std::string>> indexed;
  int64_t position = 0;
  for (const rapidjson::Value& c : it->value.GetArray()) {
    if (!c.IsObject()) return "a choice is not an object";
    int64_t index = position++;
    if (auto i = c.FindMember("index"); i != c.MemberEnd() && i->value.IsInt64())
      index = i->value.GetInt64();
    auto m = c.FindMember("message");
    if (m == c.MemberEnd() || !m->value.IsObject()) return "a choice has no \"message\"";
    std::string content;
    auto t = m->value.FindMember("content");
    if (t != m->value.MemberEnd() && t->value.IsString())
      content.assign(t->value.GetString(), t->value.GetStringLength());
    indexed.emplace_back(index, std::move(content));
  }
  std::stable_sort(indexed.begin(), indexed.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& [index, text] : indexed) choices.push_back(std::move(text));
  if (auto u = d.FindMember("usage"); u != d.MemberEnd() && u->value.IsObject()) {
    auto get = [&](const char* key) -> int64_t {
      auto v = u->value.FindMember(key);
      return v != u->value.MemberEnd() && v->value.IsInt64() ? v->value.GetInt64() : 0;
    };
    usage.prompt_tokens += get("prompt_tokens");
    usage.completion_tokens += get("completion_tokens");
    usage.total_tokens += get("total_tokens");
  }
  return "";
}

// Retry-After in ms (-1 when absent or unreadable).
long retry_after_ms(const HttpResult& r) {
  if (!r.retry_after_ms.empty()) {
    char* end = nullptr;
    double v = std::strtod(r.retry_after_ms.c_str(), &end);
    if (!*end && std::isfinite(v) && v >= 0) return static_cast<long>(v);
  }
  if (r.retry_after.empty()) return -1;
  char* end = nullptr;
  double seconds = std::strtod(r.retry_after.c_str(), &end);
  if (!*end && std::isfinite(seconds) && seconds >= 0) return static_cast<long>(seconds * 1000);
  time_t when = curl_getdate(r.retry_after.c_str(), nullptr);
  if (when < 0) return -1;
  double diff = std::difftime(when, std::time(nullptr));
  return diff > 0 ? static_cast<long>(diff * 1000) : 0;
}

}  // namespace

OpenAiOptions openai_options_from_environment(const std::string& model) {
  OpenAiOptions o;
  if (const char* url = std::getenv("OPENAI_BASE_URL"); url && *url) o.base_url = url;
  if (const char* key = std::getenv("OPENAI_API_KEY"); key) o.api_key = key;
  if (!model.empty()) o.model = model;
  if (o.api_key.empty() && o.base_url.find("api.openai.com") != std::string::npos)
    throw LlmError(LlmErrorKind::kConfiguration,
                   "openai: OPENAI_API_KEY is not set (needed for " + o.base_url +
                       "; set OPENAI_BASE_URL for a local server such as Ollama, vLLM or "
                       "llama.cpp)");
  return o;
}

OpenAiClient::OpenAiClient(OpenAiOptions options)
    : options_(std::move(options)), jitter_rng_(options_.jitter_seed, 0x6f70656e6169ull) {
  while (!options_.base_url.empty() && options_.base_url.back() == '/')
    options_.base_url.pop_back();
  if (!options_.sleep)
    options_.sleep = [](int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); };
}

std::string OpenAiClient::endpoint() const {
  return options_.base_url + "/chat/completions";
}

std::string OpenAiClient::label() const {
  return "openai-compatible " + options_.model + " at " + options_.base_url;
}

int OpenAiClient::backoff_ms(int attempt) {
  double base = options_.retry.base_delay_ms * std::pow(2.0, attempt - 1);
  base = std::min(base, static_cast<double>(options_.retry.max_delay_ms));
  double u;
  {
    std::lock_guard<std::mutex> lock(rng_mutex_);
    u = jitter_rng_.uniform_double();
  }
  double factor = 1.0 + options_.retry.jitter * (2.0 * u - 1.0);
  return static_cast<int>(std::max(0.0, base * factor));
}

void OpenAiClient::call_with_retries(const ChatRequest& request, int n,
                                     std::vector<std::string>& choices, Usage& usage, int& calls) {
  const std::string url = endpoint();
  const std::string model = request.model.empty() ? options_.model : request.model;
  const std::string body = request_body(request, model, n);
  const int max_attempts = std::max(1, options_.retry.max_attempts);
  std::string last_error;
  for (int attempt = 1; attempt <= max_attempts; ++attempt) {
    WaitingStatus waiting;
    waiting.every_ms = options_.waiting_status_every_ms;
    if (options_.log)
      waiting.report = [&](long waited_ms) {
        options_.log("openai: waiting for " + describe_tag(request.tag) + " from " + url + ": " +
                     std::to_string(waited_ms / 1000) + " s of at most " +
                     std::to_string(options_.total_timeout_ms / 1000) + " s (try " +
                     std::to_string(attempt) + " of " + std::to_string(max_attempts) + ")");
      };
    HttpResult r = http_post(url, options_.api_key, body, options_.connect_timeout_ms,
                             options_.total_timeout_ms, options_.max_reply_bytes, waiting);
    ++calls;
    long wait = -1;
    if (r.body_too_large)
      throw LlmError(LlmErrorKind::kBadResponse,
                     "openai: " + describe_tag(request.tag) + ": the reply from " + url +
                         " is larger than " + std::to_string(options_.max_reply_bytes) +
                         " bytes; refused");
    if (r.code != CURLE_OK) {
      last_error = r.curl_error;
      if (!retryable_curl_error(r.code))
        throw LlmError(LlmErrorKind::kConfiguration,
                       "openai: cannot send the request to " + url + ": " + r.curl_error);
    } else if (r.status >= 200 && r.status < 300) {
      std::vector<std::string> got;
      Usage u;
      std::string problem = parse_completion(r.body, got, u);
      if (problem.empty()) {
        usage += u;
        for (std::string& c : got) choices.push_back(std::move(c));
        return;
      }
      last_error = problem;
    } else {
      ServerError e = server_error(r.body);
      std::string what = "HTTP " + std::to_string(r.status) + " from " + url + ": " + e.message;
      if (e.code == "insufficient_quota")
        throw LlmError(LlmErrorKind::kQuota,
                       "openai: " + what + " (insufficient_quota: retrying cannot help)",
                       static_cast<int>(r.status));
      if (!retryable_status(r.status)) {
        std::string hint = r.status == 401   ? " (check OPENAI_API_KEY)"
                           : r.status == 404 ? " (check OPENAI_BASE_URL and --model)"
                                             : "";
        throw LlmError(LlmErrorKind::kRejected, "openai: " + what + hint,
                       static_cast<int>(r.status));
      }
      last_error = what;
      wait = retry_after_ms(r);
      if (wait >= 0) wait = std::min<long>(wait, options_.retry.max_retry_after_ms);
    }
    if (attempt == max_attempts) break;
    int delay = wait >= 0 ? static_cast<int>(wait) : backoff_ms(attempt);
    if (options_.log)
      options_.log("openai: " + last_error + " (try " + std::to_string(attempt) + " of " +
                   std::to_string(max_attempts) + "); retrying in " + std::to_string(delay) +
                   " ms");
    options_.sleep(delay);
  }
  bool bad_body = last_error.rfind("the response", 0) == 0;
  throw LlmError(bad_body ? LlmErrorKind::kBadResponse : LlmErrorKind::kUnavailable,
                 "openai: " + describe_tag(request.tag) + " failed after " +
                     std::to_string(max_attempts) + " tries: " + last_error);
}

ChatResponse OpenAiClient::complete(const ChatRequest& request) {
  const int n = std::max(1, request.n);
  ChatResponse out;
  for (int round = 0; static_cast<int>(out.choices.size()) < n; ++round) {
    if (round >= n)
      throw LlmError(LlmErrorKind::kBadResponse, "openai: " + describe_tag(request.tag) + ": got " +
                                                     std::to_string(out.choices.size()) + " of " +
                                                     std::to_string(n) + " choices after " +
                                                     std::to_string(round) + " calls");
    size_t before = out.choices.size();
    int missing = n - static_cast<int>(before);
    call_with_retries(request, missing, out.choices, out.usage, out.http_calls);
    if (out.choices.size() == before)
      throw LlmError(LlmErrorKind::kBadResponse,
                     "openai: " + describe_tag(request.tag) + ": the server returned no choices");
    if (static_cast<int>(out.choices.size()) < n && options_.log)
      options_.log("openai: got " + std::to_string(out.choices.size()) + " of " +
                   std::to_string(n) + " choices; asking for the rest");
  }
  out.choices.resize(n);  // a server may return more than asked
  return out;
}

}  // namespace curricullm
