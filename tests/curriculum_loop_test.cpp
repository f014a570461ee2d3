// The loop's pieces: TensorBoard encoding, run configuration, seeds, train.csv, training K
// candidates in one batch, evaluation rollouts, the report's building blocks.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <tuple>
#include <vector>

#include "core/io.h"
#include "curriculum/loop.h"
#include "curriculum/loop_train.h"
#include "curriculum/report.h"
#include "curriculum/run_eval.h"
#include "curriculum/scale_out.h"
#include "curriculum/tfevents.h"
#include "jit/testing.h"
#include "kernels/reward_kernel.h"
#include "learners/ppo.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

std::string bytes(std::initializer_list<int> v) {
  std::string s;
  for (int b : v) s.push_back(static_cast<char>(b));
  return s;
}

std::string temp_dir(const std::string& name) {
  std::string d = std::filesystem::temp_directory_path().string() + "/curricullm_loop_" + name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

// ---------------------------------------------------------------------------------------------
// TensorBoard event files
// ---------------------------------------------------------------------------------------------

TEST(TfEvents, Crc32cKnownAnswers) {
  // RFC 3720 B.4 and the classic check value.
  EXPECT_EQ(crc32c("123456789", 9), 0xE3069283u);
  std::string zeros(32, '\0'), ones(32, '\xff'), inc;
  for (int i = 0; i < 32; ++i) inc.push_back(static_cast<char>(i));
  EXPECT_EQ(crc32c(zeros.data(), zeros.size()), 0x8A9136AAu);
  EXPECT_EQ(crc32c(ones.data(), ones.size()), 0x62A8AB43u);
  EXPECT_EQ(crc32c(inc.data(), inc.size()), 0x46DD794Eu);
  // Continuing a CRC equals one pass over the concatenation.
  EXPECT_EQ(crc32c("6789", 4, crc32c("12345", 5)), 0xE3069283u);
}

TEST(TfEvents, FileVersionRecordIsByteExact) {
  // Event{wall_time: 1.5, file_version: "brain.Event:2"} in TFRecord framing, computed by hand
  // (a bitwise CRC-32C, not this implementation).
  const std::string expected =
      bytes({0x18, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xa3, 0x7f, 0x4b, 0x22, 0x09, 0x00,
             0x00, 0x00, 0x00, 0x00, 0x00, 0xf8, 0x3f, 0x1a, 0x0d, 0x62, 0x72, 0x61, 0x69, 0x6e,
             0x2e, 0x45, 0x76, 0x65, 0x6e, 0x74, 0x3a, 0x32, 0x2a, 0x28, 0x64, 0x6c});
  EXPECT_EQ(tfrecord(encode_file_version_event(1.5, "brain.Event:2")), expected);
  EXPECT_EQ(EventFileBuilder(1.5).bytes(), expected);
}

TEST(TfEvents, ScalarRecordIsByteExact) {
  // Event{wall_time: 2, step: 3, summary{value{tag: "loss", simple_value: 0.5}}}.
  const std::string expected =
      bytes({0x1a, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x12, 0x9b, 0xd8, 0x2d, 0x09, 0x00,
             0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x40, 0x10, 0x03, 0x2a, 0x0d, 0x0a, 0x0b, 0x0a,
             0x04, 0x6c, 0x6f, 0x73, 0x73, 0x15, 0x00, 0x00, 0x00, 0x3f, 0xba, 0xc3, 0x6b, 0x94});
  EXPECT_EQ(tfrecord(encode_scalars_event(2.0, 3, {{"loss", 0.5f}})), expected);
}

TEST(TfEvents, ReaderParsesWhatTheWriterWrites) {
  EventFileBuilder b(100.25);
  b.add(101.5, 0, "a", 1.0f);
  b.add(102.0, 123456789012, {{"subtask_1/mean_return/candidate_2", -3.25f}, {"x", 7.0f}});
  b.add(103.0, -5, "negative_step", 0.0f);
  EXPECT_EQ(b.records(), 4u);
  std::vector<DecodedEvent> ev = decode_event_file(b.bytes(), "mem");
  ASSERT_EQ(ev.size(), 4u);
  EXPECT_EQ(ev[0].file_version, "brain.Event:2");
  EXPECT_EQ(ev[0].wall_time, 100.25);
  EXPECT_TRUE(ev[0].values.empty());
  EXPECT_EQ(ev[1].step, 0);
  ASSERT_EQ(ev[1].values.size(), 1u);
  EXPECT_EQ(ev[1].values[0].tag, "a");
  EXPECT_EQ(ev[1].values[0].value, 1.0f);
  EXPECT_EQ(ev[2].wall_time, 102.0);
  EXPECT_EQ(ev[2].step, 123456789012);
  ASSERT_EQ(ev[2].values.size(), 2u);
  EXPECT_EQ(ev[2].values[0].tag, "subtask_1/mean_return/candidate_2");
  EXPECT_EQ(ev[2].values[0].value, -3.25f);
  EXPECT_EQ(ev[2].values[1].value, 7.0f);
  EXPECT_EQ(ev[3].step, -5);
  // A file on disk, named like TensorBoard's.
  std::string dir = temp_dir("tfevents");
  std::string path = dir + "/" + event_file_name(1700000000, "host");
  EXPECT_EQ(event_file_name(1700000000, "host"), "events.out.tfevents.1700000000.host");
  write_file_atomic(path, b.bytes());
  EXPECT_EQ(read_event_file(path).size(), 4u);
}

TEST(TfEvents, CorruptionIsReportedWithTheRecordOffset) {
  EventFileBuilder b(1.0);
  b.add(2.0, 1, "t", 1.0f);
  std::string data = b.bytes();
  const size_t second = tfrecord(encode_file_version_event(1.0, "brain.Event:2")).size();
  std::string bad = data;
  bad[second + 14] ^= 1;  // a byte of the second record's data
  try {
    decode_event_file(bad, "f");
    FAIL() << "expected a CRC error";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()),
              "f: record at byte " + std::to_string(second) + ": data CRC mismatch");
  }
  bad = data;
  bad[3] ^= 1;  // the first record's length
  EXPECT_THROW(decode_event_file(bad, "f"), std::runtime_error);
  try {
    decode_event_file(data.substr(0, data.size() - 2), "f");
    FAIL() << "expected a truncation error";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()),
              "f: record at byte " + std::to_string(second) + ": truncated data");
  }
}

// ---------------------------------------------------------------------------------------------
// Configuration, seeds, blocks, train.csv
// ---------------------------------------------------------------------------------------------

RunConfig unset(const std::string& env, const std::string& method = "curricullm") {
  RunConfig c;
  c.env = env;
  c.method = method_from_flag("--method", method);
  return c;
}

TEST(RunConfigResolve, DefaultsPerEnvAndMethod) {
  RunConfig ant = resolve_run_config(unset("ant"));
  EXPECT_EQ(ant.algo, Algo::kPpo);
  EXPECT_EQ(ant.samples, 3);
  EXPECT_EQ(ant.num_envs, 128);
  EXPECT_EQ(ant.steps_per_subtask, 1000000);
  EXPECT_EQ(ant.final_steps, 2000000);
  EXPECT_EQ(ant.eval_episodes, 16);
  EXPECT_EQ(ant.eval_horizon, find_env_spec("ant").max_episode_steps);
  EXPECT_EQ(ant.final_episodes, 64);
  EXPECT_EQ(ant.llm, "builtin");
  RunConfig push = resolve_run_config(unset("fetch-push"));
  EXPECT_EQ(push.algo, Algo::kSac);
  EXPECT_EQ(push.num_envs, 16);
  EXPECT_EQ(push.steps_per_subtask, 500000);
  RunConfig human = resolve_run_config(unset("ant", "human"));
  EXPECT_EQ(human.samples, 1);
  EXPECT_EQ(human.llm, "none");
  // The humanoid's two Table I human rows: `human` trains on the official velocity task,
  // `human-alive` on the env's own (curriculum) task with the alive bonus.
  RunConfig plain = resolve_run_config(unset("humanoid-velocity", "human"));
  RunConfig alive = resolve_run_config(unset("humanoid-velocity", "human-alive"));
  EXPECT_EQ(alive.samples, 1);
  EXPECT_EQ(alive.llm, "none");
  EXPECT_EQ(subtask_training_options(plain, true, "").env_task, "velocity");
  EXPECT_EQ(subtask_training_options(alive, true, "").env_task, "");
  EXPECT_EQ(subtask_training_options(human, true, "").env_task, "");

  RunConfig her = resolve_run_config(unset("fetch-push", "her"));
  EXPECT_EQ(her.algo, Algo::kSac);
  EXPECT_TRUE(run_learner_spec(her).sac.her);
  EXPECT_EQ(her.sac_preset, "robotics");  // the default: 1 gradient step per 4 transitions
  EXPECT_FLOAT_EQ(run_learner_spec(her).sac.utd_ratio, 0.25f);
  EXPECT_EQ(run_learner_spec(her).sac.actor_hidden, (std::vector<int>{128, 128}));
  RunConfig sb3 = unset("fetch-push", "her");
  sb3.sac_preset = "sb3";  // SB3's defaults: 1 gradient step per vector step of 16 envs
  EXPECT_FLOAT_EQ(run_learner_spec(resolve_run_config(sb3)).sac.utd_ratio, 1.0f / 16);
  EXPECT_EQ(resolve_run_config(unset("ant")).sac_preset, "");
  RunConfig bad = unset("ant");
  bad.sac_preset = "robotics";
  EXPECT_THROW(resolve_run_config(bad), std::invalid_argument);
  RunConfig h = unset("ant");
  h.eval_horizon = 5000;
  EXPECT_EQ(resolve_run_config(h).eval_horizon, 1000);  // clamped to the episode limit
}

// RunConfig's fields default to "not given", so a library caller's RunConfig{} gets what the
// CLI would choose: SAC for a goal env, the paper's K under --protocol paper.
TEST(RunConfigResolve, AFreshRunConfigLeavesEveryChoiceToTheEnv) {
  RunConfig push;
  push.env = "fetch-push";
  EXPECT_EQ(resolve_run_config(push).algo, Algo::kSac);
  EXPECT_EQ(resolve_run_config(push).samples, 3);
  RunConfig humanoid;
  humanoid.env = "humanoid-velocity";
  humanoid.protocol = Protocol::kPaper;
  EXPECT_EQ(resolve_run_config(humanoid).algo, Algo::kPpo);
  EXPECT_EQ(resolve_run_config(humanoid).samples, 4);
}

void expect_usage_error(const RunConfig& c, const std::string& message) {
  try {
    resolve_run_config(c);
    FAIL() << "expected: " << message;
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), message);
  }
}

TEST(RunConfigResolve, UsageErrorsNameTheFlag) {
  expect_usage_error(
      unset("ant", "sac"),
      "--method sac does not apply to env 'ant': it needs a goal-conditioned env (fetch-push, "
      "fetch-slide, antmaze-umaze, point-reach); methods for ant: curricullm, zeroshot, human");
  expect_usage_error(
      unset("humanoid-velocity", "her"),
      "--method her does not apply to env 'humanoid-velocity': it needs a goal-conditioned env "
      "(fetch-push, fetch-slide, antmaze-umaze, point-reach); methods for humanoid-velocity: "
      "curricullm, zeroshot, human, human-alive");
  expect_usage_error(unset("ant", "human-alive"),
                     "--method human-alive does not apply to env 'ant': the env has no human "
                     "reward with an alive bonus (the humanoid's Table I has that row); methods "
                     "for ant: curricullm, zeroshot, human");
  expect_usage_error(unset("pendulum", "sac"),
                     "--method sac does not apply to env 'pendulum': it needs a goal-conditioned "
                     "env (fetch-push, fetch-slide, antmaze-umaze, point-reach); methods for "
                     "pendulum: curricullm, zeroshot, human");
  RunConfig c = unset("ant", "human");
  c.samples = 3;
  expect_usage_error(c,
                     "--method human trains one candidate (a built-in reward); --samples must "
                     "be 1");
  try {
    method_from_flag("--method", "random");
    ADD_FAILURE() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "unknown --method 'random' (expected curricullm, zeroshot, human, human-alive, "
                 "sac or her)");
  }
  c = unset("fetch-push", "her");
  c.algo = Algo::kPpo;
  expect_usage_error(c, "--method her trains SAC; --algo ppo does not apply");
  c = unset("ant");
  c.llm = "replay:/nonexistent/t.jsonl";
  expect_usage_error(c, "--llm replay:/nonexistent/t.jsonl: no such file");
  c = unset("ant");
  c.llm = "gpt";
  expect_usage_error(c, "unknown --llm 'gpt' (expected builtin, openai or replay:PATH)");
  c = unset("ant");
  c.samples = 17;
  expect_usage_error(c, "--samples must be in [1, 16] (got 17)");
  EXPECT_THROW(resolve_run_config(unset("no-such-env")), std::invalid_argument);
}

TEST(RunConfigResolve, PpoWorkBuffersFitTheUpdateSlices) {
  RunConfig c = resolve_run_config(unset("ant"));
  c.num_envs = 64;  // 64 x 24 / 4 minibatches / 8 slices = 48 samples per slice
  EXPECT_EQ(run_learner_spec(c).ppo.chunk, 48);
  c.num_envs = 4096;
  EXPECT_EQ(run_learner_spec(c).ppo.chunk, 512);
  c.num_envs = 4;
  EXPECT_EQ(run_learner_spec(c).ppo.chunk, 32);
}

// --ppo name=value overrides reach the learner (after the defaults, before the work buffers
// are sized), round-trip through config.json, and are refused for SAC or an unknown name.
TEST(RunConfigResolve, PpoOptionsReachTheLearnerAndConfigJson) {
  RunConfig c = unset("ant");
  c.ppo_options = {"reward_scale=0.05", "minibatches=8"};
  c = resolve_run_config(c);
  c.num_envs = 64;  // 64 x 24 / 8 minibatches / 8 slices = 24 samples -> the 32 floor
  LearnerSpec l = run_learner_spec(c);
  EXPECT_EQ(l.ppo.reward_scale, 0.05f);
  EXPECT_EQ(l.ppo.minibatches, 8);
  EXPECT_EQ(l.ppo.chunk, 32);
  const std::string json = run_config_json(c);
  EXPECT_NE(json.find("\"ppo\": [\n        \"reward_scale=0.05\",\n        \"minibatches=8\"\n"
                      "    ]"),
            std::string::npos)
      << json;
  EXPECT_EQ(parse_run_config(json, "config.json").ppo_options, c.ppo_options);
  EXPECT_EQ(run_config_json(resolve_run_config(unset("ant"))).find("\"ppo\": ["),
            std::string::npos);
  RunConfig sac = unset("fetch-push", "her");
  sac.ppo_options = {"epochs=3"};
  expect_usage_error(sac, "--ppo applies to PPO runs only (this run trains sac)");
  RunConfig unknown = unset("ant");
  unknown.ppo_options = {"epochs=0"};
  expect_usage_error(unknown, "--ppo 'epochs=0': '0' is not an integer from 1 to 1000000");
}

TEST(RunConfigResolve, SacOptionsOverrideThePresetAndReachConfigJson) {
  RunConfig c = unset("fetch-push", "her");
  c.sac_options = {"batch_size=512", "learning_starts=0", "tau=0.01"};
  c = resolve_run_config(c);
  LearnerSpec l = run_learner_spec(c);
  EXPECT_EQ(l.sac.batch_size, 512);
  EXPECT_EQ(l.sac.learning_starts, 0);
  EXPECT_EQ(l.sac.tau, 0.01f);
  EXPECT_EQ(l.sac.actor_hidden, SacConfig::robotics().actor_hidden);  // the rest is the preset's
  EXPECT_TRUE(l.sac.her);
  const std::string json = run_config_json(c);
  EXPECT_EQ(parse_run_config(json, "config.json").sac_options, c.sac_options);
  EXPECT_EQ(run_config_json(resolve_run_config(unset("fetch-push", "her"))).find("\"sac\": ["),
            std::string::npos);
  RunConfig ppo = unset("ant");
  ppo.sac_options = {"bf16=1"};
  expect_usage_error(ppo, "--sac applies to SAC runs only (this run trains ppo)");
  RunConfig zero = unset("fetch-push", "sac");
  zero.sac_options = {"init_ent_coef=0"};
  expect_usage_error(zero, "SAC: init_ent_coef must be > 0, got 0");
  RunConfig ppo_zero = unset("ant");
  ppo_zero.ppo_options = {"reward_scale=0"};
  expect_usage_error(ppo_zero, "PPO: reward_scale must be > 0, got 0");
  RunConfig her_carry = unset("fetch-push", "her");
  her_carry.sac_options = {"finetune_replay=1"};
  expect_usage_error(
      her_carry, "--sac finetune_replay=1 needs shards=1 and no HER (this run is --method her)");
  RunConfig sharded_carry = unset("fetch-push", "sac");
  sharded_carry.sac_options = {"finetune_replay=1"};
  sharded_carry.shards = 2;
  expect_usage_error(
      sharded_carry,
      "--sac finetune_replay=1 needs shards=1 and no HER (this run has --shards > 1)");
  RunConfig unknown = unset("fetch-push", "sac");
  unknown.sac_options = {"lr=1"};
  expect_usage_error(unknown,
                     "--sac 'lr=1': unknown option 'lr' (known: learning_rate, batch_size, "
                     "buffer_size, learning_starts, finetune_warmup, finetune_learning_rate, "
                     "finetune_replay, tau, gamma, utd_ratio, "
                     "target_update_interval, "
                     "init_ent_coef, auto_entropy, normalize_obs, her_k, bf16)");
}

TEST(LoopSeeds, DerivedSeedsAreDeterministicAndDistinct) {
  EXPECT_EQ(derive_seed(1, kSeedTrain, 2, 3), derive_seed(1, kSeedTrain, 2, 3));
  std::vector<uint64_t> seen;
  for (uint64_t seed : {0u, 1u})
    for (uint64_t purpose : {kSeedTrain, kSeedEval})
      for (uint64_t n = 1; n <= 3; ++n)
        for (uint64_t k = 0; k <= 3; ++k) seen.push_back(derive_seed(seed, purpose, n, k));
  std::sort(seen.begin(), seen.end());
  EXPECT_EQ(std::adjacent_find(seen.begin(), seen.end()), seen.end());
}

TEST(LoopBlocks, BlocksSplitEvenlyOverThreads) {
  EXPECT_EQ(balanced_block_size(192, 2), 48);  // 4 blocks, not 64 + 64 + 64 on 2 threads
  EXPECT_EQ(balanced_block_size(12, 2), 6);
  EXPECT_EQ(balanced_block_size(64, 1), 64);
  EXPECT_EQ(balanced_block_size(1000, 2), 63);  // 16 blocks
  EXPECT_EQ(balanced_block_size(1, 8), 1);
}

TEST(TrainCsv, HeaderRowsAndParsing) {
  const EnvSpec& ant = find_env_spec("ant");
  std::string h = train_csv_header(ant, {"surrogate_loss", "kl"});
  EXPECT_EQ(h,
            "step,mean_return,episode_length,success_rate,episodes,tracking_error,yaw_rate_error,"
            "surrogate_loss,kl,steps_per_s,time_physics_s,time_reward_s,time_env_other_s,"
            "time_inference_s,time_update_s,wall_time");
  GroupMetrics m;
  m.env_steps = 1536;
  m.mean_return = 2.5;
  m.mean_length = 30;
  m.episodes = 4;
  m.mean_metrics = {0.5, 0.25};
  m.losses = {-0.01, 0.002};
  m.steps_per_s = 1000;
  std::string row = train_csv_row(m, 1700000000.5);
  EXPECT_EQ(row, "1536,2.5,30,0,4,0.5,0.25,-0.01,0.002,1000,0,0,0,0,0,1700000000.500");
  CsvTable t = parse_csv(h + "\n" + row + "\n", "train.csv");
  ASSERT_EQ(t.rows.size(), 1u);
  EXPECT_EQ(t.column("kl"), 8);
  EXPECT_EQ(t.column("nope"), -1);
  EXPECT_EQ(t.rows[0][0], 1536);
  EXPECT_EQ(t.rows[0][t.column("wall_time")], 1700000000.5);
  try {
    parse_csv("a,b\n1,x\n", "f.csv");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "f.csv:2: 'x' is not a number");
  }
  try {
    parse_csv("a,b\n1\n", "f.csv");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "f.csv:2: 1 cells, the header has 2");
  }
}

// ---------------------------------------------------------------------------------------------
// Training K candidates in one batch
// ---------------------------------------------------------------------------------------------

CandidateTrainingOptions pendulum_options() {
  RunConfig c = unset("pendulum");
  c.num_envs = 8;
  c.steps_per_subtask = 8 * 24 * 2;  // two PPO rollouts
  c = resolve_run_config(c);
  return subtask_training_options(c, false, "");
}

// Rank r of R trains candidates [r K / R, (r + 1) K / R): rank 0 (which also runs the loop) the
// fewest; every candidate exactly once.
TEST(CandidateSplit, ContiguousSharesWithTheFewestOnRankZero) {
  using V = std::vector<int>;
  EXPECT_EQ(candidate_split(3, 2, 0), V({0}));
  EXPECT_EQ(candidate_split(3, 2, 1), V({1, 2}));
  EXPECT_EQ(candidate_split(1, 2, 0), V({}));
  EXPECT_EQ(candidate_split(1, 2, 1), V({0}));
  EXPECT_EQ(candidate_split(4, 4, 2), V({2}));
  EXPECT_EQ(candidate_split(5, 1, 0), V({0, 1, 2, 3, 4}));
  for (int k = 1; k <= 7; ++k)
    for (int r = 1; r <= 5; ++r) {
      V all;
      for (int rank = 0; rank < r; ++rank)
        for (int i : candidate_split(k, r, rank)) all.push_back(i);
      V expected(k);
      for (int i = 0; i < k; ++i) expected[i] = i;
      EXPECT_EQ(all, expected) << k << " candidates on " << r << " ranks";
    }
}

// Groups of P consecutive ranks: group g = rank / P trains candidate_split(K, R / P, g); every
// rank of a group the same candidates. P: the requested one when it divides the ranks and the
// shards, else (auto) 1 when the K candidates fill the ranks, or the largest P <= R / K that
// divides R and S.
TEST(CandidateSplit, GroupsOfRanksPerCandidate) {
  using V = std::vector<int>;
  EXPECT_EQ(group_candidates(3, 4, 2, 0), V({0}));
  EXPECT_EQ(group_candidates(3, 4, 2, 1), V({0}));
  EXPECT_EQ(group_candidates(3, 4, 2, 2), V({1, 2}));
  EXPECT_EQ(group_candidates(3, 4, 2, 3), V({1, 2}));
  EXPECT_EQ(group_candidates(3, 2, 1, 1), candidate_split(3, 2, 1));
  EXPECT_EQ(choose_ranks_per_candidate(0, 2, 3, 2), 1);  // K >= R: candidates across ranks
  EXPECT_EQ(choose_ranks_per_candidate(0, 2, 1, 2), 2);
  EXPECT_EQ(choose_ranks_per_candidate(0, 2, 1, 1), 1);  // one shard cannot be split
  EXPECT_EQ(choose_ranks_per_candidate(0, 8, 3, 4), 2);  // 8 / 3 = 2
  EXPECT_EQ(choose_ranks_per_candidate(0, 6, 1, 4), 2);  // 6 and 4: 2 divides both
  EXPECT_EQ(choose_ranks_per_candidate(0, 1, 1, 4), 1);
  EXPECT_EQ(choose_ranks_per_candidate(4, 8, 3, 4), 4);  // requested (two ranks idle)
  auto error = [](int requested, int ranks, int shards) {
    try {
      choose_ranks_per_candidate(requested, ranks, 3, shards);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(error(3, 4, 3), "--ranks-per-candidate 3 does not divide the job's 4 ranks");
  EXPECT_EQ(error(2, 4, 3),
            "--ranks-per-candidate 2 does not divide the run's 3 shards (--shards, config.json "
            "\"shards\")");
}

// --shards is part of the configuration: resolved to 1 when not given (whatever the rank
// count), checked against the envs, and written to config.json only when > 1.
TEST(RunConfigResolve, ShardsDefaultToOneSplitTheEnvsAndAreKeptWhenGiven) {
  RunConfig c = unset("pendulum");
  c.num_envs = 8;
  RunConfig plain = resolve_run_config(c);
  EXPECT_EQ(plain.shards, 1);
  EXPECT_EQ(run_config_json(plain).find("shards"), std::string::npos);
  EXPECT_EQ(run_learner_spec(plain).ppo.shards, 1);
  c.shards = 4;
  RunConfig four = resolve_run_config(c);
  EXPECT_NE(run_config_json(four).find("\"shards\": 4,"), std::string::npos);
  EXPECT_EQ(parse_run_config(run_config_json(four), "config.json").shards, 4);
  EXPECT_EQ(parse_run_config(run_config_json(plain), "config.json").shards, 1);
  EXPECT_EQ(run_learner_spec(four).ppo.shards, 4);
  c.shards = 3;
  try {
    resolve_run_config(c);
    ADD_FAILURE() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "--num-envs 8 does not split into 3 equal shards (--shards)");
  }
}

TEST(TrainCandidates, ACandidateTrainsTheSameWithOthersOrAlone) {
  const EnvSpec& spec = find_env_spec("pendulum");
  RewardKernel reward = builtin_reward_kernel(spec.human_reward);
  std::string dir = temp_dir("train_alone");
  CandidateTrainingOptions o = pendulum_options();
  ThreadPool pool(2);
  std::vector<TrainCandidate> both = {
      {1, reward.fn(), {}, derive_seed(7, kSeedTrain, 1, 1), dir + "/a1.ckpt", "", "", ""},
      {2, reward.fn(), {}, derive_seed(7, kSeedTrain, 1, 2), dir + "/a2.ckpt", "", "", ""}};
  int reports = 0;
  CandidateTraining t =
      train_candidates(spec, pool, both, o, {[&](int, const GroupMetrics&) { ++reports; }, {}, {}});
  ASSERT_EQ(t.outcomes.size(), 2u);
  EXPECT_TRUE(t.outcomes[0].ok && t.outcomes[1].ok);
  EXPECT_EQ(reports, 4);  // 2 candidates x 2 rollouts
  EXPECT_EQ(t.outcomes[1].rows.size(), 2u);
  EXPECT_EQ(t.outcomes[1].env_steps, 8 * 24 * 2);
  EXPECT_EQ(t.attempts, 1);
  // Candidate 2 alone, on one thread: the same checkpoint, byte for byte.
  ThreadPool one(1);
  std::vector<TrainCandidate> alone = {both[1]};
  alone[0].checkpoint = dir + "/b2.ckpt";
  train_candidates(spec, one, alone, o);
  EXPECT_EQ(read_file(dir + "/a2.ckpt"), read_file(dir + "/b2.ckpt"));
  EXPECT_NE(read_file(dir + "/a1.ckpt"), read_file(dir + "/a2.ckpt"));
  // Fine-tuning from a checkpoint starts from its policy.
  o.init_checkpoint = dir + "/a1.ckpt";
  std::vector<TrainCandidate> tuned = {both[0]};
  tuned[0].checkpoint = dir + "/c1.ckpt";
  train_candidates(spec, pool, tuned, o);
  EXPECT_NE(read_file(dir + "/c1.ckpt"), read_file(dir + "/a1.ckpt"));
}

// A learner whose policy turns into NaN after its first update (as a diverged one does); the
// batch rejects its actions naming the env.
class DivergingLearner : public Learner {
 public:
  DivergingLearner(std::unique_ptr<Learner> inner)
      : Learner(inner->begin(), inner->end()), inner_(std::move(inner)) {}
  Algo algo() const override { return inner_->algo(); }
  void act(const BatchEnv& batch, float* actions) override {
    inner_->act(batch, actions);
    if (inner_->updates() > 0)
      actions[static_cast<size_t>(begin()) * batch.action_dim()] = std::nanf("");
  }
  void observe(const BatchEnv& batch) override { inner_->observe(batch); }
  bool update_due() const override { return inner_->update_due(); }
  void update() override { inner_->update(); }
  const std::vector<std::string>& loss_names() const override { return inner_->loss_names(); }
  const std::vector<double>& losses() const override { return inner_->losses(); }
  double last_update_flops() const override { return 0; }
  double last_update_samples() const override { return 0; }
  Policy policy() const override { return inner_->policy(); }
  void save(const std::string& path) const override { inner_->save(path); }
  void load(const std::string& path) override { inner_->load(path); }
  void init_from(const std::string& path) override { inner_->init_from(path); }

 private:
  std::unique_ptr<Learner> inner_;
};

TEST(TrainCandidates, ACandidateThatBreaksDownFailsAndTheOthersAreUnaffected) {
  const EnvSpec& spec = find_env_spec("pendulum");
  RewardKernel reward = builtin_reward_kernel(spec.human_reward);
  std::string dir = temp_dir("train_broken");
  CandidateTrainingOptions o = pendulum_options();
  ThreadPool pool(2);
  std::vector<TrainCandidate> cands = {
      {1, reward.fn(), {}, derive_seed(7, kSeedTrain, 1, 1), dir + "/1.ckpt", "", "", ""},
      {2, reward.fn(), {}, derive_seed(7, kSeedTrain, 1, 2), dir + "/2.ckpt", "", "", ""}};
  CandidateTrainingOptions diverging = o;
  diverging.make_learner = [&](int index, int begin, int end, uint64_t seed) {
    std::unique_ptr<Learner> ppo =
        std::make_unique<PpoLearner>(spec, begin, end, o.learner.ppo, seed, 0, pool);
    if (index != 0) return ppo;
    return std::unique_ptr<Learner>(std::make_unique<DivergingLearner>(std::move(ppo)));
  };
  int restarts = 0;
  CandidateTraining t =
      train_candidates(spec, pool, cands, diverging, {{}, [&] { ++restarts; }, {}});
  ASSERT_EQ(t.outcomes.size(), 2u);
  EXPECT_FALSE(t.outcomes[0].ok);
  EXPECT_EQ(t.outcomes[0].failure, "training broke down: BatchEnv::step: action 0 of env 0 is NaN");
  EXPECT_TRUE(t.outcomes[1].ok);
  EXPECT_EQ(restarts, 1);
  EXPECT_EQ(t.attempts, 2);
  EXPECT_FALSE(file_exists(dir + "/1.ckpt"));
  std::vector<TrainCandidate> alone = {cands[1]};
  alone[0].checkpoint = dir + "/alone.ckpt";
  train_candidates(spec, pool, alone, o);
  EXPECT_EQ(read_file(dir + "/2.ckpt"), read_file(dir + "/alone.ckpt"));
}

// A PPO learner that, once it has made `updates` updates, stops the training in its act() (as a
// kill would: kStop) or emits a NaN action (as a diverged policy does: kDiverge).
class FailingPpo : public PpoLearner {
 public:
  enum Mode { kStop, kDiverge };
  FailingPpo(const EnvSpec& spec, int begin, int end, const PpoConfig& config, uint64_t seed,
             ThreadPool& pool, int64_t updates, Mode mode)
      : PpoLearner(spec, begin, end, config, seed, 0, pool), after_(updates), mode_(mode) {}
  void act(const BatchEnv& batch, float* actions) override {
    const bool failing = updates() >= after_;
    if (failing && mode_ == kStop) throw std::runtime_error("stopped");
    PpoLearner::act(batch, actions);
    if (failing) actions[static_cast<size_t>(begin()) * batch.action_dim()] = std::nanf("");
  }

 private:
  int64_t after_;
  Mode mode_;
};

// Resume points (loop_train.h): an interrupted training leaves each candidate's newest one; a
// later call goes on from it, and a candidate that breaks down after the resume sends the others
// back to that same point (never to one of the broken attempt), so they learn what they learn
// alone.
TEST(TrainCandidates, ResumePointsSurviveAStopAndABreakdownRestartsFromTheSamePoint) {
  namespace fs = std::filesystem;
  const EnvSpec& spec = find_env_spec("pendulum");
  RewardKernel reward = builtin_reward_kernel(spec.human_reward);
  const std::string dir = temp_dir("train_resume_points");
  CandidateTrainingOptions o = pendulum_options();
  o.steps = 8 * 24 * 4;     // four rollouts
  o.resume_every = 8 * 24;  // a resume point after each but the last
  ThreadPool pool(2);
  auto candidate = [&](int k, const std::string& where) {
    fs::create_directories(dir + "/" + where + std::to_string(k));
    return TrainCandidate{k,
                          reward.fn(),
                          {},
                          derive_seed(7, kSeedTrain, 1, static_cast<uint64_t>(k)),
                          dir + "/" + where + std::to_string(k) + "/policy.ckpt",
                          "",
                          "",
                          dir + "/" + where + std::to_string(k)};
  };
  auto resume_file_count = [&](const std::string& where) {
    int count = 0;
    for (const auto& e : fs::directory_iterator(dir + "/" + where))
      count += e.path().filename().string().rfind("resume_", 0) == 0 ? 1 : 0;
    return count;
  };
  std::vector<TrainCandidate> first = {candidate(1, "a"), candidate(2, "a")};
  CandidateTrainingOptions stopping = o;
  stopping.make_learner = [&](int, int begin, int end, uint64_t seed) {
    return std::unique_ptr<Learner>(std::make_unique<FailingPpo>(spec, begin, end, o.learner.ppo,
                                                                 seed, pool, 1, FailingPpo::kStop));
  };
  EXPECT_THROW(train_candidates(spec, pool, first, stopping), std::runtime_error);
  for (int k = 1; k <= 2; ++k) {
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(dir + "/a" + std::to_string(k)))
      files.push_back(e.path().filename().string());
    std::sort(files.begin(), files.end());
    EXPECT_EQ(files, std::vector<std::string>({"resume_192.ckpt", "resume_192.rows"}));
  }
  fs::copy(dir + "/a2", dir + "/b2");
  fs::copy(dir + "/a1", dir + "/c1");
  fs::copy(dir + "/a2", dir + "/c2");
  // Candidate 2 alone from its resume point.
  CandidateTraining alone = train_candidates(spec, pool, {candidate(2, "b")}, o);
  EXPECT_EQ(alone.resumed_from, 192);
  ASSERT_TRUE(alone.outcomes[0].ok);
  ASSERT_EQ(alone.outcomes[0].rows.size(), 4u);  // 1 restored, 3 trained
  EXPECT_EQ(alone.outcomes[0].rows[0].env_steps, 192);
  EXPECT_EQ(alone.outcomes[0].env_steps, 768);
  EXPECT_EQ(resume_file_count("b2"), 0);
  // Both again, candidate 1 diverging in the last rollout, after the resume points at 384 and
  // 576 were written: candidate 2 starts again from 192, not 576.
  CandidateTrainingOptions diverging = o;
  diverging.make_learner = [&](int index, int begin, int end, uint64_t seed) {
    if (index != 0)
      return std::unique_ptr<Learner>(
          std::make_unique<PpoLearner>(spec, begin, end, o.learner.ppo, seed, 0, pool));
    return std::unique_ptr<Learner>(std::make_unique<FailingPpo>(
        spec, begin, end, o.learner.ppo, seed, pool, 3, FailingPpo::kDiverge));
  };
  int resumes = 0;
  CandidateTraining t =
      train_candidates(spec, pool, {candidate(1, "c"), candidate(2, "c")}, diverging,
                       {{}, {}, [&](int, const CandidateOutcome& restored) {
                          EXPECT_EQ(restored.rows.size(), 1u);
                          ++resumes;
                        }});
  EXPECT_EQ(t.attempts, 2);
  EXPECT_FALSE(t.outcomes[0].ok);
  ASSERT_TRUE(t.outcomes[1].ok);
  EXPECT_EQ(t.resumed_from, 192);
  EXPECT_EQ(resumes, 3);  // both, then candidate 2 again
  EXPECT_EQ(read_file(dir + "/c2/policy.ckpt"), read_file(dir + "/b2/policy.ckpt"));
  EXPECT_TRUE(fs::is_empty(dir + "/c1"));
  EXPECT_EQ(resume_file_count("c2"), 0);
}

// The hard case for the sandbox: a reward whose integer divisor is zero only in a narrow band of
// the state (theta in [2.5, 2.6) rad), compiled with the sandbox's AST checks off (they refuse it,
// see JitSandbox) so that the run-time guard is what is tested. The compile-time probe (inputs 0
// and
// [-2, 2]) never lands in the band; a swinging pendulum does. (100 / band, not 1 / band: LLVM
// folds 1 / x into a select that cannot trap.)
TEST(TrainCandidates, ACandidateWhoseRewardFaultsFailsAndTheOthersAreUnaffected) {
  const EnvSpec& spec = find_env_spec("pendulum");
  jit::TestSwitches switches;
  switches.layers.preprocessor_and_ast_checks = false;
  CompileOptions co;
  co.use_cache = false;
  CompileResult faulty =
      jit::compile_reward_for_test(spec.schema,
                                   "float reward_curriculum(const State& s) {\n"
                                   "  int band = (int)(s.theta * 10.0f) - 25;\n"
                                   "  return -s.theta * s.theta + (float)(100 / band);\n"
                                   "}\n",
                                   co, switches);
  ASSERT_TRUE(faulty.ok) << faulty.diagnostics;
  RewardKernel reward = builtin_reward_kernel(spec.human_reward);
  std::string dir = temp_dir("train_fault");
  CandidateTrainingOptions o = pendulum_options();
  o.steps = 8 * 24 * 8;
  ThreadPool pool(2);
  std::vector<TrainCandidate> cands = {
      {1, reward.fn(), {}, derive_seed(7, kSeedTrain, 1, 1), dir + "/1.ckpt", "", "", ""},
      {2, faulty.kernel.fn(), {}, derive_seed(7, kSeedTrain, 1, 2), dir + "/2.ckpt", "", "", ""}};
  int restarts = 0;
  CandidateTraining t = train_candidates(spec, pool, cands, o, {{}, [&] { ++restarts; }, {}});
  ASSERT_EQ(t.outcomes.size(), 2u);
  EXPECT_TRUE(t.outcomes[0].ok);
  EXPECT_FALSE(t.outcomes[1].ok);
  EXPECT_EQ(t.outcomes[1].failure.rfind(
                "training broke down: reward kernel of env group 1 stopped with SIGFPE "
                "(arithmetic fault, e.g. integer division by zero) on envs [",
                0),
            0u)
      << t.outcomes[1].failure;
  EXPECT_EQ(restarts, 1);
  EXPECT_FALSE(file_exists(dir + "/2.ckpt"));
  // The survivor trained as if it had been alone.
  std::vector<TrainCandidate> alone = {cands[0]};
  alone[0].checkpoint = dir + "/alone.ckpt";
  train_candidates(spec, pool, alone, o);
  EXPECT_EQ(read_file(dir + "/1.ckpt"), read_file(dir + "/alone.ckpt"));
  // Evaluation rollouts of such a kernel name the candidate's group the same way.
  Policy policy = load_policy(dir + "/1.ckpt");
  try {
    evaluate_candidates(spec, pool,
                        {{1, &policy, reward.fn(), {}}, {2, &policy, faulty.kernel.fn(), {}}},
                        {64, 0, 3, {}});
    FAIL();
  } catch (const RewardKernelFault& f) {
    EXPECT_EQ(f.group, 1);
  }
}

// ---------------------------------------------------------------------------------------------
// Evaluation rollouts
// ---------------------------------------------------------------------------------------------

// --protocol paper: the paper's K (4 for the humanoid) when --samples is not given, and the
// official HER baseline's learning_starts of 16000 env steps.
TEST(PaperProtocol, SamplesAndHerLearningStartsAsTheOfficialCode) {
  for (auto [env, protocol, k] : {std::tuple{"humanoid-velocity", "paper", 4},
                                  {"humanoid-velocity", "full", 3},
                                  {"fetch-push", "paper", 3},
                                  {"ant", "paper", 3}}) {
    RunConfig c = unset(env);
    c.protocol = parse_protocol(protocol);
    EXPECT_EQ(resolve_run_config(c).samples, k) << env << " " << protocol;
  }
  RunConfig her = unset("fetch-push");
  her.method = Method::kHer;
  her = resolve_run_config(her);
  const int64_t full_starts = run_learner_spec(her).sac.learning_starts;
  EXPECT_NE(full_starts, 16000);
  her.protocol = Protocol::kPaper;
  EXPECT_EQ(run_learner_spec(her).sac.learning_starts, 16000);
  her.method = Method::kSac;
  EXPECT_EQ(run_learner_spec(her).sac.learning_starts, full_starts);  // SAC keeps its own
}

// An ant policy after 96 env steps of PPO on `reward` (what the evaluation tests roll out).
Policy tiny_ant_policy(const std::string& name, const RewardKernel& reward, ThreadPool& pool) {
  const EnvSpec& spec = find_env_spec("ant");
  const std::string dir = temp_dir(name);
  RunConfig c = unset("ant");
  c.num_envs = 4;
  c.steps_per_subtask = 96;
  c = resolve_run_config(c);
  train_candidates(spec, pool, {{1, reward.fn(), {}, 11, dir + "/p.ckpt", "", "", ""}},
                   subtask_training_options(c, false, ""));
  return load_policy(dir + "/p.ckpt");
}

// --protocol paper's Step 3: one env per candidate on the same stream, `steps` steps with
// auto-reset, variables and episode length only.
TEST(PaperRollout, OneEnvPerCandidateOnTheSameStreamAndOnlyVariablesAndLength) {
  const EnvSpec& spec = find_env_spec("ant");
  RewardKernel reward = builtin_reward_kernel(spec.human_reward);
  ThreadPool pool(2);
  Policy p = tiny_ant_policy("paper_rollout", reward, pool);
  EXPECT_EQ(paper_rollout_steps(spec), 1000);
  EXPECT_EQ(paper_rollout_steps(find_env_spec("fetch-push")), 7000);
  std::vector<EvalCandidate> two = {{1, &p, reward.fn(), {}}, {2, &p, reward.fn(), {}}};
  std::vector<CandidateStatistics> st = paper_rollout_statistics(spec, pool, two, 300, 5);
  ASSERT_EQ(st.size(), 2u);
  EXPECT_EQ(st[1].agent, 2);
  EXPECT_TRUE(st[0].terminations.empty());
  EXPECT_TRUE(st[0].metrics.empty());
  EXPECT_FALSE(st[0].has_success);
  EXPECT_GE(st[0].episodes, 1);
  EXPECT_GT(st[0].episode_length.mean, 0);
  EXPECT_LE(st[0].episode_length.mean, 300);
  ASSERT_EQ(st[0].variables.size(), spec.schema.variables().size());
  for (size_t v = 0; v < st[0].variables.size(); ++v)
    for (size_t k = 0; k < st[0].variables[v].components.size(); ++k) {
      EXPECT_EQ(st[0].variables[v].components[k].mean, st[1].variables[v].components[k].mean);
      EXPECT_EQ(st[0].variables[v].components[k].std, st[1].variables[v].components[k].std);
    }
  ThreadPool one(1);
  std::vector<CandidateStatistics> alone = paper_rollout_statistics(spec, one, {two[1]}, 300, 5);
  EXPECT_EQ(alone[0].episode_length.mean, st[1].episode_length.mean);
  EXPECT_EQ(alone[0].variables[3].components[0].mean, st[1].variables[3].components[0].mean);
  EXPECT_THROW(paper_rollout_statistics(spec, pool, two, 0, 5), std::invalid_argument);
  // Under a view of the schema (protocol_env_spec's paper scales) the statistics are the values
  // reward code saw: joint_vel shown x0.2 over columns that hold x0.1 doubles, the rest is equal.
  EnvSpec view = spec;
  view.schema = rescaled_schema(spec.schema, {{"joint_vel", {0.2f}}});
  std::vector<CandidateStatistics> shown = paper_rollout_statistics(view, pool, two, 300, 5);
  const int joint_vel = spec.schema.find("joint_vel");
  for (size_t v = 0; v < st[0].variables.size(); ++v)
    for (size_t k = 0; k < st[0].variables[v].components.size(); ++k) {
      const double factor = static_cast<int>(v) == joint_vel ? 2.0 : 1.0;
      EXPECT_EQ(shown[0].variables[v].components[k].mean,
                factor * st[0].variables[v].components[k].mean)
          << v << " " << k;
      EXPECT_EQ(shown[0].variables[v].components[k].std,
                factor * st[0].variables[v].components[k].std)
          << v << " " << k;
    }
}

TEST(EvaluateCandidates, CommonRandomNumbersHorizonAndThreadCount) {
  const EnvSpec& spec = find_env_spec("ant");
  RewardKernel reward = builtin_reward_kernel(spec.human_reward);
  ThreadPool pool(2);
  Policy p = tiny_ant_policy("eval", reward, pool);
  // The same policy, kernel and ranges as agents 1 and 2: identical statistics.
  std::vector<EvalCandidate> two = {{1, &p, reward.fn(), {}}, {2, &p, reward.fn(), {}}};
  RolloutSettings s{3, 40, 5, {}};
  std::vector<CandidateStatistics> st = evaluate_candidates(spec, pool, two, s);
  ASSERT_EQ(st.size(), 2u);
  EXPECT_EQ(st[0].agent, 1);
  EXPECT_EQ(st[1].agent, 2);
  EXPECT_EQ(st[0].episodes, 3);
  EXPECT_LE(st[0].episode_length.mean, 40);
  ASSERT_EQ(st[0].variables.size(), spec.schema.variables().size());
  EXPECT_EQ(st[0].metrics.size(), spec.metric_names.size());
  for (size_t v = 0; v < st[0].variables.size(); ++v)
    for (size_t k = 0; k < st[0].variables[v].components.size(); ++k) {
      EXPECT_EQ(st[0].variables[v].components[k].mean, st[1].variables[v].components[k].mean);
      EXPECT_EQ(st[0].variables[v].components[k].std, st[1].variables[v].components[k].std);
    }
  EXPECT_EQ(st[0].episode_length.mean, st[1].episode_length.mean);
  double fractions = 0;
  for (const auto& [cause, f] : st[0].terminations) fractions += f;
  EXPECT_DOUBLE_EQ(fractions, 1.0);  // cut episodes count as timeouts
  // One thread: bitwise the same numbers.
  ThreadPool one(1);
  std::vector<CandidateStatistics> st1 = evaluate_candidates(spec, one, two, s);
  EXPECT_EQ(st1[0].episode_length.mean, st[0].episode_length.mean);
  EXPECT_EQ(st1[0].metrics[0].second.mean, st[0].metrics[0].second.mean);
  EXPECT_EQ(st1[0].variables[3].components[0].mean, st[0].variables[3].components[0].mean);
  // Final metrics: the JSON reads back exactly.
  FinalMetrics f = evaluate_final(spec, pool, p, {4, 40, 9, {}});
  EXPECT_EQ(f.episodes, 4);
  EXPECT_EQ(f.horizon, 40);
  FinalMetrics back = parse_final_metrics(final_metrics_json(f), "m.json");
  EXPECT_EQ(final_metrics_json(back), final_metrics_json(f));
  EXPECT_EQ(back.episode_return.mean, f.episode_return.mean);
  try {
    evaluate_final(find_env_spec("pendulum"), pool, p, {4, 0, 0, {}}, "p.ckpt");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "p.ckpt was trained on 'ant', not 'pendulum'");
  }
}

// ---------------------------------------------------------------------------------------------
// Report building blocks
// ---------------------------------------------------------------------------------------------

TEST(Report, SvgChartAndEscaping) {
  EXPECT_EQ(html_escape("a<b>&\"c\""), "a&lt;b&gt;&amp;&quot;c&quot;");
  std::string svg = svg_line_chart("mean_return", {0, 1, 2}, {1, 3, 2});
  EXPECT_EQ(svg.rfind("<svg xmlns=\"http://www.w3.org/2000/svg\"", 0), 0u);
  EXPECT_NE(svg.find(">mean_return</text>"), std::string::npos);
  size_t points = svg.find("points=\"");
  ASSERT_NE(points, std::string::npos);
  std::string list = svg.substr(points + 8, svg.find('"', points + 8) - points - 8);
  EXPECT_EQ(std::count(list.begin(), list.end(), ','), 3);  // three x,y pairs
  EXPECT_NE(svg_line_chart("t", {}, {}).find("no data"), std::string::npos);
  EXPECT_THROW(render_report(temp_dir("not_a_run")), std::runtime_error);
}

}  // namespace
}  // namespace curricullm
