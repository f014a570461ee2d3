// The OpenAI-compatible client against a loopback server: the request it sends, n with top-up,
// and the fault matrix (429 + Retry-After, 5xx, 408/409, a hang, malformed JSON, connection
// refused, 400/401/403/404, insufficient_quota, a reply without a code block). Each case
// survives or fails clearly, and the number of requests is exact (nothing is repeated after a
// success). Delays are recorded by an injected sleep, so nothing waits.
#include <gtest/gtest.h>

#include <rapidjson/document.h>

#include <vector>

#include "curriculum/openai_client.h"
#include "curriculum/prompts.h"
#include "curriculum/repair.h"
#include "robots/registry.h"
#include "tests/support/test_http_server.h"

namespace curricullm {
namespace {

using testing::chat_completion_reply;
using testing::error_reply;
using testing::HttpReply;
using testing::TestHttpServer;

struct Fixture {
  TestHttpServer server;
  std::vector<int> sleeps;
  std::vector<std::string> logs;

  OpenAiOptions options() {
    OpenAiOptions o;
    o.base_url = server.base_url();
    o.api_key = "sk-test";
    o.model = "test-model";
    o.connect_timeout_ms = 2000;
    o.total_timeout_ms = 5000;
    o.retry.max_attempts = 4;
    o.retry.base_delay_ms = 100;
    o.retry.max_delay_ms = 1000;
    o.retry.jitter = 0.25;
    o.retry.max_retry_after_ms = 3000;
    o.sleep = [this](int ms) { sleeps.push_back(ms); };
    o.log = [this](const std::string& line) { logs.push_back(line); };
    return o;
  }
};

ChatRequest request(int n = 1) {
  ChatRequest r;
  r.model = "gpt-test";
  r.messages = {{"system", "You are a test."}, {"user", "Say \"ok\".\nThanks"}};
  r.temperature = 0.7;
  r.n = n;
  r.tag = {"taskcode", 2, 0, 0};
  return r;
}

rapidjson::Document body_of(const testing::HttpRequest& r) {
  rapidjson::Document d;
  d.Parse(r.body.c_str());
  return d;
}

TEST(OpenAiClient, SendsAChatCompletionRequest) {
  Fixture f;
  f.server.script(chat_completion_reply({"hello"}, 12, 3));
  OpenAiClient client(f.options());
  ChatResponse r = client.complete(request());
  ASSERT_EQ(r.choices, std::vector<std::string>{"hello"});
  EXPECT_EQ(r.usage.prompt_tokens, 12);
  EXPECT_EQ(r.usage.completion_tokens, 3);
  EXPECT_EQ(r.usage.total_tokens, 15);
  EXPECT_EQ(r.http_calls, 1);
  auto reqs = f.server.requests();
  ASSERT_EQ(reqs.size(), 1u);
  EXPECT_EQ(reqs[0].method, "POST");
  EXPECT_EQ(reqs[0].path, "/v1/chat/completions");
  EXPECT_EQ(reqs[0].headers["authorization"], "Bearer sk-test");
  EXPECT_EQ(reqs[0].headers["content-type"], "application/json");
  rapidjson::Document d = body_of(reqs[0]);
  ASSERT_TRUE(d.IsObject());
  EXPECT_STREQ(d["model"].GetString(), "gpt-test");
  EXPECT_DOUBLE_EQ(d["temperature"].GetDouble(), 0.7);
  EXPECT_EQ(d["n"].GetInt(), 1);
  ASSERT_EQ(d["messages"].Size(), 2u);
  EXPECT_STREQ(d["messages"][1]["role"].GetString(), "user");
  EXPECT_STREQ(d["messages"][1]["content"].GetString(), "Say \"ok\".\nThanks");
  EXPECT_TRUE(f.sleeps.empty());
}

TEST(OpenAiClient, NoAuthorizationHeaderWithoutAKeyAndDefaultModel) {
  Fixture f;
  OpenAiOptions o = f.options();
  o.api_key.clear();
  OpenAiClient client(o);
  ChatRequest r = request();
  r.model.clear();
  EXPECT_EQ(client.complete(r).choices[0], "ok");  // the default handler
  auto reqs = f.server.requests();
  ASSERT_EQ(reqs.size(), 1u);
  EXPECT_EQ(reqs[0].headers.count("authorization"), 0u);
  EXPECT_STREQ(body_of(reqs[0])["model"].GetString(), "test-model");
}

TEST(OpenAiClient, NSamplesInOneCall) {
  Fixture f;
  f.server.script(chat_completion_reply({"a", "b", "c"}));
  OpenAiClient client(f.options());
  ChatResponse r = client.complete(request(3));
  EXPECT_EQ(r.choices, (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(f.server.request_count(), 1);
}

TEST(OpenAiClient, TopsUpWhenTheServerReturnsFewerChoices) {
  Fixture f;
  f.server.script(chat_completion_reply({"a"}, 10, 1));
  f.server.script(chat_completion_reply({"b"}, 10, 1));
  f.server.script(chat_completion_reply({"c"}, 10, 1));
  OpenAiClient client(f.options());
  ChatResponse r = client.complete(request(3));
  EXPECT_EQ(r.choices, (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(r.usage.total_tokens, 33);
  auto reqs = f.server.requests();
  ASSERT_EQ(reqs.size(), 3u);  // asked for 3, then the 2 missing, then the last one
  EXPECT_EQ(body_of(reqs[0])["n"].GetInt(), 3);
  EXPECT_EQ(body_of(reqs[1])["n"].GetInt(), 2);
  EXPECT_EQ(body_of(reqs[2])["n"].GetInt(), 1);
  // More choices than asked are cut to n.
  f.server.script(chat_completion_reply({"x", "y", "z"}));
  EXPECT_EQ(client.complete(request(2)).choices, (std::vector<std::string>{"x", "y"}));
}

TEST(OpenAiClient, ZeroChoicesIsAClearFailure) {
  Fixture f;
  f.server.script(chat_completion_reply({}));
  OpenAiClient client(f.options());
  try {
    client.complete(request(2));
    FAIL();
  } catch (const LlmError& e) {
    EXPECT_EQ(e.kind(), LlmErrorKind::kBadResponse);
    EXPECT_STREQ(e.what(), "openai: taskcode subtask 2 attempt 0: the server returned no choices");
  }
  EXPECT_EQ(f.server.request_count(), 1);
}

// A reply body over the limit is refused at once (no retry, no unbounded memory); re-asks
// resend a huge rejected reply cut to kMaxResentReplyBytes.
TEST(OpenAiClient, OversizedRepliesAreRefusedAndResentRepliesCut) {
  Fixture f;
  f.server.script(chat_completion_reply({std::string(3000, 'x')}));
  OpenAiOptions o = f.options();
  o.max_reply_bytes = 2000;
  OpenAiClient client(o);
  try {
    client.complete(request());
    FAIL();
  } catch (const LlmError& e) {
    EXPECT_EQ(e.kind(), LlmErrorKind::kBadResponse);
    EXPECT_EQ(std::string(e.what()), "openai: taskcode subtask 2 attempt 0: the reply from " +
                                         f.server.base_url() +
                                         "/chat/completions is larger than 2000 bytes; refused");
  }
  EXPECT_EQ(f.server.request_count(), 1);
  ChatRequest next = reask_request(request(), std::string(50000, 'y'), "no code block", 1, 1);
  ASSERT_EQ(next.messages.size(), 4u);
  EXPECT_EQ(next.messages[2].content.size(),
            kMaxResentReplyBytes + std::string("\n[... cut: the reply had 50000 bytes]").size());
  EXPECT_EQ(reask_request(request(), "short", "again", 1, 1).messages[2].content, "short");
}

TEST(OpenAiClient, RateLimitHonoursRetryAfterWithACap) {
  Fixture f;
  f.server.script(error_reply(429, "Rate limit reached", "rate_limit_exceeded", "2"));
  f.server.script(error_reply(429, "Rate limit reached", "rate_limit_exceeded", "600"));
  f.server.script(chat_completion_reply({"done"}));
  OpenAiClient client(f.options());
  ChatResponse r = client.complete(request());
  EXPECT_EQ(r.choices[0], "done");
  EXPECT_EQ(r.http_calls, 3);
  EXPECT_EQ(f.server.request_count(), 3);
  EXPECT_EQ(f.sleeps, (std::vector<int>{2000, 3000}));  // 600 s capped at max_retry_after_ms
  ASSERT_EQ(f.logs.size(), 2u);
  EXPECT_NE(f.logs[0].find("HTTP 429"), std::string::npos) << f.logs[0];
  EXPECT_NE(f.logs[0].find("retrying in 2000 ms"), std::string::npos) << f.logs[0];
}

TEST(OpenAiClient, ServerErrorsBackOffExponentiallyWithJitter) {
  Fixture f;
  f.server.script(error_reply(500, "boom"));
  f.server.script(error_reply(503, "overloaded"));
  f.server.script(error_reply(502, "bad gateway"));
  f.server.script(chat_completion_reply({"fine"}));
  OpenAiClient client(f.options());
  EXPECT_EQ(client.complete(request()).choices[0], "fine");
  EXPECT_EQ(f.server.request_count(), 4);
  ASSERT_EQ(f.sleeps.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    double base = 100.0 * (1 << i);
    EXPECT_GE(f.sleeps[i], base * 0.75 - 1) << i;
    EXPECT_LE(f.sleeps[i], base * 1.25 + 1) << i;
  }
  // Same jitter seed => same delays.
  Fixture g;
  g.server.script(error_reply(500, "boom"));
  g.server.script(error_reply(503, "overloaded"));
  g.server.script(error_reply(502, "bad gateway"));
  OpenAiClient again(g.options());
  again.complete(request());
  EXPECT_EQ(g.sleeps, f.sleeps);
}

TEST(OpenAiClient, Retries408And409) {
  Fixture f;
  f.server.script(error_reply(408, "timeout"));
  f.server.script(error_reply(409, "conflict"));
  OpenAiClient client(f.options());
  EXPECT_EQ(client.complete(request()).choices[0], "ok");
  EXPECT_EQ(f.server.request_count(), 3);
}

TEST(OpenAiClient, PersistentServerErrorsFailAfterMaxAttempts) {
  Fixture f;
  OpenAiClient client(f.options());
  for (int i = 0; i < 4; ++i) f.server.script(error_reply(500, "still broken"));
  try {
    client.complete(request());
    FAIL();
  } catch (const LlmError& e) {
    EXPECT_EQ(e.kind(), LlmErrorKind::kUnavailable);
    EXPECT_EQ(std::string(e.what()),
              "openai: taskcode subtask 2 attempt 0 failed after 4 tries: HTTP 500 from " +
                  f.server.base_url() + "/chat/completions: still broken");
  }
  EXPECT_EQ(f.server.request_count(), 4);
  EXPECT_EQ(f.sleeps.size(), 3u);
}

TEST(OpenAiClient, AHangTimesOutAndIsRetried) {
  Fixture f;
  HttpReply hang;
  hang.hang = true;
  f.server.script(hang);
  f.server.script(chat_completion_reply({"after the hang"}));
  OpenAiOptions o = f.options();
  o.total_timeout_ms = 300;
  OpenAiClient client(o);
  EXPECT_EQ(client.complete(request()).choices[0], "after the hang");
  EXPECT_EQ(f.server.request_count(), 2);
  ASSERT_EQ(f.logs.size(), 1u);
  EXPECT_NE(f.logs[0].find("imed out"), std::string::npos) << f.logs[0];
}

TEST(OpenAiClient, AWaitingCallReportsItsStatus) {
  Fixture f;
  HttpReply slow = chat_completion_reply({"late"});
  slow.delay_ms = 3500;
  f.server.script(slow);
  OpenAiOptions o = f.options();
  o.waiting_status_every_ms = 1000;
  OpenAiClient client(o);
  EXPECT_EQ(client.complete(request()).choices[0], "late");
  const std::string head = "openai: waiting for taskcode subtask 2 attempt 0 from " +
                           f.server.base_url() + "/chat/completions: ";
  const std::string tail = " s of at most 5 s (try 1 of 4)";
  ASSERT_GE(f.logs.size(), 2u);
  int last = 0;
  for (const std::string& line : f.logs) {
    ASSERT_EQ(line.substr(0, head.size()), head) << line;
    ASSERT_GT(line.size(), head.size() + tail.size()) << line;
    ASSERT_EQ(line.substr(line.size() - tail.size()), tail) << line;
    int seconds = std::stoi(line.substr(head.size()));
    EXPECT_GT(seconds, last) << line;  // one report per elapsed interval, rising
    last = seconds;
  }
}

// Which progress calls report, on made-up times (the loopback test above cannot pin them: curl's
// progress calls come when the machine gets to them).
TEST(OpenAiClient, TheWaitingStatusReportsOncePerIntervalReached) {
  long next = 1000;
  std::vector<long> reported;
  for (long waited : {0L, 400L, 999L, 1000L, 1500L, 1999L, 2001L, 4700L, 4800L, 5000L})
    if (waiting_report_due(waited, 1000, next)) reported.push_back(waited);
  EXPECT_EQ(reported, (std::vector<long>{1000, 2001, 4700, 5000}));  // 4700: once, not 3 times
  EXPECT_EQ(next, 6000);
}

TEST(OpenAiClient, MalformedJsonIsRetriedThenFailsClearly) {
  Fixture f;
  HttpReply garbage;
  garbage.body = "{\"choices\": [ {\"message\": ";
  f.server.script(garbage);
  f.server.script(chat_completion_reply({"valid"}));
  OpenAiClient client(f.options());
  EXPECT_EQ(client.complete(request()).choices[0], "valid");
  EXPECT_EQ(f.server.request_count(), 2);
  for (int i = 0; i < 4; ++i) f.server.script(garbage);
  try {
    client.complete(request());
    FAIL();
  } catch (const LlmError& e) {
    EXPECT_EQ(e.kind(), LlmErrorKind::kBadResponse);
    EXPECT_NE(std::string(e.what()).find("failed after 4 tries: the response is not valid JSON"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(f.server.request_count(), 6);
}

TEST(OpenAiClient, DroppedConnectionIsRetried) {
  Fixture f;
  HttpReply drop;
  drop.close_without_reply = true;
  f.server.script(drop);
  OpenAiClient client(f.options());
  EXPECT_EQ(client.complete(request()).choices[0], "ok");
  EXPECT_EQ(f.server.request_count(), 2);
}

TEST(OpenAiClient, ClientErrorsFailImmediately) {
  struct Case {
    int status;
    const char* message;
    const char* hint;
  };
  for (Case c :
       {Case{400, "Invalid 'messages'", ""},
        Case{401, "Incorrect API key provided", " (check OPENAI_API_KEY)"},
        Case{403, "Country not supported", ""},
        Case{404, "The model 'gpt-9' does not exist", " (check OPENAI_BASE_URL and --model)"}}) {
    Fixture f;
    f.server.script(error_reply(c.status, c.message, "invalid_request_error"));
    OpenAiClient client(f.options());
    try {
      client.complete(request());
      FAIL() << c.status;
    } catch (const LlmError& e) {
      EXPECT_EQ(e.kind(), LlmErrorKind::kRejected);
      EXPECT_EQ(e.http_status(), c.status);
      EXPECT_EQ(std::string(e.what()), "openai: HTTP " + std::to_string(c.status) + " from " +
                                           f.server.base_url() + "/chat/completions: " + c.message +
                                           c.hint);
    }
    EXPECT_EQ(f.server.request_count(), 1) << c.status;
    EXPECT_TRUE(f.sleeps.empty());
  }
}

TEST(OpenAiClient, InsufficientQuotaIsNotRetried) {
  Fixture f;
  f.server.script(error_reply(429, "You exceeded your current quota", "insufficient_quota", "1"));
  OpenAiClient client(f.options());
  try {
    client.complete(request());
    FAIL();
  } catch (const LlmError& e) {
    EXPECT_EQ(e.kind(), LlmErrorKind::kQuota);
    EXPECT_NE(std::string(e.what()).find("You exceeded your current quota (insufficient_quota: "
                                         "retrying cannot help)"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(f.server.request_count(), 1);
  EXPECT_TRUE(f.sleeps.empty());
}

TEST(OpenAiClient, ConnectionRefusedFailsAfterMaxAttempts) {
  int port;
  {
    TestHttpServer closed;  // take a free port, then close it
    port = closed.port();
  }
  OpenAiOptions o;
  o.base_url = "http://127.0.0.1:" + std::to_string(port) + "/v1/";  // trailing slash tolerated
  o.retry.max_attempts = 3;
  o.retry.base_delay_ms = 10;
  std::vector<int> sleeps;
  o.sleep = [&](int ms) { sleeps.push_back(ms); };
  OpenAiClient client(o);
  try {
    client.complete(request());
    FAIL();
  } catch (const LlmError& e) {
    EXPECT_EQ(e.kind(), LlmErrorKind::kUnavailable);
    EXPECT_NE(std::string(e.what()).find("failed after 3 tries: "), std::string::npos) << e.what();
  }
  EXPECT_EQ(sleeps.size(), 2u);
}

TEST(OpenAiClient, MissingKeyForTheOpenAiEndpointIsAConfigurationError) {
  ::unsetenv("OPENAI_API_KEY");
  ::unsetenv("OPENAI_BASE_URL");
  try {
    openai_options_from_environment("gpt-4-turbo");
    FAIL();
  } catch (const LlmError& e) {
    EXPECT_EQ(e.kind(), LlmErrorKind::kConfiguration);
    EXPECT_NE(std::string(e.what()).find("OPENAI_API_KEY is not set"), std::string::npos);
  }
  ::setenv("OPENAI_BASE_URL", "http://127.0.0.1:11434/v1", 1);  // e.g. Ollama: no key needed
  OpenAiOptions o = openai_options_from_environment("llama3");
  EXPECT_EQ(o.base_url, "http://127.0.0.1:11434/v1");
  EXPECT_EQ(o.model, "llama3");
  ::setenv("OPENAI_API_KEY", "sk-x", 1);
  EXPECT_EQ(openai_options_from_environment("").api_key, "sk-x");
  EXPECT_EQ(openai_options_from_environment("").model, "gpt-4-turbo");
  ::unsetenv("OPENAI_API_KEY");
  ::unsetenv("OPENAI_BASE_URL");
}

TEST(OpenAiClient, AReplyWithoutACodeBlockIsReaskedWithTheError) {
  Fixture f;
  const EnvSpec& spec = find_env_spec("ant");
  f.server.script(chat_completion_reply({"Sure! The reward should track the command."}));
  f.server.script(chat_completion_reply(
      {"```cpp\nfloat reward_curriculum(const State& s) { return s.is_alive; }\n```\n"
       "```goal\nlin_vel_x: [-0.5, 0.5]\n```\n"}));
  OpenAiClient client(f.options());
  ReplyParser<TaskCode> parse = [&](const std::string& t) { return parse_task_code(t, spec); };
  Repaired<TaskCode> r = ask_with_repair<TaskCode>(client, request(), parse, 5);
  ASSERT_TRUE(r.value.has_value()) << r.error;
  EXPECT_FLOAT_EQ(r.value->goals.hi[0], 0.5f);
  ASSERT_EQ(r.attempts.size(), 2u);
  EXPECT_EQ(f.server.request_count(), 2);  // no request after the success
  rapidjson::Document second = body_of(f.server.requests()[1]);
  ASSERT_EQ(second["messages"].Size(), 4u);
  EXPECT_STREQ(second["messages"][2]["role"].GetString(), "assistant");
  EXPECT_STREQ(second["messages"][2]["content"].GetString(),
               "Sure! The reward should track the command.");
  EXPECT_EQ(std::string(second["messages"][3]["content"].GetString()),
            parse_repair_message(r.attempts[0].error));
  EXPECT_NE(r.attempts[0].error.find("no ```cpp code block containing reward_curriculum found"),
            std::string::npos);
}

}  // namespace
}  // namespace curricullm
