// Parsers of LLM replies: curriculum blocks, task code (code + goal block), decisions; the many
// formats LLMs use and the exact error texts that go back in a re-ask.
#include <gtest/gtest.h>

#include <cmath>

#include "curriculum/parsers.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

const EnvSpec& ant() {
  return find_env_spec("ant");
}

// ---------------------------------------------------------------------------------------------
// Curriculum
// ---------------------------------------------------------------------------------------------

void expect_tasks(const std::string& reply, const std::vector<std::string>& names) {
  auto r = parse_curriculum(reply);
  ASSERT_TRUE(r.ok()) << r.error << "\n---\n" << reply;
  ASSERT_EQ(r.value->size(), names.size()) << reply;
  for (size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ((*r.value)[i].name, names[i]);
    EXPECT_FALSE((*r.value)[i].description.empty());
    EXPECT_FALSE((*r.value)[i].reason.empty());
    EXPECT_EQ((*r.value)[i].is_target, i + 1 == names.size());
  }
}

TEST(ParseCurriculum, PaperFormat) {
  std::string reply =
      "Task 1\n"
      "Name: Basic Locomotion\n"
      "Description: Walk with commands |lin_vel_x|, |lin_vel_y| <= 0.5 and heading within pi/4.\n"
      "Reason: Learn to stand and walk slowly first.\n"
      "\n"
      "Task 2\n"
      "Name: Intermediate Locomotion\n"
      "Description: Commands up to 1 m/s, heading within pi/2.\n"
      "Reason: Extend the range.\n"
      "\n"
      "Task 3\n"
      "Name: Advanced Locomotion\n"
      "Description: Full command range.\n"
      "Reason: Prepare for the original task.\n"
      "\n"
      "Task 4\n"
      "Name: Original task\n"
      "Description: Follow random commands in the target ranges.\n"
      "Reason: The goal.\n";
  expect_tasks(reply, {"Basic Locomotion", "Intermediate Locomotion", "Advanced Locomotion",
                       "Original task"});
  auto r = parse_curriculum(reply);
  EXPECT_EQ((*r.value)[0].description,
            "Walk with commands |lin_vel_x|, |lin_vel_y| <= 0.5 and heading within pi/4.");
  EXPECT_EQ((*r.value)[1].reason, "Extend the range.");
}

TEST(ParseCurriculum, MarkdownHeadersBoldAndBullets) {
  expect_tasks(
      "Here is the curriculum:\n\n"
      "## Task 1: Stand still\n"
      "- **Description:** Keep is_alive at 1.\n"
      "- **Reason:** Stability first.\n\n"
      "### **Task 2** - Walk slowly\n"
      "* *Description:* Track commands in [-0.3, 0.3].\n"
      "* *Reason:* Build on standing.\n\n"
      "**Task 3:**\n"
      "**Name:** Original task\n"
      "**Description:** The full task.\n"
      "**Reason:** It is the target.\n\n"
      "Let me know if you need changes.\n",
      {"Stand still", "Walk slowly", "Original task"});
}

TEST(ParseCurriculum, NumberingVariantsAndMultilineFields) {
  auto r = parse_curriculum(
      "1. Task #1\n"
      "   name - Balance\n"
      "   description - Stay upright\n"
      "   with small torques.\n"
      "   reason - First things first.\n"
      "Subtask 2)\n"
      "Task Name: Original task\n"
      "Task Description: The target.\n"
      "REASON: Last.\n");
  ASSERT_TRUE(r.ok()) << r.error;
  ASSERT_EQ(r.value->size(), 2u);
  EXPECT_EQ((*r.value)[0].name, "Balance");
  EXPECT_EQ((*r.value)[0].description, "Stay upright with small torques.");
  EXPECT_EQ((*r.value)[1].name, "Original task");
  EXPECT_EQ((*r.value)[1].reason, "Last.");
}

TEST(ParseCurriculum, WithoutTaskHeadersEachNameStartsATask) {
  expect_tasks("Name: A\nDescription: a\nReason: ra\n\nName: B\nDescription: b\nReason: rb\n",
               {"A", "B"});
}

TEST(ParseCurriculum, WindowsLineEndingsAndTrailingProseAfterABlankLine) {
  auto r = parse_curriculum(
      "Task 1\r\nName: A\r\nDescription: a\r\nReason: ra\r\n\r\nThis curriculum is short.\r\n");
  ASSERT_TRUE(r.ok()) << r.error;
  ASSERT_EQ(r.value->size(), 1u);
  EXPECT_EQ((*r.value)[0].reason, "ra");  // the prose after the blank line is not appended
}

TEST(ParseCurriculum, Errors) {
  EXPECT_EQ(parse_curriculum("I cannot help with that.").error,
            "no tasks found: expected blocks of 'Task n' / 'Name:' / 'Description:' / 'Reason:'");
  std::string six;
  for (int i = 1; i <= 6; ++i)
    six += "Task " + std::to_string(i) + "\nName: T" + std::to_string(i) +
           "\nDescription: d\nReason: r\n\n";
  EXPECT_EQ(parse_curriculum(six).error,
            "the curriculum has 6 tasks; at most 5 are allowed (the last one is the original "
            "task)");
  EXPECT_TRUE(parse_curriculum(six, {6}).ok());
  EXPECT_EQ(
      parse_curriculum("Task 1\nName: A\nDescription: a\n\nTask 2\nDescription: b\nReason: r\n")
          .error,
      "Task 1 (A) has no Reason:; Task 2 has no Name:");
}

// ---------------------------------------------------------------------------------------------
// Task code
// ---------------------------------------------------------------------------------------------

const char* kReward =
    "float reward_curriculum(const State& s) {\n"
    "  return -fabsf(s.command[0] - s.base_lin_vel[0]);\n"
    "}\n";

std::string reply_with(const std::string& fence, const std::string& goal_body) {
  return "Here is the reward.\n\n" + fence + "\n" + kReward +
         "```\n\nAnd the ranges:\n\n```goal\n" + goal_body + "```\n";
}

TEST(ParseTaskCode, CodeFenceVariants) {
  for (const char* fence : {"```cpp", "```c++", "```", "```C++", "~~~cpp"}) {
    std::string reply = reply_with(fence, "lin_vel_x: [-0.5, 0.5]\n");
    if (std::string(fence)[0] == '~') {
      reply = "~~~cpp\n" + std::string(kReward) + "~~~\n```goal\nlin_vel_x: [-0.5, 0.5]\n```\n";
    }
    auto r = parse_task_code(reply, ant());
    ASSERT_TRUE(r.ok()) << fence << ": " << r.error;
    EXPECT_EQ(r.value->reward_source, kReward) << fence;
  }
}

TEST(ParseTaskCode, GoalRangesAndOmittedNamesKeepTheTarget) {
  auto r = parse_task_code(reply_with("```cpp", "lin_vel_x: [-0.5, 0.5]\nang_vel_z: [-1.0, 1.0]\n"),
                           ant());
  ASSERT_TRUE(r.ok()) << r.error;
  const TaskCode& c = *r.value;
  ASSERT_EQ(c.goals.lo.size(), 3u);
  EXPECT_FLOAT_EQ(c.goals.lo[0], -0.5f);
  EXPECT_FLOAT_EQ(c.goals.hi[0], 0.5f);
  EXPECT_FLOAT_EQ(c.goals.lo[1], -1.0f);  // lin_vel_y omitted: target range
  EXPECT_FLOAT_EQ(c.goals.hi[1], 1.0f);
  EXPECT_EQ(c.goal_given, (std::vector<bool>{true, false, true}));
}

TEST(ParseTaskCode, GoalLineVariants) {
  auto r = parse_task_code(reply_with("```cpp",
                                      "# slow walking\n"
                                      "- lin_vel_x: [ -0.25 , 0.25 ]   # forward\n"
                                      "\"lin_vel_y\" = (-0.1, 0.1),\n"
                                      "ang_vel_z: [0, 0]  // no turning\n"),
                           ant());
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_FLOAT_EQ(r.value->goals.lo[0], -0.25f);
  EXPECT_FLOAT_EQ(r.value->goals.hi[1], 0.1f);
  EXPECT_FLOAT_EQ(r.value->goals.lo[2], 0.0f);
  EXPECT_FLOAT_EQ(r.value->goals.hi[2], 0.0f);
}

TEST(ParseTaskCode, PiExpressionsAgainstTheHumanoidHeading) {
  const EnvSpec& h = find_env_spec("humanoid-velocity");
  auto r =
      parse_task_code(reply_with("```cpp", "heading: [-pi/4, π/4]\nlin_vel_x: [-0.5*pi, 1]\n"), h);
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_NEAR(r.value->goals.lo[2], -M_PI / 4, 1e-6);
  EXPECT_NEAR(r.value->goals.hi[2], M_PI / 4, 1e-6);
  EXPECT_NEAR(r.value->goals.lo[0], -M_PI / 2, 1e-6);
  // Rounded bounds are accepted and clamped to the outer bound.
  auto rounded = parse_task_code(reply_with("```cpp", "heading: [-3.1416, 3.1416]\n"), h);
  ASSERT_TRUE(rounded.ok()) << rounded.error;
  EXPECT_FLOAT_EQ(rounded.value->goals.hi[2], static_cast<float>(M_PI));
}

TEST(ParseTaskCode, TheLastRewardBlockWins) {
  std::string reply =
      "Template:\n```cpp\nfloat reward_curriculum(const State& s) { return 0; }\n```\n"
      "Final:\n```cpp\n" +
      std::string(kReward) + "```\n```goal\n```\n";
  auto r = parse_task_code(reply, ant());
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.value->reward_source, kReward);
  EXPECT_EQ(r.value->goal_given, (std::vector<bool>{false, false, false}));  // empty goal block
}

TEST(ParseTaskCode, ExactErrorTexts) {
  EXPECT_EQ(parse_task_code("```cpp\n" + std::string(kReward) + "```\n", ant()).error,
            "no ```goal block found (expected one line 'name: [lo, hi]' per goal: lin_vel_x, "
            "lin_vel_y, ang_vel_z)");
  EXPECT_EQ(parse_task_code(reply_with("```cpp", "lin_vel_x: [-2, 2]\n"), ant()).error,
            "goal 'lin_vel_x': range [-2, 2] exceeds the outer bounds [-1, 1]");
  EXPECT_EQ(parse_task_code(reply_with("```cpp", "speed: [0, 1]\n"), ant()).error,
            "unknown goal name 'speed' (allowed: lin_vel_x, lin_vel_y, ang_vel_z)");
  EXPECT_EQ(parse_task_code(reply_with("```cpp", "lin_vel_x: [0.5, -0.5]\n"), ant()).error,
            "goal 'lin_vel_x': lo 0.5 is greater than hi -0.5");
  EXPECT_EQ(
      parse_task_code(reply_with("```cpp", "lin_vel_x: [0, 1]\nlin_vel_x: [0, 1]\n"), ant()).error,
      "goal 'lin_vel_x' is given twice");
  EXPECT_EQ(parse_task_code(reply_with("```cpp", "lin_vel_x [-1 1]\n"), ant()).error,
            "goal line 'lin_vel_x [-1 1]' is not 'name: [lo, hi]'");
  EXPECT_EQ(parse_task_code(reply_with("```cpp", "lin_vel_x: [fast, 1]\n"), ant()).error,
            "goal 'lin_vel_x': 'fast' is not a number");
  EXPECT_EQ(parse_task_code("The reward is r = -|v - c|.", ant()).error,
            "no ```cpp code block containing reward_curriculum found; no ```goal block found "
            "(expected one line 'name: [lo, hi]' per goal: lin_vel_x, lin_vel_y, ang_vel_z)");
  EXPECT_EQ(
      parse_task_code("```cpp\nfloat r(const State& s) { return 0; }\n```\n```goal\n```\n", ant())
          .error,
      "the code block does not define reward_curriculum (expected `float "
      "reward_curriculum(const State& s)` in a ```cpp block)");
  EXPECT_EQ(parse_task_code("```goal\n```\n```cpp\n" + std::string(kReward), ant()).error,
            "the ```cpp code block is not closed with ``` (the reply may have been cut off)");
  // Several goal problems are reported together.
  EXPECT_EQ(
      parse_task_code(reply_with("```cpp", "speed: [0, 1]\nlin_vel_y: [-3, 0]\n"), ant()).error,
      "unknown goal name 'speed' (allowed: lin_vel_x, lin_vel_y, ang_vel_z); goal "
      "'lin_vel_y': range [-3, 0] exceeds the outer bounds [-1, 1]");
}

TEST(ParseTaskCode, EnvWithoutGoalSpaceNeedsNoGoalBlock) {
  EnvSpec spec;
  spec.name = "no-goal";
  spec.schema = Schema({{"x", 1, "", {1.0f}, "x"}});
  auto r = parse_task_code("```cpp\n" + std::string(kReward) + "```\n", spec);
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_TRUE(r.value->goals.lo.empty());
  EXPECT_EQ(parse_task_code(reply_with("```cpp", "x: [0, 1]\n"), spec).error,
            "unknown goal name 'x' (allowed: none: this env has no goal space)");
}

TEST(FormatGoalBlock, RoundTripsThroughTheParser) {
  GoalRanges g{{-0.33f, -0.1f, 0.0f}, {0.33f, 0.25f, 1.0f}};
  std::string body = format_goal_block(ant(), g);
  EXPECT_EQ(body, "lin_vel_x: [-0.33, 0.33]\nlin_vel_y: [-0.1, 0.25]\nang_vel_z: [0, 1]\n");
  auto back = parse_goal_lines(body, ant());
  ASSERT_TRUE(back.ok()) << back.error;
  EXPECT_EQ(back.value->goals.lo, g.lo);
  EXPECT_EQ(back.value->goals.hi, g.hi);
  EXPECT_EQ(format_number(-0.0f), "0");
  EXPECT_EQ(format_number(1.0f / 3.0f), "0.33333334");
}

// ---------------------------------------------------------------------------------------------
// Decision
// ---------------------------------------------------------------------------------------------

TEST(ParseDecision, Formats) {
  std::vector<bool> three(3, true);
  for (const char* reply : {"Decision: Agent 2\nReason: It tracks best.",
                            "**Decision:** Agent 2\n**Reason:** It tracks best.",
                            "## Decision: Agent #2\n\nReason:\nIt tracks best.",
                            "decision - agent 2\nreason - It tracks best.",
                            "After comparing...\n\nDecision: Agent 2. \nReason: It tracks best."}) {
    auto r = parse_decision(reply, three);
    ASSERT_TRUE(r.ok()) << r.error << "\n" << reply;
    EXPECT_EQ(r.value->agent, 2) << reply;
    EXPECT_EQ(r.value->reason, "It tracks best.") << reply;
  }
  auto inline_reason = parse_decision("Decision: Agent 3. Reason: steadiest gait", three);
  ASSERT_TRUE(inline_reason.ok());
  EXPECT_EQ(inline_reason.value->agent, 3);
  EXPECT_EQ(inline_reason.value->reason, "steadiest gait");
  auto loose = parse_decision("Decision: I choose **Agent 1** because it never falls.", three);
  ASSERT_TRUE(loose.ok()) << loose.error;
  EXPECT_EQ(loose.value->agent, 1);
  auto no_reason = parse_decision("Decision: Agent 3", three);
  ASSERT_TRUE(no_reason.ok());
  EXPECT_EQ(no_reason.value->reason, "(no reason given)");
  auto same_twice = parse_decision("Decision: Agent 1\nReason: x\nSo: Decision: Agent 1", three);
  ASSERT_TRUE(same_twice.ok());
}

TEST(ParseDecision, ExactErrorTexts) {
  std::vector<bool> three(3, true);
  EXPECT_EQ(parse_decision("Decision: Agent 4\nReason: x", three).error,
            "Decision: Agent 4 is out of range (1..3)");
  EXPECT_EQ(parse_decision("Decision: Agent 0\nReason: x", three).error,
            "Decision: Agent 0 is out of range (1..3)");
  EXPECT_EQ(parse_decision("I like agent 2.", three).error,
            "no 'Decision: Agent k' line found (k in 1..3)");
  EXPECT_EQ(parse_decision("Decision: Agent 1\nDecision: Agent 3", three).error,
            "the reply names more than one decision (Agent 1, Agent 3); give exactly one "
            "'Decision: Agent k'");
  EXPECT_EQ(parse_decision("Decision: Agent 2\nReason: x", {true, false, true}).error,
            "Decision: Agent 2 is a failed candidate and cannot be chosen (choose one of 1, 3)");
  EXPECT_EQ(parse_decision("Decision: Agent 1", {false, false}).error,
            "no agent can be chosen: every candidate failed");
}

// --protocol paper numbers agents from 0, as the official code; Decision::agent stays 1-based.
TEST(ParseDecision, AgentsNumberedFromZero) {
  std::vector<bool> three(3, true);
  auto zero = parse_decision("Decision: Agent 0\nReason: x", three, 0);
  ASSERT_TRUE(zero.ok()) << zero.error;
  EXPECT_EQ(zero.value->agent, 1);
  EXPECT_EQ(parse_decision("Decision: Agent 2", three, 0).value->agent, 3);
  EXPECT_EQ(parse_decision("Decision: Agent 3\nReason: x", three, 0).error,
            "Decision: Agent 3 is out of range (0..2)");
  EXPECT_EQ(parse_decision("nothing", three, 0).error,
            "no 'Decision: Agent k' line found (k in 0..2)");
  EXPECT_EQ(parse_decision("Decision: Agent 1", {true, false, true}, 0).error,
            "Decision: Agent 1 is a failed candidate and cannot be chosen (choose one of 0, 2)");
}

}  // namespace
}  // namespace curricullm
