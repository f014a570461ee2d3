// Every method on every env it applies to, at tiny budgets where episodes finish and HER
// relabels, each run ending with a metrics.json and a learning curve; methods that do not apply
// are refused naming the env and the ones that do. Also: the learning curve's files and x axis,
// and training bit for bit unchanged by the curve's evaluations.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "core/io.h"
#include "curriculum/json_util.h"
#include "curriculum/loop.h"
#include "curriculum/loop_train.h"
#include "curriculum/run_dir.h"
#include "curriculum/transcript.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

namespace fs = std::filesystem;

std::string temp_dir(const std::string& name) {
  std::string d = fs::temp_directory_path().string() + "/curricullm_matrix_" + name;
  fs::remove_all(d);
  return d;
}

// Tiny budgets: PPO 8 envs x one rollout per subtask; SAC a few episodes of 8 envs (enough for
// finished episodes, so HER has something to relabel).
RunConfig tiny(const std::string& env, const std::string& method) {
  const EnvSpec& spec = find_env_spec(env);
  RunConfig c;
  c.env = env;
  c.method = method_from_flag("--method", method);
  if (method == "curricullm" || method == "zeroshot") c.samples = 2;
  c.num_envs = 8;
  const bool sac = spec.goal.dim > 0;
  const int64_t episode = std::min(spec.max_episode_steps, 60);
  c.steps_per_subtask = sac ? 8 * (episode + 90) : 8 * 24;  // past learning_starts (1000)
  c.final_steps = c.steps_per_subtask;
  if (method == "her" && spec.max_episode_steps > 100) {  // antmaze: two whole 700-step episodes
    c.num_envs = 2;
    c.final_steps = 2 * (spec.max_episode_steps + 20);
  }
  c.max_tasks = spec.max_episode_steps > 100 && sac ? 2 : 5;  // antmaze: 700-step episodes
  c.eval_episodes = 2;
  c.eval_horizon = 30;
  c.final_episodes = 3;
  c.curve_episodes = 2;
  c.seed = 2;
  return c;
}

LoopOptions options(const std::string& dir, const RunConfig& config) {
  LoopOptions o;
  o.dir = dir;
  o.config = config;
  o.threads = 2;
  o.compile.cache_dir = fs::temp_directory_path().string() + "/curricullm_matrix_jit_cache";
  return o;
}

class MethodMatrix : public testing::TestWithParam<std::string> {};

TEST_P(MethodMatrix, EveryApplicableMethodRunsToItsMetrics) {
  const std::string env = GetParam();
  const EnvSpec& spec = find_env_spec(env);
  std::vector<std::string> expected = {"curricullm", "zeroshot"};
  if (!spec.human_reward.empty()) expected.push_back("human");
  if (!spec.human_alive_reward.empty()) expected.push_back("human-alive");
  if (spec.goal.dim > 0) expected.insert(expected.end(), {"sac", "her"});
  std::vector<std::string> applicable;
  for (Method m : applicable_methods(spec)) applicable.push_back(method_name(m));
  ASSERT_EQ(applicable, expected);
  for (const char* method_name : {"curricullm", "zeroshot", "human", "human-alive", "sac", "her"}) {
    const std::string method = method_name;
    SCOPED_TRACE(env + " / " + method);
    RunConfig c = tiny(env, method);
    if (std::find(expected.begin(), expected.end(), method) == expected.end()) {
      try {
        resolve_run_config(c);
        ADD_FAILURE() << "accepted";
      } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("--method " + std::string(method) +
                                             " does not apply to env '" + env + "'"),
                  std::string::npos)
            << e.what();
        EXPECT_NE(std::string(e.what()).find("methods for " + env + ": curricullm, zeroshot"),
                  std::string::npos)
            << e.what();
      }
      continue;
    }
    const std::string dir = temp_dir(env + "_" + method);
    LoopResult r = run_loop(options(dir, c));
    ASSERT_TRUE(file_exists(dir + "/metrics.json"));
    EXPECT_EQ(r.final.episodes, 3);
    rapidjson::Document m;
    json_parse(m, read_file(dir + "/metrics.json"), "metrics.json");
    EXPECT_STREQ(m["method"].GetString(), method.c_str());
    EXPECT_EQ(m["final"]["metrics"].MemberCount(), spec.metric_names.size());
    // The run's curve starts at the initial policy and ends at the lineage's last step.
    CsvTable curve = parse_csv(read_file(dir + "/curve.csv"), "curve.csv");
    ASSERT_GE(curve.rows.size(), 2u);
    EXPECT_EQ(curve.rows.front()[0], 0);
    EXPECT_EQ(curve.rows.back()[0], m["env_steps_chosen_lineage"].GetInt64());
    EXPECT_EQ(curve.rows.back()[1], m["env_steps_all_candidates"].GetInt64());
    if (method == "her" || (spec.goal.dim > 0 && spec.max_episode_steps <= 100)) {
      // Episodes finished during training (so HER had episodes to relabel) and SAC updated.
      RunDir run = RunDir::open(dir);
      const int last = static_cast<int>(run.read_curriculum().size());
      const int chosen = run.read_decision(last).agent;
      CsvTable train = parse_csv(read_file(run.candidate_file(last, chosen, "train.csv")), "t");
      double episodes = 0, critic = 0;
      for (const auto& row : train.rows) {
        episodes += row[train.column("episodes")];
        critic += std::fabs(row[train.column("critic_loss")]);
      }
      EXPECT_GE(episodes, c.num_envs) << "no finished training episodes";
      EXPECT_GT(critic, 0) << "no SAC update";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllEnvs, MethodMatrix, testing::ValuesIn(env_names()),
                         [](const testing::TestParamInfo<std::string>& i) {
                           std::string n = i.param;
                           std::replace(n.begin(), n.end(), '-', '_');
                           return n;
                         });

// --protocol paper's Gym zero-shot: the K samples are trained independently and all of them are
// results: no evaluator is asked, and metrics.json's final evaluation pools the samples' own.
TEST(PaperZeroshot, GymSamplesAreAllResultsWithoutAPick) {
  const std::string dir = temp_dir("paper_zeroshot");
  RunConfig c = tiny("point-reach", "zeroshot");
  c.protocol = Protocol::kPaper;
  c.samples = 3;
  LoopResult r = run_loop(options(dir, c));
  ASSERT_EQ(r.decisions.size(), 1u);
  EXPECT_EQ(r.decisions[0].agent, 1);
  EXPECT_EQ(r.decisions[0].reason,
            "No pick (the paper's Gym zero-shot baseline): the samples are trained independently "
            "and the final evaluation pools every one that trained; this agent is only the "
            "policy `latest` points to.");
  size_t evaluations = 0;
  for (const TranscriptRecord& t : read_transcript(dir + "/transcript.jsonl"))
    evaluations += t.tag.step == "evaluation" ? 1 : 0;
  EXPECT_EQ(evaluations, 0u);
  rapidjson::Document m;
  json_parse(m, read_file(dir + "/metrics.json"), "metrics.json");
  const rapidjson::Value& samples = m["final_pooled_over_samples"];
  ASSERT_EQ(samples.Size(), 3u);
  EXPECT_EQ(m["final"]["episodes"].GetInt(), 3 * c.final_episodes);
  double success = 0, length = 0;
  for (rapidjson::SizeType k = 0; k < samples.Size(); ++k) {
    EXPECT_EQ(samples[k]["candidate"].GetInt(), static_cast<int>(k) + 1);
    EXPECT_EQ(samples[k]["final"]["episodes"].GetInt(), c.final_episodes);
    success += samples[k]["final"]["success_rate"].GetDouble() / 3;
    length += samples[k]["final"]["episode_length"][0].GetDouble() / 3;
  }
  EXPECT_NEAR(m["final"]["success_rate"].GetDouble(), success, 1e-12);
  EXPECT_NEAR(m["final"]["episode_length"][0].GetDouble(), length, 1e-9);
  // The full protocol's zero-shot asks the evaluator and has no pooled list.
  const std::string full_dir = temp_dir("full_zeroshot");
  RunConfig full = tiny("point-reach", "zeroshot");
  full.samples = 3;
  run_loop(options(full_dir, full));
  json_parse(m, read_file(full_dir + "/metrics.json"), "metrics.json");
  EXPECT_FALSE(m.HasMember("final_pooled_over_samples"));
  EXPECT_EQ(m["final"]["episodes"].GetInt(), c.final_episodes);
}

// The humanoid's two Table I human rows: each trains its own built-in reward (and `human` the
// official velocity task, EnvSpec::human_task, on its +-1 m/s commands, EnvSpec::human_goals),
// one candidate, no LLM.
TEST(HumanBaselines, TheHumanoidHasThePlainAndTheAliveBonusRow) {
  for (const char* method : {"human", "human-alive"}) {
    SCOPED_TRACE(method);
    const std::string dir = temp_dir(std::string("humanoid_") + method);
    RunConfig c = tiny("humanoid-velocity", method);
    c.eval_horizon = 20;
    run_loop(options(dir, c));
    const std::string kernel =
        std::string(method) == "human" ? "humanoid_human" : "humanoid_human_alive";
    EXPECT_EQ(read_file(dir + "/subtask_1/candidate_1/compile.log"),
              "built-in reward '" + kernel + "' (compiled ahead of time; no JIT, no LLM)\n");
    rapidjson::Document m;
    json_parse(m, read_file(dir + "/metrics.json"), "metrics.json");
    EXPECT_STREQ(m["method"].GetString(), method);
    const GoalRanges trained =
        RunDir::open(dir).read_candidate_task_code(1, 1, find_env_spec("humanoid-velocity")).goals;
    const float speed = std::string(method) == "human" ? 1.0f : 2.0f;
    EXPECT_EQ(trained.lo, (std::vector<float>{-speed, -speed, static_cast<float>(-M_PI)}));
    EXPECT_EQ(trained.hi, (std::vector<float>{speed, speed, static_cast<float>(M_PI)}));
    rapidjson::Document curriculum;
    json_parse(curriculum, read_file(dir + "/curriculum.json"), "curriculum.json");
    EXPECT_EQ(std::string(curriculum["subtasks"][0]["reason"].GetString()),
              std::string(method) == "human"
                  ? "The human baseline trains on the target task only, on its reference task's "
                    "command ranges (lin_vel_x: [-1, 1]; lin_vel_y: [-1, 1]; heading: [-3.1415927, "
                    "3.1415927]), and is evaluated on the target's."
                  : "The human-alive baseline trains on the target task only.");
    // The target task is the same for both: the curve and the final evaluation's episodes.
    EXPECT_EQ(m["final"]["episodes"].GetInt(), c.final_episodes);
  }
}

// x = cumulative env steps of the chosen lineage: subtask n's points sit at (n-1) subtasks'
// steps plus the candidate's own; the run's curve joins the chosen candidates' segments and
// counts every trained candidate's steps beside it.
TEST(LearningCurve, FilesAndTheirXAxis) {
  const std::string dir = temp_dir("curve_axis");
  RunConfig c = tiny("point-reach", "curricullm");
  c.eval_every = 200;
  run_loop(options(dir, c));
  RunDir run = RunDir::open(dir);
  const int subtasks = static_cast<int>(run.read_curriculum().size());
  ASSERT_GE(subtasks, 2);
  const int64_t per = c.steps_per_subtask;
  std::vector<double> joined;
  for (int n = 1; n <= subtasks; ++n)
    for (int k = 1; k <= 2; ++k) {
      SCOPED_TRACE("subtask " + std::to_string(n) + " candidate " + std::to_string(k));
      const std::string text = read_file(run.candidate_file(n, k, "curve.csv"));
      EXPECT_EQ(text.substr(0, text.find('\n')),
                "lineage_step,step,success_rate,mean_return,episode_length,final_distance");
      CsvTable t = parse_csv(text, "curve.csv");
      ASSERT_FALSE(t.rows.empty());
      for (const auto& row : t.rows) EXPECT_EQ(row[0], (n - 1) * per + row[1]);
      EXPECT_EQ(t.rows.back()[1], per);  // the end of training
      if (n == 1) {
        EXPECT_EQ(t.rows.front()[1], 0);  // the initial policy
      }
      if (k == run.read_decision(n).agent)
        for (const auto& row : t.rows) joined.push_back(row[0]);
    }
  CsvTable all = parse_csv(read_file(dir + "/curve.csv"), "curve.csv");
  ASSERT_EQ(all.rows.size(), joined.size());
  for (size_t i = 0; i < joined.size(); ++i) {
    EXPECT_EQ(all.rows[i][0], joined[i]);
    const int n = static_cast<int>(all.rows[i][2]);
    EXPECT_EQ(all.rows[i][1], 2 * all.rows[i][0]);  // two candidates trained every subtask
    EXPECT_EQ(all.rows[i][3], run.read_decision(n).agent);
  }
}

TEST(LearningCurve, TrainingIsBitwiseTheSameWithAndWithoutIt) {
  for (const char* env : {"point-reach", "pendulum"}) {
    SCOPED_TRACE(env);
    RunConfig with = tiny(env, "curricullm"), without = with;
    without.curve_episodes = 0;
    const std::string a = temp_dir(std::string("with_") + env),
                      b = temp_dir(std::string("without_") + env);
    run_loop(options(a, with));
    run_loop(options(b, without));
    EXPECT_TRUE(file_exists(a + "/curve.csv"));
    EXPECT_FALSE(file_exists(b + "/curve.csv"));
    RunDir run = RunDir::open(a);
    for (int n = 1; n <= static_cast<int>(run.read_curriculum().size()); ++n)
      for (int k = 1; k <= 2; ++k) {
        const std::string rel =
            "/subtask_" + std::to_string(n) + "/candidate_" + std::to_string(k) + "/policy.ckpt";
        EXPECT_EQ(read_file(a + rel), read_file(b + rel)) << rel;
      }
    rapidjson::Document ma, mb;
    json_parse(ma, read_file(a + "/metrics.json"), "a");
    json_parse(mb, read_file(b + "/metrics.json"), "b");
    EXPECT_TRUE(ma["final"] == mb["final"]);
  }
}

}  // namespace
}  // namespace curricullm
