// The three prompts: every schema variable exactly as named, the goal space with its bounds, the
// State struct and the reward API, the history; the templates are fully filled.
#include <gtest/gtest.h>

#include <map>

#include "curriculum/prompts.h"
#include "curriculum/text_util.h"
#include "kernels/codegen.h"
#include "robots/registry.h"

namespace curricullm {
namespace {

StatisticsReport two_agents(const EnvSpec& spec) {
  std::vector<CandidateStatistics> agents;
  for (int k = 1; k <= 2; ++k) {
    CandidateStatistics c;
    c.agent = k;
    c.episodes = 4;
    c.episode_length = {500.0 * k, 10};
    c.terminations = {{"timeout", 0.5}};
    for (const Variable& v : spec.schema.variables())
      c.variables.push_back({v.name, std::vector<MeanStd>(v.width, MeanStd{0.25, 0.5})});
    agents.push_back(c);
  }
  agents.push_back(failed_candidate(3, "did not compile"));
  return make_report(spec, 4, agents);
}

std::vector<ChosenTask> history() {
  return {{{"Stand", "Keep upright.", "Stability first.", false},
           "float reward_curriculum(const State& s) {\n  return 1.0f;\n}\n",
           "lin_vel_x: [0, 0]\n"},
          {{"Walk", "Walk slowly.", "Then move.", false},
           "float reward_curriculum(const State& s) {\n  return 2.0f;\n}",
           "lin_vel_x: [-0.5, 0.5]"}};
}

void expect_contains(const std::string& text, const std::string& what, const std::string& where) {
  EXPECT_NE(text.find(what), std::string::npos) << "'" << what << "' missing in " << where;
}

TEST(Prompts, EveryPromptNamesEverySchemaVariableOfEveryEnv) {
  for (const std::string& name : env_names()) {
    const EnvSpec& spec = find_env_spec(name);
    Subtask current{"Walk fast", "Track the full range.", "Last.", true};
    std::vector<std::pair<std::string, Prompt>> prompts = {
        {"curriculum", curriculum_prompt(spec)},
        {"taskcode", taskcode_prompt(spec, current, 3, history())},
        {"evaluation", evaluation_prompt(spec, current, 3, history(), two_agents(spec))}};
    for (const auto& [step, p] : prompts) {
      std::string all = p.system + p.user;
      std::string where = name + " " + step;
      EXPECT_EQ(all.find("{{"), std::string::npos) << where;
      for (const Variable& v : spec.schema.variables()) {
        expect_contains(p.user, v.name, where);
        if (step != "taskcode") expect_contains(p.user, v.description, where);
      }
      for (const GoalDimension& g : spec.goal_space) expect_contains(all, g.name, where);
      expect_contains(p.user, spec.robot_description, where);
      expect_contains(p.user, spec.target_task, where);
    }
  }
}

TEST(Prompts, CurriculumPromptHasTheStructureOfTheMethod) {
  const EnvSpec& spec = find_env_spec("ant");
  Prompt p = curriculum_prompt(spec, 4);
  expect_contains(p.system, "never more than 4", "system");
  expect_contains(p.system, "Task 1\nName: <short name>\nDescription:", "format");
  expect_contains(p.system, "Name: Original task", "format");
  expect_contains(p.system, "stability first", "tips");
  expect_contains(p.user, spec.initial_state, "user");
  expect_contains(p.user, goal_space_text(spec), "user");
  expect_contains(
      p.user,
      "- lin_vel_x: commanded forward velocity (torso frame); target range [-1, 1] m/s; "
      "allowed bounds [-1, 1] m/s",
      "goal space");
  expect_contains(p.user,
                  "- joint_vel (8 values) [rad/s]: joint angular velocities, same order as "
                  "joint_pos; normalised: raw value x 0.1",
                  "variables");
  expect_contains(p.user, "- is_alive (scalar): ", "variables");
}

// --protocol paper's normalisation (EnvSpec::paper_scales) is what the variable list shows; the
// full protocol keeps each env's own.
TEST(Prompts, PaperProtocolShowsTheOfficialScales) {
  auto line_of = [](const std::string& env, Protocol protocol, const std::string& variable) {
    const std::string text = variables_text(protocol_env_spec(find_env_spec(env), protocol).schema);
    const size_t at = text.find("- " + variable + " ");
    if (at == std::string::npos) return std::string("missing");
    const size_t from = text.find("normalised: ", at), end = text.find('\n', at);
    return from < end ? text.substr(from, end - from) : std::string("unscaled");
  };
  EXPECT_EQ(line_of("humanoid-velocity", Protocol::kPaper, "base_lin_vel"),
            "normalised: raw value x 1.5, 1.5, 1");
  EXPECT_EQ(line_of("humanoid-velocity", Protocol::kPaper, "base_ang_vel"),
            "normalised: raw value x 1, 1, 0.3");
  EXPECT_EQ(line_of("humanoid-velocity", Protocol::kFull, "base_lin_vel"),
            "normalised: raw value x 1.5");
  EXPECT_EQ(line_of("humanoid-velocity", Protocol::kPaper, "command"),
            "normalised: raw value x 1.5, 1.5, 0.3");
  EXPECT_EQ(line_of("antmaze-umaze", Protocol::kPaper, "torso_velocity"),
            "normalised: raw value x 2");
  EXPECT_EQ(line_of("antmaze-umaze", Protocol::kPaper, "torso_angular_velocity"),
            "normalised: raw value x 0.5");
  EXPECT_EQ(line_of("antmaze-umaze", Protocol::kFull, "torso_velocity"), "unscaled");
  for (const char* env : {"fetch-push", "fetch-slide"}) {
    EXPECT_EQ(line_of(env, Protocol::kPaper, "end_effector_linear_velocity"),
              "normalised: raw value x 0.04")
        << env;
    EXPECT_EQ(line_of(env, Protocol::kPaper, "end_effector_position"), "unscaled") << env;
    EXPECT_EQ(line_of(env, Protocol::kFull, "end_effector_linear_velocity"), "unscaled") << env;
  }
  EXPECT_EQ(line_of("fetch-push", Protocol::kPaper, "block_relative_linear_velocity"),
            "normalised: raw value x 0.04");
  EXPECT_EQ(line_of("fetch-slide", Protocol::kPaper, "block_linear_velocity"),
            "normalised: raw value x 0.04");
}

TEST(Prompts, TaskCodePromptHasStateApiHistoryAndCurrentTask) {
  const EnvSpec& spec = find_env_spec("ant");
  Subtask current{"Walk fast", "Track the full range.", "Last.", true};
  Prompt p = taskcode_prompt(spec, current, 3, history());
  expect_contains(p.user, "```cpp\n" + state_struct_source(spec.schema) + "```", "state");
  for (const std::string& f : reward_api_functions()) expect_contains(p.user, f + "(", "api");
  EXPECT_EQ(reward_api_functions().size(), 22u);
  expect_contains(p.user, "float clampf(float x, float lo, float hi)", "api");
  expect_contains(p.user, "float distance(const float (&a)[N], const float (&b)[N])", "api");
  EXPECT_EQ(p.user.find("tanh_impl"), std::string::npos);  // implementation detail hidden
  expect_contains(p.user, "e.g. sum_sq(s.joint_pos) or norm(s.command)", "api example");
  // The chain of task code: every previous task with its chosen code and goal block.
  expect_contains(p.user,
                  "Previous task 1 (already learned):\nName: Stand\nDescription: Keep upright.\n"
                  "Reason: Stability first.\nChosen reward code:\n```cpp\nfloat "
                  "reward_curriculum(const State& s) {\n  return 1.0f;\n}\n```\nChosen "
                  "command/goal ranges:\n```goal\nlin_vel_x: [0, 0]\n```",
                  "history 1");
  expect_contains(p.user, "  return 2.0f;\n}\n```", "history 2 (newline added)");
  expect_contains(p.user, "lin_vel_x: [-0.5, 0.5]\n```", "history 2 goal");
  expect_contains(p.user,
                  "Current task (task 3 of the curriculum):\nName: Walk fast\nDescription: Track "
                  "the full range.\nReason: Last.",
                  "current");
  expect_contains(p.system,
                  "```goal\nlin_vel_x: [-1, 1]\nlin_vel_y: [-1, 1]\nang_vel_z: [-1, 1]\n```",
                  "goal example");
  expect_contains(p.system, "for (int i = 0; i < 8; ++i)", "sandbox rules");
  // Empty history: no "Previous task" section.
  Prompt first = taskcode_prompt(spec, current, 1, {});
  EXPECT_EQ(first.user.find("Previous task"), std::string::npos);
}

TEST(Prompts, EvaluationPromptListsPreviousTasksAndTheStatistics) {
  const EnvSpec& spec = find_env_spec("ant");
  Subtask current{"Walk fast", "Track the full range.", "Last.", true};
  StatisticsReport stats = two_agents(spec);
  Prompt p = evaluation_prompt(spec, current, 3, history(), stats);
  expect_contains(p.user, format_statistics(stats), "statistics");
  expect_contains(p.user, "Previous task 1:\nName: Stand\nDescription: Keep upright.", "previous");
  expect_contains(p.user, "Previous task 2:\nName: Walk", "previous");
  EXPECT_EQ(p.user.find("return 1.0f"), std::string::npos);  // no code in the evaluation prompt
  expect_contains(p.system, "3 agents were trained", "agents");
  expect_contains(p.system, "below\n    100 steps (5 s)", "healthy rule");
  expect_contains(p.system, "Decision: Agent <number>\nReason:", "format");
  expect_contains(p.user, "(k from 1 to\n3)", "range");
  expect_contains(p.user, "Agent 3: FAILED (did not compile). Do not choose this agent.", "failed");
}

TEST(Prompts, RequestsAndRepairMessages) {
  Prompt p{"sys", "usr"};
  ChatRequest r = make_request(p, "gpt-4-turbo", 0.7, 3, {"taskcode", 2, 0, 0});
  ASSERT_EQ(r.messages.size(), 2u);
  EXPECT_EQ(r.messages[0].role, "system");
  EXPECT_EQ(r.messages[1].content, "usr");
  EXPECT_EQ(r.n, 3);
  EXPECT_EQ(r.tag.subtask, 2);
  EXPECT_EQ(parse_repair_message("no ```goal block found"),
            "Your reply could not be used: no ```goal block found\nReply again with the complete "
            "answer in the required format.\n");
  EXPECT_EQ(code_repair_message("reward.cpp:3:5: error: use of undeclared identifier 'x'\n"),
            "The reward code of your reply was rejected:\nreward.cpp:3:5: error: use of "
            "undeclared identifier 'x'\nFix the code and reply again with the complete ```cpp "
            "block and the ```goal block.\n");
}

TEST(Prompts, TemplatesAreAllPresentAndFillTemplateIsStrict) {
  std::vector<std::string> names = prompt_template_names();
  for (const char* n : {"curriculum_system", "curriculum_user", "taskcode_system", "taskcode_user",
                        "taskcode_history", "evaluation_system", "evaluation_user",
                        "evaluation_previous", "parse_repair", "code_repair"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  EXPECT_THROW(prompt_template("nope"), std::out_of_range);
  EXPECT_EQ(fill_template("t", "a {{x}} b {{x}}", {{"x", "1"}}), "a 1 b 1");
  try {
    fill_template("t", "a {{x}} {{y}}", {{"x", "1"}});
    FAIL();
  } catch (const std::logic_error& e) {
    EXPECT_STREQ(e.what(), "prompt template t: no value for {{y}}");
  }
  try {
    fill_template("t", "a {{x}}", {{"x", "1"}, {"z", "2"}});
    FAIL();
  } catch (const std::logic_error& e) {
    EXPECT_STREQ(e.what(), "prompt template t: {{z}} is never used");
  }
}

// --protocol paper: the official code's rules per env family, and none of the other family's.
TEST(PaperProtocol, EachFamilyHasItsOwnRulesAndNoneOfTheOthers) {
  std::map<std::string, std::string> family;
  for (const std::string& name : env_names()) family[name] = paper_family(find_env_spec(name));
  EXPECT_EQ(family, (std::map<std::string, std::string>{{"ant", "locomotion"},
                                                        {"humanoid-velocity", "locomotion"},
                                                        {"fetch-push", "gym"},
                                                        {"fetch-slide", "gym"},
                                                        {"antmaze-umaze", "gym"},
                                                        {"point-reach", "gym"},
                                                        {"pendulum", ""}}));
  Subtask current{"Walk fast", "Track the full range.", "Last.", true};
  const std::vector<std::string> gym_rules = {
      "Describe every task as maximising, minimising or setting one of the listed state",
      "The last task is the original task, and its reward is a signal: success or nothing.",
      "The task just before the original task is the original task with a dense reward",
      "The original (last) task's reward is a signalling function"};
  const std::vector<std::string> locomotion_rules = {
      "Learn stability first (standing, staying balanced and healthy), then command tracking",
      "Stability (staying healthy, upright and smooth) first; velocity-command tracking later.",
      "if an agent's episode length is shorter than 100\n    steps, do not select it."};
  for (const char* env : {"fetch-push", "antmaze-umaze", "ant", "humanoid-velocity"}) {
    SCOPED_TRACE(env);
    const EnvSpec& spec = find_env_spec(env);
    StatisticsReport stats = two_agents(spec);
    stats.first_agent_number = 0;
    const std::string all =
        curriculum_prompt(spec, 5, Protocol::kPaper).system +
        taskcode_prompt(spec, current, 3, history(), Protocol::kPaper).system +
        evaluation_prompt(spec, current, 3, history(), stats, Protocol::kPaper).system;
    const bool gym = family[env] == "gym";
    for (const std::string& rule : gym_rules)
      EXPECT_EQ(all.find(rule) != std::string::npos, gym) << rule;
    for (const std::string& rule : locomotion_rules)
      EXPECT_EQ(all.find(rule) != std::string::npos, !gym) << rule;
    expect_contains(all, "3 agents, numbered from 0, were trained", "numbering");
    // The full protocol's own rules are not there.
    EXPECT_EQ(all.find("Learn stability first (staying healthy and balanced)"), std::string::npos);
    EXPECT_EQ(all.find("unless every agent is below it"), std::string::npos);
    // The user prompts are the full protocol's, filled from the same schema.
    EXPECT_EQ(curriculum_prompt(spec, 5, Protocol::kPaper).user, curriculum_prompt(spec, 5).user);
    const std::string user =
        evaluation_prompt(spec, current, 3, history(), stats, Protocol::kPaper).user;
    expect_contains(user, "(k from 0 to\n2)", "range");
    expect_contains(user, "\nAgent 0:\n  episode length: 500", "agent 0");
    expect_contains(user, "Agent 2: FAILED (did not compile).", "failed agent");
  }
  // full is unchanged by the protocol machinery.
  const EnvSpec& ant = find_env_spec("ant");
  EXPECT_EQ(curriculum_prompt(ant, 5, Protocol::kFull).system, curriculum_prompt(ant, 5).system);
  EXPECT_EQ(parse_protocol("paper"), Protocol::kPaper);
  EXPECT_STREQ(protocol_name(Protocol::kFull), "full");
  try {
    parse_protocol("Paper");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "--protocol must be full or paper, not 'Paper'");
  }
  try {
    curriculum_prompt(find_env_spec("pendulum"), 5, Protocol::kPaper);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "--protocol paper: env 'pendulum' belongs to none of the paper's env families");
  }
}

}  // namespace
}  // namespace curricullm
