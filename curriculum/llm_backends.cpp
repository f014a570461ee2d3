#include "curriculum/llm_backends.h"

#include <stdexcept>

#include "curriculum/builtin_designer.h"
#include "curriculum/openai_client.h"
#include "curriculum/replay_client.h"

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

}  // namespace curricullm
