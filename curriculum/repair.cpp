#include "curriculum/repair.h"

#include "curriculum/prompts.h"

namespace curricullm {

ChatRequest reask_request(const ChatRequest& asked, const std::string& reply,
                          const std::string& feedback, int sample, int attempt) {
  ChatRequest next = asked;
  next.n = 1;
  // Every re-ask resends the conversation: a huge rejected reply is cut, so that a few re-asks
  // cannot grow the requests (and the transcript) without bound.
  std::string resent = reply;
  if (resent.size() > kMaxResentReplyBytes)
    resent = resent.substr(0, kMaxResentReplyBytes) + "\n[... cut: the reply had " +
             std::to_string(reply.size()) + " bytes]";
  next.messages.push_back({"assistant", resent});
  next.messages.push_back({"user", feedback});
  next.tag.sample = sample;
  next.tag.attempt = attempt;
  return next;
}

namespace {

std::string first_line(const std::string& text) {
  size_t end = text.find('\n');
  return end == std::string::npos ? text : text.substr(0, end);
}

int last_attempt(const std::vector<Attempt>& attempts) {
  return attempts.empty() ? 0 : attempts.back().tag.attempt;
}

}  // namespace

CandidateDesign design_candidate(LlmClient& client, const ChatRequest& request,
                                 const std::string& first_reply, int sample, const EnvSpec& spec,
                                 const TaskCodeCheck& check, const RepairLimits& limits) {
  ReplyParser<TaskCode> parse = [&spec](const std::string& reply) {
    return parse_task_code(reply, spec);
  };
  CandidateDesign d;
  d.sample = sample;
  Repaired<TaskCode> parsed = repair_reply<TaskCode>(
      client, request, first_reply, parse, limits.max_parse_tries, sample, request.tag.attempt);
  for (;;) {
    d.attempts.insert(d.attempts.end(), parsed.attempts.begin(), parsed.attempts.end());
    if (!parsed.value) {
      d.failure = "the reply did not parse after " + std::to_string(limits.max_parse_tries) +
                  " tries: " + parsed.error;
      return d;
    }
    d.code = *parsed.value;
    std::string diagnostics = check ? check(d.code) : std::string();
    d.diagnostics = diagnostics;
    if (diagnostics.empty()) {
      d.ok = true;
      return d;
    }
    d.attempts.back().error = diagnostics;
    if (d.repair_rounds >= limits.max_repair_rounds) {
      d.failure = "the reward was still rejected after " + std::to_string(d.repair_rounds) +
                  " repair round(s): " + first_line(diagnostics);
      return d;
    }
    ++d.repair_rounds;
    ChatRequest next =
        reask_request(parsed.last_request, d.attempts.back().reply,
                      code_repair_message(diagnostics), sample, last_attempt(d.attempts) + 1);
    std::string reply = client.complete(next).choices.at(0);
    parsed = repair_reply<TaskCode>(client, next, reply, parse, limits.max_parse_tries, sample,
                                    next.tag.attempt);
  }
}

std::vector<CandidateDesign> design_candidates(LlmClient& client, const ChatRequest& request,
                                               const EnvSpec& spec, const TaskCodeCheck& check,
                                               const RepairLimits& limits) {
  ChatResponse first = client.complete(request);
  std::vector<CandidateDesign> out;
  for (size_t k = 0; k < first.choices.size(); ++k)
    out.push_back(design_candidate(client, request, first.choices[k], static_cast<int>(k) + 1, spec,
                                   check, limits));
  return out;
}

}  // namespace curricullm
