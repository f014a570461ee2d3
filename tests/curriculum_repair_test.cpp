// Asking with repair: parse errors are re-asked with the error appended (bounded tries), compile
// or probe diagnostics go back for repair (bounded rounds), failures are recorded with reasons.
#include <gtest/gtest.h>

#include <deque>

#include "curriculum/repair.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

// Answers from a script: each request pops the next batch of choices; every request is kept.
class ScriptedClient : public LlmClient {
 public:
  std::deque<std::vector<std::string>> replies;
  std::vector<ChatRequest> asked;
  ChatResponse complete(const ChatRequest& request) override {
    asked.push_back(request);
    if (replies.empty()) throw LlmError(LlmErrorKind::kReplayMiss, "script exhausted");
    ChatResponse r;
    r.choices = replies.front();
    replies.pop_front();
    EXPECT_EQ(static_cast<int>(r.choices.size()), request.n);
    return r;
  }
  std::string backend() const override { return "script"; }
  std::string label() const override { return "script"; }
};

std::string good_code(const std::string& body) {
  return "```cpp\nfloat reward_curriculum(const State& s) {\n  " + body +
         "\n}\n```\n```goal\nlin_vel_x: [-0.5, 0.5]\n```\n";
}

ChatRequest base_request(int n) {
  ChatRequest r;
  r.model = "m";
  r.messages = {{"system", "sys"}, {"user", "write"}};
  r.n = n;
  r.tag = {"taskcode", 2, 0, 0};
  return r;
}

TEST(AskWithRepair, ReasksWithTheErrorUntilTheReplyParses) {
  const EnvSpec& spec = find_env_spec("ant");
  ScriptedClient c;
  c.replies = {{"no code here"},
               {"```cpp\nfloat reward_curriculum(const State& s) { return 0; }\n```"},
               {good_code("return s.is_alive;")}};
  ReplyParser<TaskCode> parse = [&](const std::string& t) { return parse_task_code(t, spec); };
  ChatRequest r = base_request(1);
  r.tag.sample = 0;
  Repaired<TaskCode> out = ask_with_repair<TaskCode>(c, r, parse, 5);
  ASSERT_TRUE(out.value.has_value()) << out.error;
  ASSERT_EQ(out.attempts.size(), 3u);
  EXPECT_EQ(c.asked.size(), 3u);  // nothing after the success
  EXPECT_EQ(out.attempts[1].error,
            "no ```goal block found (expected one line 'name: [lo, hi]' per goal: lin_vel_x, "
            "lin_vel_y, ang_vel_z)");
  EXPECT_EQ(out.attempts[2].error, "");
  // The re-asks carry the conversation: previous reply + the error, attempt 1 then 2.
  ASSERT_EQ(c.asked[1].messages.size(), 4u);
  EXPECT_EQ(c.asked[1].messages[2].role, "assistant");
  EXPECT_EQ(c.asked[1].messages[2].content, "no code here");
  EXPECT_EQ(c.asked[1].messages[3].content, parse_repair_message(out.attempts[0].error));
  EXPECT_EQ(c.asked[1].tag.attempt, 1);
  ASSERT_EQ(c.asked[2].messages.size(), 6u);
  EXPECT_EQ(c.asked[2].tag.attempt, 2);
  EXPECT_EQ(c.asked[2].tag.step, "taskcode");
  EXPECT_EQ(c.asked[2].tag.subtask, 2);
  EXPECT_EQ(out.last_request.messages.size(), 6u);
}

TEST(AskWithRepair, GivesUpAfterMaxTriesWithTheLastError) {
  ScriptedClient c;
  c.replies = {{"a"}, {"b"}, {"c"}};
  ReplyParser<Decision> parse = [](const std::string& t) {
    return parse_decision(t, std::vector<bool>(3, true));
  };
  Repaired<Decision> out = ask_with_repair<Decision>(c, base_request(1), parse, 3);
  EXPECT_FALSE(out.value.has_value());
  EXPECT_EQ(out.error, "no 'Decision: Agent k' line found (k in 1..3)");
  EXPECT_EQ(out.attempts.size(), 3u);
  EXPECT_EQ(c.asked.size(), 3u);
  EXPECT_TRUE(c.replies.empty());
}

TEST(AskSamplesWithRepair, RepairsEachSampleOnItsOwn) {
  ScriptedClient c;
  c.replies = {{"Decision: Agent 1", "Decision: Agent 9", "Decision: Agent 2"},
               {"Decision: Agent 3"}};
  ReplyParser<Decision> parse = [](const std::string& t) {
    return parse_decision(t, std::vector<bool>(3, true));
  };
  auto out = ask_samples_with_repair<Decision>(c, base_request(3), parse, 5);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].value->agent, 1);
  EXPECT_EQ(out[1].value->agent, 3);
  EXPECT_EQ(out[2].value->agent, 2);
  ASSERT_EQ(c.asked.size(), 2u);
  EXPECT_EQ(c.asked[1].n, 1);
  EXPECT_EQ(c.asked[1].tag.sample, 2);
  EXPECT_EQ(c.asked[1].tag.attempt, 1);
  EXPECT_EQ(c.asked[1].messages[2].content, "Decision: Agent 9");
  EXPECT_EQ(out[1].attempts[0].tag.sample, 2);
}

TEST(DesignCandidates, CompileDiagnosticsGoBackForRepairAndFailuresAreRecorded) {
  const EnvSpec& spec = find_env_spec("ant");
  ScriptedClient c;
  // Sample 1 is fine; sample 2 compiles after one repair; sample 3 never compiles; sample 4
  // never parses.
  c.replies = {{good_code("return 1.0f;"), good_code("return s.nope;"), good_code("return s.bad1;"),
                "no code"},
               // sample 2, repair round 1:
               {good_code("return s.is_alive;")},
               // sample 3, repair rounds 1..3 (still bad), with one parse failure in between:
               {good_code("return s.bad2;")},
               {"I fixed it."},
               {good_code("return s.bad3;")},
               {good_code("return s.bad4;")},
               // sample 4, parse re-asks 2..3:
               {"still no code"},
               {"nope"}};
  int checks = 0;
  TaskCodeCheck check = [&](const TaskCode& code) -> std::string {
    ++checks;
    size_t p = code.reward_source.find("s.bad");
    if (p == std::string::npos) p = code.reward_source.find("s.nope");
    if (p == std::string::npos) return "";
    return "reward.cpp:2:12: error: no member named '" +
           code.reward_source.substr(p + 2, code.reward_source.find(';', p) - p - 2) +
           "' in 'State'\n";
  };
  RepairLimits limits{3, 3};
  std::vector<CandidateDesign> d = design_candidates(c, base_request(4), spec, check, limits);
  ASSERT_EQ(d.size(), 4u);
  EXPECT_TRUE(c.replies.empty());

  EXPECT_TRUE(d[0].ok);
  EXPECT_EQ(d[0].repair_rounds, 0);
  EXPECT_EQ(d[0].attempts.size(), 1u);

  EXPECT_TRUE(d[1].ok);
  EXPECT_EQ(d[1].repair_rounds, 1);
  EXPECT_NE(d[1].code.reward_source.find("s.is_alive"), std::string::npos);
  ASSERT_EQ(d[1].attempts.size(), 2u);
  EXPECT_EQ(d[1].attempts[0].error, "reward.cpp:2:12: error: no member named 'nope' in 'State'\n");

  EXPECT_FALSE(d[2].ok);
  EXPECT_EQ(d[2].repair_rounds, 3);
  EXPECT_EQ(d[2].failure,
            "the reward was still rejected after 3 repair round(s): reward.cpp:2:12: error: no "
            "member named 'bad4' in 'State'");
  EXPECT_EQ(d[2].attempts.size(), 5u);  // bad1, bad2, "I fixed it.", bad3, bad4

  EXPECT_FALSE(d[3].ok);
  EXPECT_EQ(d[3].failure.rfind("the reply did not parse after 3 tries: no ```cpp code block", 0),
            0u)
      << d[3].failure;
  EXPECT_EQ(d[3].attempts.size(), 3u);

  // The compile repair request: conversation + the rejected reply + the diagnostics.
  const ChatRequest& repair = c.asked[1];
  EXPECT_EQ(repair.n, 1);
  EXPECT_EQ(repair.tag.sample, 2);
  EXPECT_EQ(repair.tag.attempt, 1);
  ASSERT_EQ(repair.messages.size(), 4u);
  EXPECT_EQ(repair.messages[2].content, good_code("return s.nope;"));
  EXPECT_EQ(repair.messages[3].content,
            code_repair_message("reward.cpp:2:12: error: no member named 'nope' in 'State'\n"));
  // Attempts of sample 3 are numbered 1, 2, 3, 4 across compile and parse repairs.
  std::vector<int> attempts;
  for (const ChatRequest& r : c.asked)
    if (r.tag.sample == 3) attempts.push_back(r.tag.attempt);
  EXPECT_EQ(attempts, (std::vector<int>{1, 2, 3, 4}));
  EXPECT_EQ(checks, 1 + 2 + 4);
}

}  // namespace
}  // namespace curricullm
