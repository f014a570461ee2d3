// Whole CurricuLLM runs in-process (run_loop): every file of the run directory, determinism over
// thread counts, a candidate that never compiles, the zeroshot and human baselines, resuming a
// finished run. Tiny budgets on ant (16 envs per candidate, one or two PPO rollouts).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>
#include <string>

#include "core/io.h"
#include "curriculum/builtin_designer.h"
#include "curriculum/json_util.h"
#include "curriculum/loop.h"
#include "curriculum/parsers.h"
#include "curriculum/run_events.h"
#include "curriculum/tfevents.h"
#include "curriculum/transcript.h"
#include "kernels/builtin_kernels.h"
#include "learners/ppo.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

namespace fs = std::filesystem;

std::string temp_dir(const std::string& name) {
  std::string d = fs::temp_directory_path().string() + "/curricullm_loop_run_" + name;
  fs::remove_all(d);
  return d;
}

RunConfig tiny(const std::string& method = "curricullm") {
  RunConfig c;
  c.env = "ant";
  c.method = method_from_flag("--method", method);
  if (method != "human") c.samples = 2;
  c.num_envs = 16;
  c.steps_per_subtask = 384;  // one PPO rollout of 16 envs x 24 steps
  c.final_steps = 768;        // two
  c.eval_episodes = 2;
  c.eval_horizon = 50;
  c.final_episodes = 4;
  c.seed = 1;
  return c;
}

LoopOptions options(const std::string& dir, const RunConfig& config, int threads = -1) {
  LoopOptions o;
  o.dir = dir;
  o.config = config;
  o.threads = threads;
  o.compile.cache_dir = fs::temp_directory_path().string() + "/curricullm_loop_run_jit_cache";
  return o;
}

rapidjson::Document json_file(const std::string& path) {
  rapidjson::Document d;
  json_parse(d, read_file(path), path);
  return d;
}

TEST(LoopRun, BuiltinRunWritesEveryFileOfTheRunDirectory) {
  const std::string dir = temp_dir("full");
  const EnvSpec& spec = find_env_spec("ant");
  LoopResult r = run_loop(options(dir, tiny()));
  EXPECT_EQ(r.dir, dir);
  EXPECT_EQ(r.llm_label, "builtin designer (no LLM)");
  EXPECT_FALSE(r.resumed);

  RunConfig config = parse_run_config(read_file(dir + "/config.json"), "config.json");
  EXPECT_EQ(config.env, "ant");
  EXPECT_EQ(config.method, Method::kCurricullm);
  EXPECT_EQ(config.algo, Algo::kPpo);
  EXPECT_EQ(config.samples, 2);
  EXPECT_EQ(config.num_envs, 16);
  EXPECT_EQ(config.seed, 1u);
  EXPECT_EQ(config.created.size(), 20u) << config.created;  // 2025-01-01T00:00:00Z

  // Transcript: the curriculum, then per subtask the K task codes and the decision.
  std::vector<TranscriptRecord> t = read_transcript(dir + "/transcript.jsonl");
  ASSERT_EQ(t.size(), 9u);
  EXPECT_EQ(t[0].tag.step, "curriculum");
  for (int n = 1; n <= 4; ++n) {
    EXPECT_EQ(t[2 * n - 1].tag.step, "taskcode");
    EXPECT_EQ(t[2 * n - 1].tag.subtask, n);
    EXPECT_EQ(t[2 * n - 1].responses.size(), 2u);
    EXPECT_EQ(t[2 * n].tag.step, "evaluation");
    EXPECT_EQ(t[2 * n].tag.subtask, n);
  }
  for (const TranscriptRecord& rec : t) {
    EXPECT_EQ(rec.backend, "builtin");
    EXPECT_EQ(rec.request_hash.size(), 16u);
  }

  RunDir run = RunDir::open(dir);
  std::vector<Subtask> curriculum = run.read_curriculum();
  ASSERT_EQ(curriculum.size(), 4u);
  EXPECT_TRUE(curriculum.back().is_target);
  EXPECT_EQ(curriculum[0].name, "Stable standing");
  RunProgress p = run.progress();
  EXPECT_TRUE(p.curriculum_done);
  EXPECT_TRUE(p.final_done);
  ASSERT_EQ(p.subtasks.size(), 4u);
  ASSERT_EQ(r.decisions.size(), 4u);
  ThreadPool pool(1);
  const std::vector<std::string> losses = PpoLearner(spec, 0, 16, {}, 0, 0, pool).loss_names();
  size_t train_rows = 0;
  for (int n = 1; n <= 4; ++n) {
    const SubtaskProgress& sp = p.subtasks[n - 1];
    ASSERT_EQ(sp.candidates.size(), 2u);
    EXPECT_GE(sp.chosen, 1);
    EXPECT_LE(sp.chosen, 2);
    EXPECT_EQ(r.decisions[n - 1].agent, sp.chosen);
    Decision d = run.read_decision(n);
    EXPECT_EQ(d.agent, sp.chosen);
    EXPECT_NE(d.reason.find("Builtin scoring rule"), std::string::npos) << d.reason;
    for (int k = 1; k <= 2; ++k) {
      SCOPED_TRACE("subtask " + std::to_string(n) + " candidate " + std::to_string(k));
      EXPECT_EQ(sp.candidates[k - 1].state, CandidateState::kEvaluated);
      EXPECT_NE(read_file(run.candidate_file(n, k, "reward.cpp")).find("reward_curriculum"),
                std::string::npos);
      TaskCode code = run.read_candidate_task_code(n, k, spec);
      EXPECT_EQ(code.goals.lo.size(), spec.goal_space.size());
      EXPECT_EQ(read_file(run.candidate_file(n, k, "compile.log")), "");
      const std::string csv_text = read_file(run.candidate_file(n, k, "train.csv"));
      EXPECT_EQ(csv_text.substr(0, csv_text.find('\n')), train_csv_header(spec, losses));
      CsvTable csv = parse_csv(csv_text, "train.csv");
      const size_t rows = n == 4 ? 2 : 1;
      ASSERT_EQ(csv.rows.size(), rows);
      EXPECT_EQ(csv.rows.back()[0], n == 4 ? 768 : 384);
      train_rows += csv.rows.size();
      CandidateStatistics s = run.read_candidate_stats(n, k);
      EXPECT_FALSE(s.failed);
      EXPECT_EQ(s.agent, k);
      EXPECT_EQ(s.episodes, 2);
      EXPECT_LE(s.episode_length.mean, 50);
      EXPECT_EQ(s.variables.size(), spec.schema.variables().size());
      EXPECT_EQ(s.metrics.size(), spec.metric_names.size());
      EXPECT_EQ(load_policy(run.candidate_file(n, k, "policy.ckpt")).env, "ant");
    }
  }
  EXPECT_EQ(fs::read_symlink(dir + "/latest").string(),
            "subtask_4/candidate_" + std::to_string(p.subtasks[3].chosen) + "/policy.ckpt");

  rapidjson::Document m = json_file(dir + "/metrics.json");
  EXPECT_STREQ(m["env"].GetString(), "ant");
  EXPECT_STREQ(m["method"].GetString(), "curricullm");
  EXPECT_STREQ(m["llm"].GetString(), "builtin designer (no LLM)");
  EXPECT_EQ(m["subtasks"].Size(), 4u);
  EXPECT_EQ(m["subtasks"][3]["chosen"].GetInt(), p.subtasks[3].chosen);
  EXPECT_EQ(m["env_steps_chosen_lineage"].GetInt64(), 3 * 384 + 768);
  EXPECT_EQ(m["env_steps_all_candidates"].GetInt64(), 2 * (3 * 384 + 768));
  EXPECT_EQ(m["llm_usage"]["exchanges"].GetInt64(), 9);
  const rapidjson::Value& f = m["final"];
  EXPECT_EQ(f["episodes"].GetInt(), 4);
  EXPECT_EQ(f["horizon"].GetInt(), 50);
  EXPECT_TRUE(f["metrics"].HasMember("tracking_error"));
  EXPECT_TRUE(f["metrics"].HasMember("yaw_rate_error"));
  EXPECT_EQ(f["mean_return"][0].GetDouble(), r.final.episode_return.mean);
  EXPECT_FALSE(m.HasMember("wall_s"));  // wall clock lives in timing.json
  rapidjson::Document timing = json_file(dir + "/timing.json");
  EXPECT_TRUE(timing.HasMember("overhead_share"));
  EXPECT_TRUE(timing.HasMember("train_s"));

  // TensorBoard: file version first, then every train.csv row, evaluations, choices, final.
  std::vector<DecodedEvent> ev = read_event_file(run_events_path(run));
  ASSERT_FALSE(ev.empty());
  EXPECT_EQ(ev[0].file_version, "brain.Event:2");
  std::set<std::string> tags;
  size_t train_events = 0;
  for (const DecodedEvent& e : ev) {
    bool train = false;
    for (const ScalarValue& v : e.values) {
      tags.insert(v.tag);
      train = train || v.tag.rfind("subtask_", 0) == 0;
    }
    train_events += train ? 1 : 0;
  }
  EXPECT_EQ(train_events, train_rows);
  for (const char* tag :
       {"subtask_1/mean_return/candidate_1", "subtask_4/kl/candidate_2",
        "eval/episode_length/candidate_2", "eval/tracking_error/candidate_1", "chosen/agent",
        "chosen/episode_length", "final/mean_return", "final/tracking_error"})
    EXPECT_TRUE(tags.count(tag)) << tag;

  std::string html = read_file(dir + "/report.html");
  for (const char* s :
       {"id=\"config\"", "id=\"final-metrics\"", "id=\"curriculum\"", "id=\"subtask-1\"",
        "id=\"subtask-4\"", "id=\"candidate-4-2\"", "<svg", "Decision: Agent", "Reward code",
        "Compile log", "Stable standing", "tracking_error", "id=\"timing\""})
    EXPECT_NE(html.find(s), std::string::npos) << s;
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find(" src="), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  // The ant has no success test: its success_rate columns and fields hold zeros and are neither
  // charted nor tabled (they would read as a policy that never succeeds).
  EXPECT_EQ(html.find("success_rate"), std::string::npos);

  // Resuming the finished run redoes nothing and keeps the metrics.
  const std::string metrics = read_file(dir + "/metrics.json");
  LoopOptions again = options(dir, {});
  again.resume = true;
  LoopResult r2 = run_loop(again);
  EXPECT_TRUE(r2.already_complete);
  EXPECT_EQ(read_file(dir + "/metrics.json"), metrics);
  EXPECT_EQ(r2.decisions.size(), 4u);
  EXPECT_EQ(read_transcript(dir + "/transcript.jsonl").size(), 9u);
}

// 2 x 80 envs: blocks of 54 on one thread, of 40 on two (balanced_block_size), so the JIT'd
// rewards (the builtin designer's call expf) see block boundaries that are not multiples of the
// vector width, and differently so.
TEST(LoopRun, SameSeedSameMetricsForAnyThreadCount) {
  RunConfig c = tiny();
  c.samples = 2;
  c.num_envs = 80;
  c.steps_per_subtask = 1920;  // one PPO rollout of 80 envs x 24 steps
  c.final_steps = 1920;
  const std::string a = temp_dir("threads1"), b = temp_dir("threads2"), s = temp_dir("seed2");
  run_loop(options(a, c, 1));
  run_loop(options(b, c, 2));
  EXPECT_EQ(read_file(a + "/metrics.json"), read_file(b + "/metrics.json"));
  EXPECT_EQ(read_file(a + "/subtask_3/candidate_2/stats.json"),
            read_file(b + "/subtask_3/candidate_2/stats.json"));
  EXPECT_EQ(read_file(a + "/subtask_2/candidate_1/policy.ckpt"),
            read_file(b + "/subtask_2/candidate_1/policy.ckpt"));
  c.seed = 2;
  run_loop(options(s, c, 2));
  EXPECT_NE(read_file(a + "/metrics.json"), read_file(s + "/metrics.json"));
}

// Scripted (hand-written, tag-keyed) transcripts for zeroshot on ant with K = 3.
const char* kGoal = "```goal\\nlin_vel_x: [0, 0.5]\\nlin_vel_y: [0, 0]\\nang_vel_z: [0, 0]\\n```";
std::string good_reply() {
  return std::string(
             "\"```cpp\\nfloat reward_curriculum(const State& s) {\\n  return "
             "s.is_alive - fabsf(s.command[0] - s.base_lin_vel[0]);\\n}\\n```\\n") +
         kGoal + "\"";
}
std::string bad_reply() {  // never compiles
  return std::string(
             "\"```cpp\\nfloat reward_curriculum(const State& s) {\\n  return "
             "s.no_such_variable;\\n}\\n```\\n") +
         kGoal + "\"";
}
std::string line(const std::string& step, int sample, int attempt, const std::string& responses) {
  return "{\"step\": \"" + step + "\", \"subtask\": 1, \"sample\": " + std::to_string(sample) +
         ", \"attempt\": " + std::to_string(attempt) + ", \"responses\": [" + responses + "]}\n";
}

// Candidate 2's reward never compiles (nor in its three repair rounds); the evaluator first
// names the failed candidate 2, is told it cannot, and picks 3.
std::string scripted_transcript() {
  std::string t = line("taskcode", 0, 0, good_reply() + ", " + bad_reply() + ", " + good_reply());
  for (int a = 1; a <= 3; ++a) t += line("taskcode", 2, a, bad_reply());
  t += line("evaluation", 0, 0, "\"Decision: Agent 2\\nReason: it looks best.\"");
  t += line("evaluation", 0, 1, "\"Decision: Agent 3\\nReason: agent 2 failed; 3 is healthy.\"");
  return t;
}

TEST(LoopRun, ACandidateThatNeverCompilesIsRecordedFailedAndNeverSelected) {
  const std::string dir = temp_dir("failed"), script = temp_dir("failed_script") + ".jsonl";
  write_file_atomic(script, scripted_transcript());
  RunConfig c = tiny("zeroshot");
  c.samples = 3;
  c.llm = "replay:" + script;
  LoopResult r = run_loop(options(dir, c));
  ASSERT_EQ(r.decisions.size(), 1u);
  EXPECT_EQ(r.decisions[0].agent, 3);
  EXPECT_EQ(r.decisions[0].reason, "agent 2 failed; 3 is healthy.");
  RunDir run = RunDir::open(dir);
  RunProgress p = run.progress();
  ASSERT_EQ(p.subtasks.size(), 1u);
  const CandidateProgress& failed = p.subtasks[0].candidates[1];
  EXPECT_EQ(failed.state, CandidateState::kFailed);
  EXPECT_EQ(failed.reason,
            "the reward was still rejected after 3 repair round(s): reward.cpp:2:12: error: no "
            "member named 'no_such_variable' in 'State'");
  EXPECT_EQ(p.subtasks[0].candidates[0].state, CandidateState::kEvaluated);
  EXPECT_EQ(p.subtasks[0].candidates[2].state, CandidateState::kEvaluated);
  std::string log = read_file(run.candidate_file(1, 2, "compile.log"));
  EXPECT_NE(log.find("error: no member named 'no_such_variable'"), std::string::npos) << log;
  EXPECT_NE(log.find("FAILED: the reward was still rejected after 3 repair round(s)"),
            std::string::npos)
      << log;
  EXPECT_NE(read_file(run.candidate_file(1, 2, "reward.cpp")).find("no_such_variable"),
            std::string::npos);
  EXPECT_TRUE(run.read_candidate_stats(1, 2).failed);
  EXPECT_FALSE(file_exists(run.candidate_file(1, 2, "train.csv")));
  EXPECT_FALSE(file_exists(run.candidate_file(1, 2, "policy.ckpt")));
  // The run's own transcript: K task codes, three compile repairs of sample 2 (each with the
  // diagnostics), the decision and its re-ask naming the rule it broke.
  std::vector<TranscriptRecord> t = read_transcript(dir + "/transcript.jsonl");
  std::map<std::string, const TranscriptRecord*> by_tag;
  for (const TranscriptRecord& rec : t) by_tag[describe_tag(rec.tag)] = &rec;
  ASSERT_EQ(t.size(), 6u);
  for (int a = 1; a <= 3; ++a) {
    const TranscriptRecord* rec =
        by_tag["taskcode subtask 1 sample 2 attempt " + std::to_string(a)];
    ASSERT_NE(rec, nullptr);
    EXPECT_NE(rec->request.messages.back().content.find("no member named 'no_such_variable'"),
              std::string::npos);
  }
  const TranscriptRecord* eval0 = by_tag["evaluation subtask 1 attempt 0"];
  const TranscriptRecord* eval1 = by_tag["evaluation subtask 1 attempt 1"];
  ASSERT_NE(eval0, nullptr);
  ASSERT_NE(eval1, nullptr);
  EXPECT_NE(eval0->request.messages.back().content.find("Agent 2: FAILED ("), std::string::npos);
  EXPECT_NE(
      eval1->request.messages.back().content.find(
          "Decision: Agent 2 is a failed candidate and cannot be chosen (choose one of 1, 3)"),
      std::string::npos);
  rapidjson::Document m = json_file(dir + "/metrics.json");
  ASSERT_EQ(m["subtasks"][0]["failed"].Size(), 1u);
  EXPECT_EQ(m["subtasks"][0]["failed"][0].GetInt(), 2);
  EXPECT_EQ(m["env_steps_all_candidates"].GetInt64(), 2 * 768);
}

TEST(LoopRun, EveryCandidateFailingFailsTheRunNamingTheReasons) {
  const std::string dir = temp_dir("all_failed"), script = temp_dir("all_failed_script") + ".jsonl";
  write_file_atomic(script,
                    line("taskcode", 0, 0, bad_reply() + ", " + bad_reply() + ", " + bad_reply()));
  RunConfig c = tiny("zeroshot");
  c.samples = 3;
  c.max_repair_rounds = 0;
  c.llm = "replay:" + script;
  try {
    run_loop(options(dir, c));
    FAIL() << "expected the run to fail";
  } catch (const std::runtime_error& e) {
    std::string what = e.what();
    EXPECT_EQ(what,
              "subtask 1: every candidate failed:\n  candidate 1: the reward was still rejected "
              "after 0 repair round(s): reward.cpp:2:12: error: no member named "
              "'no_such_variable' in 'State'\n  candidate 2: the reward was still rejected "
              "after 0 repair round(s): reward.cpp:2:12: error: no member named "
              "'no_such_variable' in 'State'\n  candidate 3: the reward was still rejected "
              "after 0 repair round(s): reward.cpp:2:12: error: no member named "
              "'no_such_variable' in 'State'")
        << what;
  }
}

TEST(LoopRun, ZeroshotTrainsTheTargetTaskFromScratch) {
  const std::string dir = temp_dir("zeroshot");
  LoopResult r = run_loop(options(dir, tiny("zeroshot")));
  ASSERT_EQ(r.curriculum.size(), 1u);
  EXPECT_EQ(r.curriculum[0].name, "Original task");
  EXPECT_TRUE(r.curriculum[0].is_target);
  EXPECT_EQ(r.curriculum[0].description, find_env_spec("ant").target_task);
  std::vector<TranscriptRecord> t = read_transcript(dir + "/transcript.jsonl");
  ASSERT_EQ(t.size(), 2u);  // no curriculum request: K task codes and one decision
  EXPECT_EQ(t[0].tag.step, "taskcode");
  EXPECT_EQ(t[1].tag.step, "evaluation");
  CsvTable csv = parse_csv(read_file(dir + "/subtask_1/candidate_2/train.csv"), "train.csv");
  EXPECT_EQ(csv.rows.back()[0], 768);  // the target subtask trains --final-steps
  rapidjson::Document m = json_file(dir + "/metrics.json");
  EXPECT_STREQ(m["method"].GetString(), "zeroshot");
  EXPECT_EQ(m["env_steps_chosen_lineage"].GetInt64(), 768);
  // The builtin designer answers the target subtask with its plan's last stage (the target's
  // command ranges), not with its first (standing still at zero commands).
  const EnvSpec& spec = find_env_spec("ant");
  const auto plan = builtin_curriculum_plan(spec, 5);
  for (int k = 1; k <= 2; ++k) {
    auto code = parse_task_code(
        builtin_task_code_reply(spec, {1, 5}, static_cast<int>(plan.size()), k, false), spec);
    ASSERT_TRUE(code.ok()) << code.error;
    const std::string candidate = dir + "/subtask_1/candidate_" + std::to_string(k);
    EXPECT_EQ(read_file(candidate + "/reward.cpp"), code.value->reward_source) << k;
    rapidjson::Document file = json_file(candidate + "/goal.json");
    const rapidjson::Value& goals = file["goals"];
    ASSERT_EQ(goals.Size(), spec.goal_space.size());
    for (rapidjson::SizeType g = 0; g < goals.Size(); ++g) {
      EXPECT_EQ(goals[g]["lo"].GetDouble(), spec.target_ranges().lo[g]) << k << " " << g;
      EXPECT_EQ(goals[g]["hi"].GetDouble(), spec.target_ranges().hi[g]) << k << " " << g;
    }
  }
}

TEST(LoopRun, HumanTrainsTheBuiltInRewardWithoutAnLlm) {
  const std::string dir = temp_dir("human");
  LoopResult r = run_loop(options(dir, tiny("human")));
  EXPECT_EQ(r.llm_label, "none (built-in reward)");
  ASSERT_EQ(r.decisions.size(), 1u);
  EXPECT_EQ(r.decisions[0].agent, 1);
  EXPECT_EQ(r.decisions[0].reason, "The only candidate: the human baseline's built-in reward.");
  EXPECT_EQ(read_file(dir + "/transcript.jsonl"), "");
  EXPECT_EQ(read_file(dir + "/subtask_1/candidate_1/reward.cpp"),
            std::string(find_builtin_kernel("ant_human")->source));
  EXPECT_EQ(read_file(dir + "/subtask_1/candidate_1/compile.log"),
            "built-in reward 'ant_human' (compiled ahead of time; no JIT, no LLM)\n");
  EXPECT_FALSE(fs::exists(dir + "/subtask_1/candidate_2"));
  rapidjson::Document m = json_file(dir + "/metrics.json");
  EXPECT_STREQ(m["llm"].GetString(), "none (built-in reward)");
  EXPECT_EQ(m["samples"].GetInt(), 1);
  EXPECT_EQ(m["llm_usage"]["exchanges"].GetInt64(), 0);
}

// A run directory whose files disagree is a clear error naming them, never a crash; the
// half-written last transcript line a kill leaves is dropped on resume, not fatal.
TEST(LoopRun, ResumeRefusesInconsistentFilesAndDropsAHalfWrittenTranscriptLine) {
  const std::string dir = temp_dir("inconsistent");
  run_loop(options(dir, tiny()));
  const std::string metrics = read_file(dir + "/metrics.json");
  RunProgress p = parse_run_progress(read_file(dir + "/progress.json"), "progress.json");
  p.final_done = false;
  write_file_atomic(dir + "/progress.json", run_progress_json(p));
  append_line_durable(dir + "/transcript.jsonl", "");  // no-op: the file still ends with \n
  {
    std::string t = read_file(dir + "/transcript.jsonl");
    write_file_atomic(dir + "/transcript.jsonl", t + "{\"seq\": 10, \"backe");
  }
  LoopOptions o = options(dir, {});
  o.resume = true;
  std::vector<std::string> lines;
  o.log = [&](const std::string& l) { lines.push_back(l); };
  run_loop(o);
  EXPECT_NE(std::find(lines.begin(), lines.end(),
                      "transcript.jsonl: dropped a half-written last line (18 bytes) left by an "
                      "interrupted run; that exchange is asked again"),
            lines.end());
  EXPECT_EQ(read_file(dir + "/metrics.json"), metrics);
  EXPECT_EQ(read_transcript(dir + "/transcript.jsonl").size(), 9u);

  RunProgress fewer = p;
  fewer.subtasks.resize(2);
  write_file_atomic(dir + "/progress.json", run_progress_json(fewer));
  try {
    run_loop(o);
    FAIL() << "resumed an inconsistent run";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()),
              dir + "/progress.json lists 2 subtask(s), " + dir +
                  "/curriculum.json 4: the run directory is inconsistent and cannot be resumed");
  }
  RunProgress wrong_k = p;
  wrong_k.subtasks[1].candidates.resize(1);
  write_file_atomic(dir + "/progress.json", run_progress_json(wrong_k));
  try {
    run_loop(o);
    FAIL() << "resumed an inconsistent run";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()),
              dir + "/progress.json: subtask 2 lists 1 candidate(s), " + dir +
                  "/config.json has samples 2: the run directory is inconsistent and cannot be "
                  "resumed");
  }
}

}  // namespace
}  // namespace curricullm
