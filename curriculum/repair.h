// Asking with repair: a reply that does not parse is re-asked with the parser's error appended
// (at most max_tries asks in all), and a task code whose reward is rejected by the compiler or
// the probe goes back with the diagnostics (at most max_repair_rounds rounds). Every try is
// recorded (the transcript gets every exchange through RecordingClient; the attempts here are
// for the run directory and reports).
//
// A re-ask is the conversation so far plus two messages: the rejected reply (role "assistant")
// and parse_repair_message(error) / code_repair_message(diagnostics) (role "user"). Its tag keeps
// step and subtask, names the sample (for a candidate of an n = K request) and counts attempt
// 1, 2, ... so transcripts and replays can tell the tries apart.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/env.h"
#include "curriculum/llm_client.h"
#include "curriculum/parsers.h"
#include "curriculum/prompts.h"

namespace curricullm {

struct Attempt {
  RequestTag tag;  // the request that produced `reply`
  std::string reply;
  std::string error;  // parse error or diagnostics; empty when the reply was accepted
};

template <class T>
struct [[nodiscard]] Repaired {
  std::optional<T> value;
  std::string error;  // the last error when !value
  std::vector<Attempt> attempts;
  ChatRequest last_request;  // the conversation that produced the last reply
};

template <class T>
using ReplyParser = std::function<ParseResult<T>(const std::string&)>;

// The request that re-asks `asked` after `reply` was rejected with `feedback` (a full user
// message: parse_repair_message or code_repair_message). n = 1; tag.sample = sample;
// tag.attempt = attempt.
// A rejected reply longer than kMaxResentReplyBytes is resent cut to that length (and says so).
inline constexpr size_t kMaxResentReplyBytes = 16 * 1024;
ChatRequest reask_request(const ChatRequest& asked, const std::string& reply,
                          const std::string& feedback, int sample, int attempt);

// Parses `first_reply` (already obtained for `request`); on failure re-asks until a reply
// parses or `max_tries` replies (the first included) have been tried. LlmError propagates.
template <class T>
Repaired<T> repair_reply(LlmClient& client, const ChatRequest& request,
                         const std::string& first_reply, const ReplyParser<T>& parse, int max_tries,
                         int sample, int first_attempt = 0);

// One request (n must be 1), parsed with repair.
template <class T>
Repaired<T> ask_with_repair(LlmClient& client, const ChatRequest& request,
                            const ReplyParser<T>& parse, int max_tries) {
  ChatRequest one = request;
  one.n = 1;
  ChatResponse r = client.complete(one);
  return repair_reply<T>(client, one, r.choices.at(0), parse, max_tries, one.tag.sample,
                         one.tag.attempt);
}

// One request for `request.n` samples; each choice is parsed and repaired on its own
// (choice k is sample k). Results are in sample order.
template <class T>
std::vector<Repaired<T>> ask_samples_with_repair(LlmClient& client, const ChatRequest& request,
                                                 const ReplyParser<T>& parse, int max_tries) {
  ChatResponse r = client.complete(request);
  std::vector<Repaired<T>> out;
  for (size_t k = 0; k < r.choices.size(); ++k)
    out.push_back(repair_reply<T>(client, request, r.choices[k], parse, max_tries,
                                  static_cast<int>(k) + 1, request.tag.attempt));
  return out;
}

template <class T>
Repaired<T> repair_reply(LlmClient& client, const ChatRequest& request,
                         const std::string& first_reply, const ReplyParser<T>& parse, int max_tries,
                         int sample, int first_attempt) {
  Repaired<T> out;
  ChatRequest asked = request;
  std::string reply = first_reply;
  RequestTag tag = request.tag;
  if (request.n > 1) tag.sample = sample;
  for (int attempt = 0;; ++attempt) {
    ParseResult<T> parsed = parse(reply);
    out.attempts.push_back({tag, reply, parsed.error});
    if (parsed.ok()) {
      out.value = std::move(parsed.value);
      out.error.clear();
      out.last_request = asked;
      return out;
    }
    out.error = parsed.error;
    if (attempt + 1 >= max_tries) {
      out.last_request = asked;
      return out;
    }
    ChatRequest next = reask_request(asked, reply, parse_repair_message(parsed.error), sample,
                                     first_attempt + attempt + 1);
    reply = client.complete(next).choices.at(0);
    asked = std::move(next);
    tag = asked.tag;
  }
}

// ---------------------------------------------------------------------------------------------
// Candidates of a subtask: parse repair + compile/probe repair
// ---------------------------------------------------------------------------------------------

// Checks a parsed task code (the JIT's compile + probe). Returns "" when it is usable, or the
// diagnostics to send back (clang-style "reward.cpp:L:C: error: ..." lines).
using TaskCodeCheck = std::function<std::string(const TaskCode&)>;

struct RepairLimits {
  int max_parse_tries = 5;    // replies tried per ask (the first included)
  int max_repair_rounds = 3;  // compile/probe repair rounds per candidate
};

struct [[nodiscard]] CandidateDesign {
  int sample = 0;                 // 1-based
  bool ok = false;                // parsed and passed the check
  TaskCode code;                  // the accepted task code (when ok) or the last parsed one
  std::string failure;            // why it failed, one paragraph (when !ok)
  std::string diagnostics;        // the last check's diagnostics (compile.log material)
  int repair_rounds = 0;          // compile/probe repair rounds used
  std::vector<Attempt> attempts;  // every reply of this candidate, in order
};

// One candidate: `first_reply` is choice `sample` of `request`; parse with repair, check, repair.
// The clients are thread-safe, so the loop runs the K candidates' repairs of a subtask
// concurrently.
CandidateDesign design_candidate(LlmClient& client, const ChatRequest& request,
                                 const std::string& first_reply, int sample, const EnvSpec& spec,
                                 const TaskCodeCheck& check, const RepairLimits& limits = {});

// Asks `request` (n = K samples, tag.step "taskcode") and turns every choice into a
// CandidateDesign: parse with repair, then `check`, then up to max_repair_rounds code repairs
// (each re-parsed with repair). `check` may be empty (no check). Candidates are processed in
// sample order; LlmError propagates.
std::vector<CandidateDesign> design_candidates(LlmClient& client, const ChatRequest& request,
                                               const EnvSpec& spec, const TaskCodeCheck& check,
                                               const RepairLimits& limits = {});

}  // namespace curricullm
