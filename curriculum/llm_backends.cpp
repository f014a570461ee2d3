#include "curriculum/llm_backends.h"

#include <stdexcept>
#include <utility>
#include <vector>

#include "core/io.h"

#include "curriculum/builtin_designer.h"
#include "curriculum/openai_client.h"
#include "curriculum/replay_client.h"
#include "curriculum/transcript.h"

namespace curricullm {

std::unique_ptr<LlmClient> make_llm_client(const std::string& name, const EnvSpec& spec,
                                           const LlmBackendOptions& options) {
  if (name == "builtin")
    return std::make_unique<BuiltinDesigner>(spec, BuiltinOptions{options.seed, options.max_tasks});
  if (name == "openai") {
    OpenAiOptions o = openai_options_from_environment(options.model);
    o.jitter_seed = options.seed;
    o.total_timeout_ms = 1000L * options.timeout_s;
    o.retry.max_attempts = options.tries;
    o.log = options.log;
    return std::make_unique<OpenAiClient>(std::move(o));
  }
  if (name.rfind("replay:", 0) == 0) {
    std::string path = name.substr(7);
    if (path.empty()) throw std::invalid_argument("--llm replay: needs a path (replay:PATH)");
    ReplayOptions ro;
    ro.match_tags_always = options.replay_match_tags_always;
    return std::make_unique<ReplayClient>(read_transcript(path), path, ro);
  }
  throw std::invalid_argument("unknown --llm '" + name +
                              "' (expected builtin, openai or replay:PATH)");
}

// Answers from the run's own transcript by request hash when it has the request (an exchange
// completed before an interruption), else asks the backend. Only backend answers are new
// (replayed = false), so the recording client appends exactly those.
class OwnTranscriptClient : public LlmClient {
 public:
  OwnTranscriptClient(std::vector<TranscriptRecord> own, const std::string& path,
                      LlmClient* backend)
      : own_(std::move(own), path), backend_(backend) {}
  ChatResponse complete(const ChatRequest& request) override {
    if (own_.num_records() > 0) {
      try {
        ChatResponse r = own_.complete(request);
        r.replayed = true;
        return r;
      } catch (const LlmError& e) {
        if (e.kind() != LlmErrorKind::kReplayMiss) throw;
      }
    }
    if (!backend_)
      throw LlmError(LlmErrorKind::kUnsupported,
                     "this method asks no LLM, yet " + describe_request(request) + " was asked");
    ChatResponse r = backend_->complete(request);
    r.replayed = false;
    return r;
  }
  std::string backend() const override { return backend_ ? backend_->backend() : "none"; }
  std::string label() const override {
    return backend_ ? backend_->label() : "none (built-in reward)";
  }

 private:
  ReplayClient own_;
  LlmClient* backend_;
};

class TimedClient : public LlmClient {
 public:
  TimedClient(LlmClient& inner, BusyClock& clock) : inner_(inner), clock_(clock) {}
  ChatResponse complete(const ChatRequest& request) override {
    BusyScope busy(clock_);
    return inner_.complete(request);
  }
  std::string backend() const override { return inner_.backend(); }
  std::string label() const override { return inner_.label(); }

 private:
  LlmClient& inner_;
  BusyClock& clock_;
};

RunLlm::RunLlm(LlmClient* backend, const std::string& transcript_path, BusyClock& clock,
               const std::function<void(const std::string&)>& log) {
  std::vector<TranscriptRecord> own;
  if (file_exists(transcript_path)) {
    if (size_t dropped = drop_unterminated_last_line(transcript_path); dropped && log)
      log("transcript.jsonl: dropped a half-written last line (" + std::to_string(dropped) +
          " bytes) left by an interrupted run; that exchange is asked again");
    own = read_transcript(transcript_path);
  }
  const int64_t next_seq = static_cast<int64_t>(own.size()) + 1;
  own_ = std::make_unique<OwnTranscriptClient>(std::move(own), transcript_path, backend);
  recording_ = std::make_unique<RecordingClient>(*own_, transcript_path);
  recording_->set_record_replayed(false);
  recording_->set_next_seq(next_seq);
  timed_ = std::make_unique<TimedClient>(*recording_, clock);
  if (!file_exists(transcript_path)) write_file_atomic(transcript_path, "");
}

RunLlm::~RunLlm() = default;

ChatResponse RunLlm::complete(const ChatRequest& request) {
  return timed_->complete(request);
}

std::string RunLlm::backend() const {
  return timed_->backend();
}

std::string RunLlm::label() const {
  return timed_->label();
}

}  // namespace curricullm
