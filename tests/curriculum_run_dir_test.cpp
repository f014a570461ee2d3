// The run directory: layout, atomic files, the progress file resume reads, the history rebuilt
// from disk, and what an interrupted run leaves behind.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>

#include "core/io.h"
#include "curriculum/builtin_designer.h"
#include "curriculum/json_util.h"
#include "curriculum/run_dir.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

namespace fs = std::filesystem;

std::string fresh(const std::string& name) {
  std::string d = ::testing::TempDir() + "curricullm_rundir_" + name;
  fs::remove_all(d);
  return d;
}

RunConfig config() {
  RunConfig c;
  c.env = "ant";
  c.llm = "replay:data/transcripts/ant.jsonl";
  c.samples = 3;
  c.num_envs = 256;
  c.steps_per_subtask = 100000;
  c.seed = 18446744073709551615ull;
  c.created = "2025-01-02T03:04:05Z";
  return c;
}

CandidateDesign design(const EnvSpec& spec, int subtask, int sample) {
  CandidateDesign d;
  d.sample = sample;
  auto code = parse_task_code(builtin_task_code_reply(spec, {0, 5}, subtask, sample, false), spec);
  d.code = *code.value;
  d.ok = true;
  return d;
}

// RapidJSON 1.1.0 read "0e-70" as 1.7e+243 (found by fuzz/fuzz_run_json); every JSON file of a
// run goes through json_parse.
TEST(JsonParse, ZerosWrittenWithAFractionOrAnExponentAreZero) {
  auto value = [](const std::string& text) {
    rapidjson::Document d;
    json_parse(d, text, "t.json");
    return d;
  };
  for (const char* zero : {"0e-70", "0.0e-22", "0E-30", "0e+70", "0.00000000000000000000000000000",
                           "[0e-70]", "{\"a\": 0.000e-30}"}) {
    SCOPED_TRACE(zero);
    rapidjson::Document d = value(zero);
    const rapidjson::Value& v = d.IsArray() ? d[0] : d.IsObject() ? d["a"] : d;
    EXPECT_EQ(v.GetDouble(), 0.0);
    EXPECT_FALSE(std::signbit(v.GetDouble()));
  }
  EXPECT_TRUE(std::signbit(value("-0e-70").GetDouble()));
  EXPECT_EQ(value("-0e-70").GetDouble(), 0.0);
  EXPECT_EQ(value("1.5e-3").GetDouble(), 1.5e-3);  // other numbers as before
  EXPECT_EQ(value("0.1").GetDouble(), 0.1);
  EXPECT_EQ(std::string(value("\"0e-70\"").GetString()), "0e-70");  // strings untouched
  EXPECT_EQ(std::string(value("[\"a\\\"0e-70\"]")[0].GetString()), "a\"0e-70");
  for (const char* invalid : {"[00e-70]", "[0e3e-75]", "[-0e3.5]", "[0.0e]"}) {
    SCOPED_TRACE(invalid);  // invalid numbers stay invalid
    try {
      value(invalid);
      FAIL();
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("t.json: not valid JSON"), std::string::npos)
          << e.what();
    }
  }
}

// RapidJSON 1.1.0's own number conversion wrapped significands past 2^64 and overflowed on huge
// exponents (found by fuzz/fuzz_run_json, fuzz_transcript); json_parse converts numbers itself.
TEST(JsonParse, NumbersAreConvertedExactlyWhateverTheirLength) {
  auto value = [](const std::string& text) {
    rapidjson::Document d;
    json_parse(d, text, "t.json");
    return d;
  };
  EXPECT_EQ(value("123456789012345678901234567890").GetDouble(), 1.2345678901234568e29);
  EXPECT_EQ(value("0.1000000000000000000000000000000000000001").GetDouble(), 0.1);
  EXPECT_EQ(value("1e-99999999999999999999").GetDouble(), 0.0);
  EXPECT_EQ(value("4.9406564584124654e-324").GetDouble(), 4.9406564584124654e-324);
  EXPECT_EQ(value("1.7976931348623157e308").GetDouble(), 1.7976931348623157e308);
  EXPECT_EQ(value("-9223372036854775808").GetInt64(), INT64_MIN);
  EXPECT_TRUE(value("18446744073709551615").IsUint64());
  EXPECT_EQ(value("18446744073709551615").GetUint64(), UINT64_MAX);
  EXPECT_FALSE(value("18446744073709551616").IsUint64());
  EXPECT_EQ(value("18446744073709551616").GetDouble(), 18446744073709551616.0);
  EXPECT_TRUE(value("7").IsInt());
  EXPECT_TRUE(value("-7").IsInt());
  EXPECT_EQ(value("{\"a\": [1, 2.5, \"3\"]}")["a"][2].GetString(), std::string("3"));
  for (auto [too_big, offset] : {std::pair{"1e400", "0"}, {"[1, -2e99999999999999999999]", "4"}}) {
    SCOPED_TRACE(too_big);
    try {
      value(too_big);
      FAIL();
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()),
                std::string("t.json: not valid JSON (Number too big to be stored in double. at "
                            "offset ") +
                    offset + ")");
    }
  }
  rapidjson::Document kept;
  kept.SetInt(5);
  EXPECT_EQ(json_try_parse(kept, "[1,"), "Invalid value. at offset 3");
  EXPECT_EQ(kept.GetInt(), 5);
}

// Found by fuzz/fuzz_run_json: a number where a subtask object belongs reached RapidJSON's
// FindMember on a non-object (undefined; its assertion is compiled out).
TEST(JsonGet, AValueThatIsNotAnObjectIsAnErrorNamingTheKey) {
  try {
    parse_run_progress("{\"version\": 1, \"subtasks\": [9999000000000.99999]}", "p.json");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "p.json: expected an object with \"subtask\", got a number");
  }
  rapidjson::Document d;
  json_parse(d, "[[1], \"a\", null, true]", "t.json");
  const char* got[] = {"an array", "a string", "null", "true or false"};
  for (int i = 0; i < 4; ++i) {
    try {
      json_get_int(d[i], "k", "t.json", 0);
      FAIL();
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()),
                std::string("t.json: expected an object with \"k\", got ") + got[i]);
    }
  }
}

TEST(RunConfig, JsonRoundTripAndDefaultName) {
  RunConfig c = config();
  RunConfig back = parse_run_config(run_config_json(c), "config.json");
  EXPECT_EQ(run_config_json(back), run_config_json(c));
  EXPECT_EQ(back.seed, c.seed);
  EXPECT_EQ(back.llm, c.llm);
  EXPECT_EQ(default_run_name(c, 1700000000),
            "ant__curricullm__18446744073709551615__20231114-221320");
  try {
    parse_run_config("{\"method\": \"human\"}", "x/config.json");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "x/config.json: missing \"env\"");
  }
}

// Methods, algorithms and protocols are typed; their names are spelled once, and config.json
// names a value outside them with the key and the choices.
TEST(RunConfig, NamedChoicesRoundTripAndAnUnknownNameInConfigJsonIsNamed) {
  for (const std::string& name : method_names()) EXPECT_EQ(method_name(*parse_method(name)), name);
  for (const std::string& name : algo_names()) EXPECT_EQ(algo_name(*parse_algo(name)), name);
  for (const std::string& name : protocol_names())
    EXPECT_EQ(protocol_name(*find_protocol(name)), name);
  EXPECT_FALSE(parse_method("HER"));
  EXPECT_FALSE(parse_algo("td3"));
  EXPECT_EQ(method_from_flag("--method", "human-alive"), Method::kHumanAlive);
  RunConfig c;
  c.env = "ant";
  std::string json = run_config_json(c);
  EXPECT_EQ(parse_run_config(json, "config.json").algo, std::nullopt);  // not given stays so
  EXPECT_EQ(parse_run_config(json, "config.json").samples, std::nullopt);
  const std::string method = "\"method\": \"curricullm\"";
  ASSERT_NE(json.find(method), std::string::npos);
  json.replace(json.find(method), method.size(), "\"method\": \"random\"");
  try {
    parse_run_config(json, "config.json");
    ADD_FAILURE() << "accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(),
                 "config.json: \"method\" is 'random' (expected curricullm, zeroshot, human, "
                 "human-alive, sac, her)");
  }
}

std::string read_error(const std::function<void()>& read) {
  try {
    read();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(RunDir, CandidateRecordsRoundTripAndABrokenFieldIsNamed) {
  const EnvSpec& spec = find_env_spec("ant");
  std::string root = fresh("records");
  RunDir dir = RunDir::create(root, config());
  auto curriculum = parse_curriculum(builtin_curriculum_reply(spec, 5));
  dir.write_curriculum(*curriculum.value);
  CandidateStatistics failed;
  failed.agent = 3;
  failed.failed = true;
  failed.failure = "the policy diverged";
  failed.episode_length = {0, 0};
  dir.write_candidate_stats(1, 3, failed);
  CandidateStatistics back = dir.read_candidate_stats(1, 3);
  EXPECT_TRUE(back.failed);
  EXPECT_EQ(back.failure, "the policy diverged");
  EXPECT_TRUE(back.terminations.empty() && back.metrics.empty() && back.variables.empty());
  EXPECT_EQ(
      read_file(dir.candidate_file(1, 3, "stats.json")),
      "{\n    \"agent\": 3,\n    \"failed\": true,\n    \"failure\": \"the policy diverged\",\n"
      "    \"episodes\": 0,\n    \"episode_length\": [\n        0.0,\n        0.0\n    ],\n"
      "    \"terminations\": {},\n    \"has_success\": false,\n    \"success_rate\": 0.0,\n"
      "    \"metrics\": {},\n    \"variables\": {}\n}\n");
  const std::string stats = dir.candidate_file(1, 2, "stats.json");
  auto stats_error = [&](const std::string& json) {
    write_file_atomic(stats, json);
    return read_error([&] { dir.read_candidate_stats(1, 2); });
  };
  // An older file without "agent" or the keyed blocks reads as agent k with none of them.
  write_file_atomic(stats, "{\"episode_length\": [5, 1]}");
  back = dir.read_candidate_stats(1, 2);
  EXPECT_EQ(back.agent, 2);
  EXPECT_EQ(back.episode_length.mean, 5);
  EXPECT_EQ(stats_error("{\"episode_length\": [5]}"),
            stats + ": \"episode_length\" is not a [mean, std] pair");
  EXPECT_EQ(stats_error("{\"episode_length\": [5, 1], \"metrics\": [1]}"),
            stats + ": \"metrics\" is not an object");
  EXPECT_EQ(stats_error("{\"episode_length\": [5, 1], \"terminations\": {\"timeout\": \"x\"}}"),
            stats + ": \"timeout\" is not a number");
  EXPECT_EQ(stats_error("{\"episode_length\": [5, 1], \"variables\": {\"command\": 3}}"),
            stats + ": \"command\" is not an array");
  EXPECT_EQ(stats_error("{\"episode_length\": [5, 1], \"variables\": {\"command\": [[1, 2], 3]}}"),
            stats + ": \"command\" is not a [mean, std] pair");
  EXPECT_EQ(stats_error("[]"), stats + ": not a JSON object");

  dir.write_candidate_design(1, design(spec, 1, 1), spec, true);
  const std::string goal = dir.candidate_file(1, 1, "goal.json");
  EXPECT_EQ(read_file(goal).rfind("{\n    \"goals\": [\n        {\n            \"name\": "
                                  "\"lin_vel_x\",\n            \"lo\": 0.0,",
                                  0),
            0u);
  auto goal_error = [&](const std::string& json) {
    write_file_atomic(goal, json);
    return read_error([&] { dir.read_candidate_task_code(1, 1, spec); });
  };
  // A file written before "given" existed: every range was the LLM's.
  write_file_atomic(goal, "{\"goals\": [{\"name\": \"lin_vel_y\", \"lo\": -0.5, \"hi\": 0.5}]}");
  TaskCode code = dir.read_candidate_task_code(1, 1, spec);
  EXPECT_EQ(code.goals.lo, (std::vector<float>{-1, -0.5f, -1}));
  EXPECT_EQ(code.goal_given, (std::vector<bool>{true, false, false}));
  EXPECT_EQ(goal_error("{\"goals\": {}}"), goal + ": \"goals\" is not an array");
  EXPECT_EQ(goal_error("{\"goals\": [{\"name\": \"lin_vel_y\", \"lo\": \"x\"}]}"),
            goal + ": \"lo\" is not a number");
  EXPECT_EQ(goal_error("{\"goals\": [{\"name\": \"speed\", \"lo\": 0, \"hi\": 1}]}")
                .rfind(goal + ": ", 0),
            0u);
}

TEST(RunDir, LayoutAndProgressOfACompleteSubtask) {
  const EnvSpec& spec = find_env_spec("ant");
  std::string root = fresh("layout");
  RunDir dir = RunDir::create(root, config());
  EXPECT_TRUE(file_exists(root + "/config.json"));
  EXPECT_TRUE(file_exists(root + "/progress.json"));
  EXPECT_EQ(dir.transcript_path(), root + "/transcript.jsonl");
  EXPECT_EQ(dir.candidate_file(2, 3, "policy.ckpt"), root + "/subtask_2/candidate_3/policy.ckpt");
  EXPECT_FALSE(dir.progress().curriculum_done);
  EXPECT_EQ(dir.progress().next_subtask(), 1);

  auto curriculum = parse_curriculum(builtin_curriculum_reply(spec, 5));
  dir.write_curriculum(*curriculum.value);
  RunProgress p = dir.progress();
  EXPECT_TRUE(p.curriculum_done);
  ASSERT_EQ(p.subtasks.size(), 4u);
  ASSERT_EQ(p.subtasks[0].candidates.size(), 3u);
  EXPECT_EQ(dir.read_curriculum()[3].name, "Original task");
  EXPECT_TRUE(dir.read_curriculum()[3].is_target);

  dir.write_candidate_design(1, design(spec, 1, 1), spec, true);
  dir.write_candidate_design(1, design(spec, 1, 2), spec, false);
  CandidateDesign failed;
  failed.sample = 3;
  failed.failure =
      "the reward was still rejected after 3 repair round(s): reward.cpp:1:1: error: x";
  failed.diagnostics = "reward.cpp:1:1: error: x\n";
  dir.write_candidate_design(1, failed, spec, false);
  EXPECT_EQ(read_file(dir.candidate_file(1, 3, "compile.log")),
            "reward.cpp:1:1: error: x\n\nFAILED: " + failed.failure + "\n");
  EXPECT_FALSE(file_exists(dir.candidate_file(1, 3, "reward.cpp")));
  EXPECT_EQ(read_file(dir.candidate_file(1, 1, "reward.cpp")),
            design(spec, 1, 1).code.reward_source);
  TaskCode code = dir.read_candidate_task_code(1, 2, spec);
  EXPECT_EQ(code.goals.hi, (std::vector<float>{0, 0, 0}));
  EXPECT_EQ(code.goal_given, (std::vector<bool>{true, true, true}));
  p = dir.progress();
  EXPECT_EQ(p.subtasks[0].candidates[0].state, CandidateState::kCompiled);
  EXPECT_EQ(p.subtasks[0].candidates[1].state, CandidateState::kDesigned);
  EXPECT_EQ(p.subtasks[0].candidates[2].state, CandidateState::kFailed);
  EXPECT_EQ(p.subtasks[0].candidates[2].reason, failed.failure);

  dir.set_candidate_state(1, 2, CandidateState::kTrained);
  CandidateStatistics stats;
  stats.agent = 2;
  stats.episodes = 4;
  stats.episode_length = {812.5, 10.25};
  stats.terminations = {{"timeout", 0.75}, {"unhealthy", 0.25}};
  stats.metrics = {{"tracking_error", {0.3, 0.1}}};
  stats.variables = {{"command", {{0.1, 0.2}, {0.3, 0.4}, {0.5, 0.6}}}, {"is_alive", {{1, 0}}}};
  dir.write_candidate_stats(1, 2, stats);
  CandidateStatistics read = dir.read_candidate_stats(1, 2);
  EXPECT_EQ(format_statistics(make_report(spec, 4, {read})),
            format_statistics(make_report(spec, 4, {stats})));
  EXPECT_EQ(dir.progress().subtasks[0].candidates[1].state, CandidateState::kEvaluated);

  dir.write_decision(1, {2, "Agent 2 is steadiest."});
  EXPECT_EQ(dir.read_decision(1).reason, "Agent 2 is steadiest.");
  EXPECT_EQ(dir.progress().subtasks[0].chosen, 2);
  EXPECT_EQ(dir.progress().next_subtask(), 2);
  std::vector<ChosenTask> h = dir.history(2, spec);
  ASSERT_EQ(h.size(), 1u);
  EXPECT_EQ(h[0].task.name, "Stable standing");
  EXPECT_EQ(h[0].reward_source, design(spec, 1, 2).code.reward_source);
  EXPECT_EQ(h[0].goal_block, "lin_vel_x: [0, 0]\nlin_vel_y: [0, 0]\nang_vel_z: [0, 0]\n");
  EXPECT_THROW(dir.write_decision(1, {4, "no such agent"}), std::out_of_range);

  write_file_atomic(dir.candidate_file(1, 2, "policy.ckpt"), "weights");
  dir.update_latest(dir.candidate_file(1, 2, "policy.ckpt"));
  EXPECT_EQ(fs::read_symlink(root + "/latest").string(), "subtask_1/candidate_2/policy.ckpt");
  EXPECT_EQ(read_file(root + "/latest"), "weights");
  dir.update_latest(dir.candidate_file(1, 2, "policy.ckpt"));  // replacing is atomic too

  dir.write_metrics("{\"tracking_error\": 0.3}\n");
  EXPECT_TRUE(dir.progress().final_done);
}

TEST(RunDir, ResumeSeesExactlyWhatCompleted) {
  const EnvSpec& spec = find_env_spec("ant");
  std::string root = fresh("resume");
  {
    RunDir dir = RunDir::create(root, config());
    dir.write_curriculum(*parse_curriculum(builtin_curriculum_reply(spec, 5)).value);
    dir.write_candidate_design(1, design(spec, 1, 1), spec, true);
    dir.set_candidate_state(1, 1, CandidateState::kTrained);
    dir.write_candidate_design(1, design(spec, 1, 2), spec, true);
    // Candidate 2 was training when the run was killed: its policy file is half-written as a
    // temp file of a dead writer, and progress says "compiled".
    write_file_atomic(dir.candidate_file(1, 2, "train.csv"), "step,return\n");
    write_file_atomic(dir.candidate_file(1, 2, "policy.ckpt.tmp.99999"), "partial");
  }
  RunDir again = RunDir::open(root);
  EXPECT_EQ(again.config().num_envs, 256);
  RunProgress p = again.progress();
  EXPECT_EQ(p.subtasks[0].candidates[0].state, CandidateState::kTrained);
  EXPECT_EQ(p.subtasks[0].candidates[1].state, CandidateState::kCompiled);  // redo training
  EXPECT_EQ(p.subtasks[0].candidates[2].state, CandidateState::kPending);   // redo all
  EXPECT_EQ(p.next_subtask(), 1);
  EXPECT_FALSE(file_exists(again.candidate_file(1, 2, "policy.ckpt.tmp.99999")));
  EXPECT_TRUE(file_exists(again.candidate_file(1, 2, "train.csv")));  // not a temp file
  // The files progress vouches for are readable.
  EXPECT_EQ(again.read_candidate_task_code(1, 1, spec).reward_source,
            design(spec, 1, 1).code.reward_source);
  // Progress round trip is exact.
  EXPECT_EQ(run_progress_json(parse_run_progress(run_progress_json(p), "p")), run_progress_json(p));
}

TEST(RunDir, ClearErrors) {
  std::string root = fresh("errors");
  RunDir::create(root, config());
  try {
    RunDir::create(root, config());
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "run directory " + root +
                                         " already exists and is not empty (use --resume " + root +
                                         " to continue it)");
  }
  std::string missing = fresh("missing");
  try {
    RunDir::open(missing);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "cannot resume " + missing + ": not a directory");
  }
  fs::create_directories(missing);
  try {
    RunDir::open(missing);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "cannot resume " + missing + ": not a run directory (no config.json)");
  }
  write_file_atomic(missing + "/config.json", run_config_json(config()));
  try {
    RunDir::open(missing);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("cannot read " + missing + "/progress.json", 0), 0u)
        << e.what();
  }
  write_file_atomic(
      missing + "/progress.json",
      "{\"version\": 1, \"subtasks\": [{\"candidates\": [{\"state\": \"cooking\"}]}]}");
  try {
    RunDir::open(missing);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), missing + "/progress.json: unknown candidate state 'cooking'");
  }
}

}  // namespace
}  // namespace curricullm
