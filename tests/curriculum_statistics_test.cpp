// The statistics text the evaluator reads: exact format, read-back, and the accumulator's numbers.
#include <gtest/gtest.h>

#include <cmath>

#include "curriculum/statistics.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

EnvSpec tiny_spec() {
  EnvSpec s;
  s.name = "tiny";
  s.schema = Schema({{"vel", 2, "m/s", {1.0f}, "velocity"}, {"is_alive", 1, "", {1.0f}, "alive"}});
  s.max_episode_steps = 100;
  s.control_dt = 0.05f;
  s.termination_causes = {"fell"};
  s.metric_names = {"tracking_error"};
  return s;
}

TEST(Statistics, FormatIsExact) {
  CandidateStatistics a;
  a.agent = 1;
  a.episodes = 4;
  a.episode_length = {81.25, 21.03};
  a.terminations = {{"timeout", 0.625}, {"fell", 0.375}};
  a.has_success = true;
  a.success_rate = 0.125;
  a.metrics = {{"tracking_error", {0.41234, 0.1}}};
  a.variables = {{"vel", {{0.0123456, 0.5774}, {-0.003, 0.58}}}, {"is_alive", {{0.998, 0.04}}}};
  StatisticsReport r = make_report(
      tiny_spec(), 4, {a, failed_candidate(2, "did not compile:\nreward.cpp:1:1: error: x")});
  EXPECT_EQ(format_statistics(r),
            "Rollout statistics (4 episodes per agent; max episode length 100 steps = 5 s):\n"
            "Agent 1:\n"
            "  episode length: 81.25 ± 21.03 steps\n"
            "  termination: timeout 62.5%, fell 37.5%\n"
            "  success rate: 12.5%\n"
            "  metric tracking_error: 0.4123 ± 0.1\n"
            "  vel: [0.01235 ± 0.5774, -0.003 ± 0.58]\n"
            "  is_alive: 0.998 ± 0.04\n"
            "Agent 2: FAILED (did not compile: reward.cpp:1:1: error: x). Do not choose this "
            "agent.\n");
}

// --protocol paper: what the official code's evaluator sees (one rollout per agent, agents from
// 0): the Gym family the variables' mean ± std only, the locomotion family the means and the
// episode length. Read back by the builtin designer.
TEST(Statistics, PaperFormatIsExactAndReadsBack) {
  CandidateStatistics a;
  a.agent = 1;
  a.episodes = 22;
  a.episode_length = {312.4, 80};
  a.terminations = {{"timeout", 1.0}};  // never printed under paper
  a.has_success = true;
  a.success_rate = 0.5;
  a.metrics = {{"tracking_error", {0.41234, 0.1}}};
  a.variables = {{"vel", {{0.0123456, 0.5774}, {-0.003, 0.58}}}, {"is_alive", {{0.998, 0.04}}}};
  StatisticsReport r = make_report(tiny_spec(), 4, {a, failed_candidate(2, "did not compile")});
  r.first_agent_number = 0;
  r.paper_rollout_steps = 7000;
  const std::string gym =
      "Rollout statistics (one rollout of 7000 steps per agent):\n"
      "Agent 0:\n"
      "  vel: [0.01235 ± 0.5774, -0.003 ± 0.58]\n"
      "  is_alive: 0.998 ± 0.04\n"
      "Agent 1: FAILED (did not compile). Do not choose this agent.\n";
  EXPECT_EQ(format_statistics(r), gym);
  r.paper_rollout_steps = 1000;
  r.paper_std = false;
  r.paper_episode_length = true;
  const std::string locomotion =
      "Rollout statistics (one rollout of 1000 steps per agent):\n"
      "Agent 0:\n"
      "  episode length: 312.4 steps\n"
      "  vel: [0.01235, -0.003]\n"
      "  is_alive: 0.998\n"
      "Agent 1: FAILED (did not compile). Do not choose this agent.\n";
  EXPECT_EQ(format_statistics(r), locomotion);
  for (const std::string& text : {gym, locomotion}) {
    SCOPED_TRACE(text);
    ParseResult<StatisticsReport> back = parse_statistics("intro\n" + text + "\nWhich agent?");
    ASSERT_TRUE(back.ok()) << back.error;
    const bool loco = text == locomotion;
    EXPECT_EQ(back.value->paper_rollout_steps, loco ? 1000 : 7000);
    EXPECT_EQ(back.value->paper_std, !loco);
    EXPECT_EQ(back.value->paper_episode_length, loco);
    ASSERT_EQ(back.value->agents.size(), 2u);
    EXPECT_EQ(back.value->agents[0].agent, 0);  // as the text numbers it
    EXPECT_EQ(back.value->agents[0].episode_length.mean, loco ? 312.4 : 0.0);
    EXPECT_EQ(back.value->agents[0].variables[0].components[1].mean, -0.003);
    EXPECT_EQ(back.value->agents[0].variables[0].components[1].std, loco ? 0.0 : 0.58);
    EXPECT_TRUE(back.value->agents[1].failed);
    // Written again as it was read (the parsed agents carry the text's own numbers).
    EXPECT_EQ(format_statistics(*back.value), text);
  }
}

TEST(Statistics, ParseReadsBackWhatFormatWrote) {
  CandidateStatistics a;
  a.agent = 1;
  a.episodes = 3;
  a.episode_length = {50, 5};
  a.terminations = {{"timeout", 1.0}, {"fell", 0.0}};
  a.metrics = {{"tracking_error", {0.25, 0.125}}};
  a.variables = {{"vel", {{1.5, 0.25}, {-2, 1e-5}}}, {"is_alive", {{1, 0}}}};
  StatisticsReport r = make_report(tiny_spec(), 3, {a, failed_candidate(2, "no code block")});
  std::string text = "Some prompt text before.\n\n" + format_statistics(r) + "\nWhich agent?\n";
  auto parsed = parse_statistics(text);
  ASSERT_TRUE(parsed.ok()) << parsed.error;
  const StatisticsReport& p = *parsed.value;
  EXPECT_EQ(p.episodes_per_agent, 3);
  EXPECT_EQ(p.max_episode_steps, 100);
  EXPECT_NEAR(p.control_dt, 0.05, 1e-9);
  ASSERT_EQ(p.agents.size(), 2u);
  const CandidateStatistics& b = p.agents[0];
  EXPECT_EQ(b.agent, 1);
  EXPECT_DOUBLE_EQ(b.episode_length.mean, 50);
  EXPECT_DOUBLE_EQ(b.episode_length.std, 5);
  ASSERT_EQ(b.terminations.size(), 2u);
  EXPECT_EQ(b.terminations[1].first, "fell");
  EXPECT_DOUBLE_EQ(b.terminations[0].second, 1.0);
  EXPECT_FALSE(b.has_success);
  ASSERT_EQ(b.metrics.size(), 1u);
  EXPECT_EQ(b.metrics[0].first, "tracking_error");
  EXPECT_DOUBLE_EQ(b.metrics[0].second.mean, 0.25);
  ASSERT_EQ(b.variables.size(), 2u);
  EXPECT_EQ(b.variables[0].name, "vel");
  EXPECT_DOUBLE_EQ(b.variables[0].components[1].mean, -2);
  EXPECT_DOUBLE_EQ(b.variables[0].components[1].std, 1e-5);
  EXPECT_TRUE(p.agents[1].failed);
  EXPECT_EQ(p.agents[1].failure, "no code block");
  EXPECT_EQ(parse_statistics("no stats here").error, "no 'Rollout statistics' section found");
}

TEST(Statistics, AccumulatorComputesMeanStdAndFractions) {
  EnvSpec spec = tiny_spec();
  StatisticsAccumulator acc(spec, false);
  // vel[0] = 1, 2, 3, 4; vel[1] = -1 always; is_alive = 1, 1, 1, 0
  for (int i = 0; i < 4; ++i) {
    float row[3] = {static_cast<float>(i + 1), -1.0f, i < 3 ? 1.0f : 0.0f};
    acc.add_state(row);
  }
  float m1 = 0.5f, m2 = 1.5f;
  acc.add_episode(100, kCauseTimeout, false, &m1);
  acc.add_episode(20, kFirstEnvCause, false, &m2);
  CandidateStatistics c = acc.finish(2);
  EXPECT_EQ(c.agent, 2);
  EXPECT_EQ(c.episodes, 2);
  EXPECT_DOUBLE_EQ(c.episode_length.mean, 60);
  EXPECT_DOUBLE_EQ(c.episode_length.std, 40);  // population std
  ASSERT_EQ(c.terminations.size(), 2u);
  EXPECT_EQ(c.terminations[0].first, "timeout");
  EXPECT_DOUBLE_EQ(c.terminations[0].second, 0.5);
  EXPECT_EQ(c.terminations[1].first, "fell");
  EXPECT_DOUBLE_EQ(c.metrics[0].second.mean, 1.0);
  EXPECT_DOUBLE_EQ(c.metrics[0].second.std, 0.5);
  ASSERT_EQ(c.variables.size(), 2u);
  EXPECT_DOUBLE_EQ(c.variables[0].components[0].mean, 2.5);
  EXPECT_DOUBLE_EQ(c.variables[0].components[0].std, std::sqrt(1.25));
  EXPECT_DOUBLE_EQ(c.variables[0].components[1].std, 0);
  EXPECT_DOUBLE_EQ(c.variables[1].components[0].mean, 0.75);
  EXPECT_FALSE(c.has_success);
}

TEST(Statistics, AntReportNamesEverySchemaVariable) {
  const EnvSpec& spec = find_env_spec("ant");
  StatisticsAccumulator acc(spec, false);
  std::vector<float> row(spec.schema.num_columns(), 0.5f);
  acc.add_state(row.data());
  std::vector<float> metrics(spec.metric_names.size(), 0.1f);
  acc.add_episode(1000, kCauseTimeout, false, metrics.data());
  std::string text = format_statistics(make_report(spec, 1, {acc.finish(1)}));
  for (const Variable& v : spec.schema.variables())
    EXPECT_NE(text.find("  " + v.name + ": "), std::string::npos) << v.name;
  EXPECT_NE(text.find("  metric tracking_error: 0.1 ± 0\n"), std::string::npos) << text;
  EXPECT_NE(text.find("  termination: timeout 100.0%, unhealthy 0.0%\n"), std::string::npos);
}

}  // namespace
}  // namespace curricullm
