// Transcripts and replay: the request hash, the line format, recording every exchange, replaying
// a recorded run exactly, clear misses, tag-keyed hand-written transcripts (data/transcripts/
// ant.jsonl) and the backend factory.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/io.h"
#include "curriculum/builtin_designer.h"
#include "curriculum/llm_backends.h"
#include "curriculum/openai_client.h"
#include "curriculum/prompts.h"
#include "curriculum/repair.h"
#include "curriculum/replay_client.h"
#include "curriculum/transcript.h"
#include "robots/registry.h"
#include "tests/support/reward_check.h"

namespace curricullm {
namespace {

namespace fs = std::filesystem;

std::string temp_dir(const std::string& name) {
  std::string d = ::testing::TempDir() + "curricullm_replay_" + name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

ChatRequest simple_request() {
  ChatRequest r;
  r.model = "gpt-4-turbo";
  r.messages = {{"system", "S"}, {"user", "Say \"hi\"\n\tnow"}};
  r.temperature = 0.7;
  r.n = 2;
  r.tag = {"taskcode", 1, 0, 0};
  return r;
}

TEST(RequestHash, CanonicalJsonIsDocumentedAndTheTagIsNotHashed) {
  ChatRequest r = simple_request();
  EXPECT_EQ(canonical_request_json(r),
            "{\"model\":\"gpt-4-turbo\",\"messages\":[{\"role\":\"system\",\"content\":\"S\"},"
            "{\"role\":\"user\",\"content\":\"Say \\\"hi\\\"\\n\\tnow\"}],\"temperature\":0.7,"
            "\"n\":2}");
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx",
                static_cast<unsigned long long>(fnv1a64(canonical_request_json(r))));
  EXPECT_EQ(request_hash(r), hex);
  ChatRequest other_tag = r;
  other_tag.tag = {"evaluation", 3, 2, 1};
  EXPECT_EQ(request_hash(other_tag), request_hash(r));
  for (int change = 0; change < 5; ++change) {
    ChatRequest c = r;
    if (change == 0) c.model = "gpt-4o";
    if (change == 1) c.temperature = 0.8;
    if (change == 2) c.n = 3;
    if (change == 3) c.messages[1].content += " ";
    if (change == 4) c.max_tokens = 100;
    EXPECT_NE(request_hash(c), request_hash(r)) << change;
  }
  EXPECT_EQ(describe_request(r), "taskcode subtask 1 attempt 0: \"Say \"hi\"  now\"");
  r.messages[1].content = std::string(100, 'x');
  EXPECT_EQ(describe_request(r, 10), "taskcode subtask 1 attempt 0: \"xxxxxxxxxx...\"");
}

TEST(Transcript, LineRoundTrip) {
  TranscriptRecord rec;
  rec.seq = 7;
  rec.backend = "openai";
  rec.tag = {"taskcode", 2, 3, 1};
  rec.request = simple_request();
  rec.has_request = true;
  rec.request_hash = request_hash(rec.request);
  rec.responses = {"```cpp\nfloat x;\n```", "ünïcödé ± \"quotes\""};
  rec.usage = {100, 20, 120};
  rec.ms = 12.5;
  std::string line = transcript_line(rec);
  EXPECT_EQ(line.find('\n'), std::string::npos);
  TranscriptRecord back = parse_transcript_line(line, "t.jsonl:1");
  EXPECT_EQ(back.seq, 7);
  EXPECT_EQ(back.backend, "openai");
  EXPECT_EQ(back.tag.step, "taskcode");
  EXPECT_EQ(back.tag.sample, 3);
  EXPECT_EQ(back.tag.attempt, 1);
  EXPECT_EQ(back.request_hash, rec.request_hash);
  EXPECT_EQ(request_hash(back.request), rec.request_hash);
  EXPECT_EQ(back.responses, rec.responses);
  EXPECT_EQ(back.usage.total_tokens, 120);
  EXPECT_DOUBLE_EQ(back.ms, 12.5);
}

TEST(Transcript, MalformedLinesNameTheFileAndLine) {
  std::string dir = temp_dir("malformed");
  std::string path = dir + "/t.jsonl";
  write_file_atomic(path, "{\"step\": \"curriculum\", \"responses\": [\"x\"]}\n\n{\"step\": 3}\n");
  try {
    read_transcript(path);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), path + ":3: \"step\" is not a string");
  }
  EXPECT_THROW(parse_transcript_line("{not json", "f:1"), std::runtime_error);
  try {
    parse_transcript_line("{\"step\": \"evaluation\"}", "f:2");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "f:2: no \"responses\" and no \"error\"");
  }
}

class FailingClient : public LlmClient {
 public:
  ChatResponse complete(const ChatRequest&) override {
    throw LlmError(LlmErrorKind::kUnavailable, "server down");
  }
  std::string backend() const override { return "failing"; }
  std::string label() const override { return "failing"; }
};

TEST(RecordingClient, RecordsEveryExchangeIncludingFailures) {
  std::string dir = temp_dir("recording");
  const EnvSpec& spec = find_env_spec("ant");
  BuiltinDesigner designer(spec, {0, 5});
  std::vector<std::string> log;
  RecordingClient rec(designer, dir + "/transcript.jsonl",
                      [&](const std::string& l) { log.push_back(l); });
  ChatRequest cur = make_request(curriculum_prompt(spec), "m", 1.0, 1, {"curriculum", 0, 0, 0});
  ChatResponse r = rec.complete(cur);
  FailingClient failing;
  RecordingClient rec_fail(failing, dir + "/transcript.jsonl");
  rec_fail.set_next_seq(2);
  EXPECT_THROW(rec_fail.complete(cur), LlmError);
  std::vector<TranscriptRecord> t = read_transcript(dir + "/transcript.jsonl");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].seq, 1);
  EXPECT_EQ(t[0].backend, "builtin");
  EXPECT_EQ(t[0].tag.step, "curriculum");
  EXPECT_EQ(t[0].request_hash, request_hash(cur));
  EXPECT_EQ(t[0].responses, r.choices);
  EXPECT_EQ(t[0].request.messages[1].content, cur.messages[1].content);
  EXPECT_EQ(t[1].seq, 2);
  EXPECT_EQ(t[1].error, "server down");
  EXPECT_TRUE(t[1].responses.empty());
  EXPECT_EQ(rec.exchanges(), 1);
  ASSERT_EQ(log.size(), 1u);
  EXPECT_EQ(log[0].rfind("llm[builtin] curriculum attempt 0: 1 choice(s), 0+0 tokens, ", 0), 0u)
      << log[0];
  // The failed exchange is never served by a replay.
  ReplayClient replay = ReplayClient::from_file(dir + "/transcript.jsonl");
  EXPECT_EQ(replay.complete(cur).choices, r.choices);
}

// What the loop asks the LLM, in order: curriculum, then per subtask K task codes (with
// repair) and a decision over fixed example statistics. Returns every parsed result as text.
struct Sequence {
  std::vector<Subtask> curriculum;
  std::vector<std::vector<CandidateDesign>> designs;
  std::vector<Decision> decisions;
  std::string digest() const {
    std::string d;
    for (const Subtask& s : curriculum) d += s.name + "|" + s.description + "|" + s.reason + "\n";
    for (const auto& subtask : designs)
      for (const CandidateDesign& c : subtask)
        d += std::to_string(c.ok) + c.code.reward_source + c.failure + "\n";
    for (const Decision& x : decisions) d += std::to_string(x.agent) + x.reason + "\n";
    return d;
  }
};

StatisticsReport example_stats(const EnvSpec& spec, int k_count, int subtask) {
  std::vector<CandidateStatistics> agents;
  for (int k = 1; k <= k_count; ++k) {
    CandidateStatistics c;
    c.agent = k;
    c.episodes = 8;
    c.episode_length = {900.0 - 37 * ((k + subtask) % 3), 20};
    c.terminations = {{"timeout", 0.75}, {"unhealthy", 0.25}};
    for (const std::string& m : spec.metric_names)
      c.metrics.push_back({m, {0.1 * ((k * 7 + subtask) % 5), 0.05}});
    for (const Variable& v : spec.schema.variables())
      c.variables.push_back({v.name, std::vector<MeanStd>(v.width, MeanStd{0.01 * k, 0.1})});
    agents.push_back(c);
  }
  return make_report(spec, 8, agents);
}

Sequence run_sequence(LlmClient& client, const EnvSpec& spec, int k_count,
                      const TaskCodeCheck& check = {}) {
  Sequence s;
  ReplyParser<std::vector<Subtask>> parse_cur = [](const std::string& t) {
    return parse_curriculum(t);
  };
  auto cur = ask_with_repair<std::vector<Subtask>>(
      client, make_request(curriculum_prompt(spec), "gpt-4-turbo", 1.0, 1, {"curriculum", 0, 0, 0}),
      parse_cur, 5);
  EXPECT_TRUE(cur.value.has_value()) << cur.error;
  if (!cur.value) return s;
  s.curriculum = *cur.value;
  std::vector<ChosenTask> history;
  for (int n = 1; n <= static_cast<int>(s.curriculum.size()); ++n) {
    const Subtask& task = s.curriculum[n - 1];
    ChatRequest tc = make_request(taskcode_prompt(spec, task, n, history), "gpt-4-turbo", 1.0,
                                  k_count, {"taskcode", n, 0, 0});
    s.designs.push_back(design_candidates(client, tc, spec, check, {5, 3}));
    StatisticsReport stats = example_stats(spec, k_count, n);
    std::vector<bool> selectable;
    for (const CandidateDesign& d : s.designs.back()) selectable.push_back(d.ok);
    ReplyParser<Decision> parse_dec = [&](const std::string& t) {
      return parse_decision(t, selectable);
    };
    auto dec =
        ask_with_repair<Decision>(client,
                                  make_request(evaluation_prompt(spec, task, n, history, stats),
                                               "gpt-4-turbo", 1.0, 1, {"evaluation", n, 0, 0}),
                                  parse_dec, 5);
    EXPECT_TRUE(dec.value.has_value()) << dec.error;
    if (!dec.value) return s;
    s.decisions.push_back(*dec.value);
    const CandidateDesign& chosen = s.designs.back()[dec.value->agent - 1];
    history.push_back(
        {task, chosen.code.reward_source, format_goal_block(spec, chosen.code.goals)});
  }
  return s;
}

TEST(Replay, ReplayingARecordedRunReproducesItExactly) {
  std::string dir = temp_dir("reproduce");
  const EnvSpec& spec = find_env_spec("ant");
  BuiltinDesigner designer(spec, {42, 5});
  RecordingClient first(designer, dir + "/run1.jsonl");
  Sequence original = run_sequence(first, spec, 3);
  ASSERT_EQ(original.curriculum.size(), 4u);
  ASSERT_EQ(original.decisions.size(), 4u);

  ReplayClient replay = ReplayClient::from_file(dir + "/run1.jsonl");
  RecordingClient second(replay, dir + "/run2.jsonl");
  Sequence replayed = run_sequence(second, spec, 3);
  EXPECT_EQ(replayed.digest(), original.digest());
  EXPECT_EQ(replay.served(), static_cast<int64_t>(read_transcript(dir + "/run1.jsonl").size()));
  std::vector<TranscriptRecord> a = read_transcript(dir + "/run1.jsonl"),
                                b = read_transcript(dir + "/run2.jsonl");
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].request_hash, b[i].request_hash) << i;
    EXPECT_EQ(a[i].responses, b[i].responses) << i;
    EXPECT_EQ(b[i].backend, "replay");
  }
}

TEST(Replay, ResumeReplaysTheOwnTranscriptAndAppendsOnlyNewExchanges) {
  std::string dir = temp_dir("resume");
  const EnvSpec& spec = find_env_spec("ant");
  BuiltinDesigner designer(spec, {5, 5});
  {
    RecordingClient full(designer, dir + "/uninterrupted.jsonl");
    run_sequence(full, spec, 2);
  }
  std::vector<TranscriptRecord> all = read_transcript(dir + "/uninterrupted.jsonl");
  ASSERT_GT(all.size(), 5u);
  // The interrupted run got through the first 4 exchanges (kill -9 after a durable append).
  std::string text = read_file(dir + "/uninterrupted.jsonl");
  size_t cut = 0;
  for (int i = 0; i < 4; ++i) cut = text.find('\n', cut) + 1;
  write_file_atomic(dir + "/run.jsonl", text.substr(0, cut));
  std::vector<TranscriptRecord> done = read_transcript(dir + "/run.jsonl");
  ReplayClient own(done, dir + "/run.jsonl", {}, &designer);
  RecordingClient resumed(own, dir + "/run.jsonl");
  resumed.set_record_replayed(false);
  resumed.set_next_seq(static_cast<int64_t>(done.size()) + 1);
  run_sequence(resumed, spec, 2);
  EXPECT_EQ(own.served(), 4);
  std::vector<TranscriptRecord> after = read_transcript(dir + "/run.jsonl");
  ASSERT_EQ(after.size(), all.size());
  for (size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(after[i].seq, static_cast<int64_t>(i) + 1);
    EXPECT_EQ(after[i].request_hash, all[i].request_hash) << i;
    EXPECT_EQ(after[i].responses, all[i].responses) << i;
  }
}

TEST(Replay, AMissIsAClearErrorNamingTheRequest) {
  std::string dir = temp_dir("miss");
  const EnvSpec& spec = find_env_spec("ant");
  BuiltinDesigner designer(spec, {0, 5});
  RecordingClient rec(designer, dir + "/t.jsonl");
  ChatRequest asked = make_request(curriculum_prompt(spec), "m", 1.0, 1, {"curriculum", 0, 0, 0});
  rec.complete(asked);
  ReplayClient replay = ReplayClient::from_file(dir + "/t.jsonl");
  ChatRequest changed = asked;
  changed.messages[1].content = "Write a curriculum for a hexapod.";
  changed.tag = {"taskcode", 2, 0, 0};
  try {
    replay.complete(changed);
    FAIL();
  } catch (const LlmError& e) {
    EXPECT_EQ(e.kind(), LlmErrorKind::kReplayMiss);
    EXPECT_EQ(std::string(e.what()),
              "replay: " + dir +
                  "/t.jsonl has no response for taskcode subtask 2 attempt 0: "
                  "\"Write a curriculum for a hexapod.\" (request hash " +
                  request_hash(changed) + ")");
  }
  // With match_tags_always a changed prompt is still answered by the record of the same tag.
  changed.tag = asked.tag;
  ReplayClient by_tag(read_transcript(dir + "/t.jsonl"), "t", {true});
  EXPECT_EQ(by_tag.complete(changed).choices.size(), 1u);
}

TEST(Replay, ATranscriptOfAnotherEnvOrConfigurationSaysWhereTheRequestsDiffer) {
  ChatRequest recorded;
  recorded.model = "gpt-4-turbo";
  recorded.messages = {{"system", "S"}, {"user", "Walk the ant\nforward."}};
  recorded.tag = {"curriculum", 0, 0, 0};
  std::vector<TranscriptRecord> records(1);
  records[0].tag = recorded.tag;
  records[0].request_hash = request_hash(recorded);
  records[0].has_request = true;
  records[0].request = recorded;
  records[0].responses = {"Task 1"};
  ReplayClient replay(records, "t.jsonl");
  auto message = [&](const ChatRequest& now) {
    try {
      replay.complete(now);
    } catch (const LlmError& e) {
      EXPECT_EQ(e.kind(), LlmErrorKind::kReplayMiss);
      return std::string(e.what());
    }
    return std::string("answered");
  };
  const std::string head =
      "replay: t.jsonl was recorded for another env or configuration: its curriculum attempt 0 "
      "request differs from this run's in ";
  const std::string tail = " (a replay needs the env, flags and prompts it was recorded with)";
  EXPECT_EQ(message(recorded), "answered");
  ChatRequest now = recorded;
  now.messages[1].content = "Walk the hexapod\nforward.";
  EXPECT_EQ(message(now), head +
                              "message 2 (user) at character 10: recorded \"Walk the ant "
                              "forward.\", this run \"Walk the hexapod forward.\"" +
                              tail);
  now.messages[1].content = std::string(100, 'x') + "ant";
  recorded.messages[1].content = std::string(100, 'x') + "hex";
  records[0].request = recorded;
  records[0].request_hash = request_hash(recorded);
  ReplayClient long_replay(records, "t.jsonl");
  try {
    long_replay.complete(now);
    FAIL();
  } catch (const LlmError& e) {
    EXPECT_EQ(std::string(e.what()), head + "message 2 (user) at character 101: recorded \"..." +
                                         std::string(30, 'x') + "hex\", this run \"..." +
                                         std::string(30, 'x') + "ant\"" + tail);
  }
  now = records[0].request;
  now.model = "qwen";
  EXPECT_EQ(message(now), head + "the model: recorded 'gpt-4-turbo', this run 'qwen'" + tail);
  now = records[0].request;
  now.temperature = 0.5;
  EXPECT_EQ(message(now), head + "the temperature: recorded 1, this run 0.5" + tail);
}

TEST(Replay, TagKeyedRecordsOrderRepeatAndSampleCount) {
  std::vector<TranscriptRecord> records(3);
  records[0].tag = {"evaluation", 1, 0, 0};
  records[0].responses = {"first"};
  records[1].tag = {"evaluation", 1, 0, 0};
  records[1].responses = {"second"};
  records[2].tag = {"taskcode", 1, 0, 0};
  records[2].responses = {"a", "b"};
  ReplayClient replay(records, "mem");
  ChatRequest r = simple_request();
  r.n = 1;
  r.tag = {"evaluation", 1, 0, 0};
  EXPECT_EQ(replay.complete(r).choices[0], "first");
  EXPECT_EQ(replay.complete(r).choices[0], "second");
  EXPECT_EQ(replay.complete(r).choices[0], "second");  // the last one repeats
  r.tag = {"taskcode", 1, 0, 0};
  r.n = 2;
  EXPECT_EQ(replay.complete(r).choices, (std::vector<std::string>{"a", "b"}));
  r.n = 1;
  EXPECT_EQ(replay.complete(r).choices, (std::vector<std::string>{"a"}));
  r.n = 3;
  try {
    replay.complete(r);
    FAIL();
  } catch (const LlmError& e) {
    EXPECT_STREQ(e.what(),
                 "replay: mem answers taskcode subtask 1 attempt 0 with 2 response(s) but the "
                 "request asks for 3");
  }
}

TEST(Replay, MissesGoToTheFallbackWhenThereIsOne) {
  const EnvSpec& spec = find_env_spec("ant");
  BuiltinDesigner designer(spec, {0, 5});
  std::vector<TranscriptRecord> records(1);
  records[0].tag = {"curriculum", 0, 0, 0};
  records[0].responses = {"Task 1\nName: A\nDescription: a\nReason: r\n"};
  ReplayClient replay(records, "mem", {}, &designer);
  ChatRequest cur = make_request(curriculum_prompt(spec), "m", 1.0, 1, {"curriculum", 0, 0, 0});
  EXPECT_EQ(replay.complete(cur).choices[0], records[0].responses[0]);
  ChatRequest tc = make_request(taskcode_prompt(spec, {"A", "a", "r", true}, 1, {}), "m", 1.0, 2,
                                {"taskcode", 1, 0, 0});
  EXPECT_EQ(replay.complete(tc).choices[1], builtin_task_code_reply(spec, {0, 5}, 1, 2, false));
  EXPECT_EQ(replay.served(), 1);
  EXPECT_EQ(replay.backend(), "builtin");
}

TEST(LlmBackends, FactoryByName) {
  const EnvSpec& spec = find_env_spec("ant");
  EXPECT_EQ(make_llm_client("builtin", spec, {})->label(), "builtin designer (no LLM)");
  std::string transcript = std::string(CURRICULLM_SOURCE_DIR) + "/data/transcripts/ant.jsonl";
  EXPECT_EQ(make_llm_client("replay:" + transcript, spec, {})->label(), "replay of " + transcript);
  try {
    make_llm_client("gpt", spec, {});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "unknown --llm 'gpt' (expected builtin, openai or replay:PATH)");
  }
  EXPECT_THROW(make_llm_client("replay:", spec, {}), std::invalid_argument);
  EXPECT_THROW(make_llm_client("replay:/nonexistent/t.jsonl", spec, {}), std::runtime_error);
  ::setenv("OPENAI_BASE_URL", "http://127.0.0.1:8000/v1", 1);
  LlmBackendOptions o;
  o.model = "qwen";
  EXPECT_EQ(make_llm_client("openai", spec, o)->label(),
            "openai-compatible qwen at http://127.0.0.1:8000/v1");
  o.timeout_s = 7;  // --llm-timeout
  o.tries = 2;      // --llm-tries
  auto client = make_llm_client("openai", spec, o);
  const OpenAiOptions& openai = dynamic_cast<const OpenAiClient&>(*client).options();
  EXPECT_EQ(openai.total_timeout_ms, 7000);
  EXPECT_EQ(openai.retry.max_attempts, 2);
  ::unsetenv("OPENAI_BASE_URL");
}

// ---------------------------------------------------------------------------------------------
// data/transcripts/ant.jsonl
// ---------------------------------------------------------------------------------------------

TEST(HandWrittenAntTranscript, AnswersTheWholeSequenceThroughTheParsers) {
  const EnvSpec& spec = find_env_spec("ant");
  std::string path = std::string(CURRICULLM_SOURCE_DIR) + "/data/transcripts/ant.jsonl";
  std::vector<TranscriptRecord> records = read_transcript(path);
  for (const TranscriptRecord& r : records) EXPECT_TRUE(r.request_hash.empty());  // tag-keyed
  ReplayClient replay(records, path);
  std::vector<std::string> lint;
  TaskCodeCheck check = [&](const TaskCode& code) {
    return testing::sandbox_violations(code.reward_source);
  };
  Sequence s = run_sequence(replay, spec, 3, check);
  ASSERT_EQ(s.curriculum.size(), 4u);
  EXPECT_EQ(s.curriculum[0].name, "Stable standing");
  EXPECT_EQ(s.curriculum[3].name, "Original task");
  ASSERT_EQ(s.designs.size(), 4u);
  std::vector<std::string> sources;
  for (size_t n = 0; n < s.designs.size(); ++n) {
    ASSERT_EQ(s.designs[n].size(), 3u);
    for (const CandidateDesign& d : s.designs[n]) {
      EXPECT_TRUE(d.ok) << "subtask " << n + 1 << " sample " << d.sample << ": " << d.failure;
      sources.push_back(d.code.reward_source);
    }
  }
  // Subtask 2, sample 3 asked for lin_vel_x up to 1.5 and was repaired once.
  const CandidateDesign& repaired = s.designs[1][2];
  ASSERT_EQ(repaired.attempts.size(), 2u);
  EXPECT_EQ(repaired.attempts[0].error,
            "goal 'lin_vel_x': range [0, 1.5] exceeds the outer bounds [-1, 1]");
  EXPECT_FLOAT_EQ(repaired.code.goals.hi[0], 0.5f);
  // Goal ranges as written (subtask 4 sample 3 gives only lin_vel_x: the rest keep the target).
  EXPECT_EQ(s.designs[0][0].code.goals.hi, (std::vector<float>{0, 0, 0}));
  EXPECT_EQ(s.designs[2][1].code.goals.lo, (std::vector<float>{-0.6f, -0.6f, -0.6f}));
  EXPECT_EQ(s.designs[3][2].code.goal_given, (std::vector<bool>{true, false, false}));
  EXPECT_EQ(s.designs[3][2].code.goals.lo, spec.target_ranges().lo);
  std::vector<int> agents;
  for (const Decision& d : s.decisions) agents.push_back(d.agent);
  EXPECT_EQ(agents, (std::vector<int>{1, 2, 1, 3}));
  EXPECT_EQ(replay.served(), static_cast<int64_t>(records.size()));  // every record used
  EXPECT_EQ(testing::compile_snippets(spec.schema, sources), "");
}

}  // namespace
}  // namespace curricullm
