// The builtin designer: its curricula, task codes and decisions are texts that go through the
// same parsers; rewards obey the sandbox rules and compile against the reward API; deterministic
// given a seed; generic over envs.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <regex>

#include "core/columns.h"
#include "curriculum/builtin_designer.h"
#include "curriculum/parsers.h"
#include "curriculum/prompts.h"
#include "jit/compile.h"
#include "robots/registry.h"
#include "tests/support/reward_check.h"

namespace curricullm {
namespace {

// An env the designer knows nothing about: no recognised variable, no goal space.
EnvSpec unknown_env() {
  EnvSpec s;
  s.name = "mystery";
  s.robot_description = "A thing.";
  s.target_task = "Do the thing.";
  s.schema = Schema({{"foo", 2, "", {1.0f}, "foo"}, {"bar", 1, "", {1.0f}, "bar"}});
  s.max_episode_steps = 200;
  s.control_dt = 0.02f;
  return s;
}

// A goal-conditioned env with an achieved/desired pair and a goal space.
EnvSpec reach_env() {
  EnvSpec s;
  s.name = "reach";
  s.robot_description = "A point.";
  s.target_task = "Reach the goal.";
  s.schema = Schema({{"achieved_goal", 2, "m", {1.0f}, "position"},
                     {"desired_goal", 2, "m", {1.0f}, "goal"},
                     {"is_alive", 1, "", {1.0f}, "alive"}});
  s.goal_space = {{"max_goal_distance", 0.5f, 4.0f, 0.5f, 4.0f, "m", "start-goal distance"}};
  s.goal.dim = 2;
  s.goal.achieved_variable = 0;
  s.goal.desired_variable = 1;
  s.goal.success_distance = 0.45f;
  s.max_episode_steps = 700;
  s.control_dt = 0.05f;
  return s;
}

TEST(BuiltinDesigner, AntCurriculumAnnealsTheRangesStabilityFirst) {
  const EnvSpec& spec = find_env_spec("ant");
  auto plan = builtin_curriculum_plan(spec, 5);
  ASSERT_EQ(plan.size(), 4u);
  EXPECT_TRUE(plan[0].stability);
  EXPECT_EQ(plan[0].goals.lo, (std::vector<float>{0, 0, 0}));
  EXPECT_EQ(plan[0].goals.hi, (std::vector<float>{0, 0, 0}));
  EXPECT_FLOAT_EQ(plan[1].goals.hi[0], 0.33f);
  EXPECT_FLOAT_EQ(plan[1].goals.lo[2], -0.33f);
  EXPECT_FLOAT_EQ(plan[2].goals.hi[1], 0.67f);
  EXPECT_EQ(plan[3].goals.lo, spec.target_ranges().lo);
  EXPECT_EQ(plan[3].goals.hi, spec.target_ranges().hi);

  auto parsed = parse_curriculum(builtin_curriculum_reply(spec, 5));
  ASSERT_TRUE(parsed.ok()) << parsed.error;
  ASSERT_EQ(parsed.value->size(), 4u);
  EXPECT_EQ((*parsed.value)[0].name, "Stable standing");
  EXPECT_EQ((*parsed.value)[1].name, "Tracking at 33% of the target ranges");
  EXPECT_EQ((*parsed.value)[3].name, "Original task");
  EXPECT_TRUE((*parsed.value)[3].is_target);
  EXPECT_EQ((*parsed.value)[1].description,
            "While staying stable (keep is_alive at 1, keep the body level (projected_gravity[0] "
            "and projected_gravity[1] near 0), use small torques), make base_lin_vel[0] follow "
            "command[0] (lin_vel_x), base_lin_vel[1] follow command[1] (lin_vel_y), "
            "base_ang_vel[2] follow command[2] (ang_vel_z). Command ranges: lin_vel_x in [-0.33, "
            "0.33], lin_vel_y in [-0.33, 0.33], ang_vel_z in [-0.33, 0.33].");
  EXPECT_EQ(builtin_curriculum_plan(spec, 2).size(), 2u);
  auto one = builtin_curriculum_plan(spec, 1);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].task.name, "Original task");
}

TEST(BuiltinDesigner, FamiliesFollowTheEnvsVariables) {
  EXPECT_EQ(design_family(find_env_spec("ant")), DesignFamily::kLocomotion);
  EXPECT_EQ(design_family(find_env_spec("humanoid-velocity")), DesignFamily::kLocomotion);
  EXPECT_EQ(design_family(find_env_spec("fetch-push")), DesignFamily::kManipulation);
  EXPECT_EQ(design_family(find_env_spec("fetch-slide")), DesignFamily::kManipulation);
  EXPECT_EQ(design_family(find_env_spec("antmaze-umaze")), DesignFamily::kGoalReaching);
  EXPECT_EQ(design_family(find_env_spec("point-reach")), DesignFamily::kGeneric);
  EXPECT_EQ(design_family(reach_env()), DesignFamily::kGeneric);
  EXPECT_EQ(design_family(unknown_env()), DesignFamily::kGeneric);
}

// Fetch: reach the object, move it toward the goal (dense), then the original task; the goal
// distribution stays the target's; rewards use the end effector, the object and the goal.
TEST(BuiltinDesigner, ManipulationReachesThenMovesTheObject) {
  const EnvSpec& spec = find_env_spec("fetch-push");
  auto plan = builtin_curriculum_plan(spec, 5);
  ASSERT_EQ(plan.size(), 3u);
  EXPECT_EQ(plan[0].task.name, "Reach the object");
  EXPECT_EQ(plan[1].task.name, "Move the object toward the goal");
  EXPECT_EQ(plan[2].task.name, "Original task");
  EXPECT_TRUE(plan[2].task.is_target);
  for (const BuiltinStage& s : plan) EXPECT_EQ(s.goals.hi, spec.target_ranges().hi);
  BuiltinOptions o{0, 5};
  std::string reach = builtin_task_code_reply(spec, o, 1, 1, false);
  // The pushing point: 5 cm behind the object on the line from the goal through it.
  const std::string point =
      "pushing_point_distance(s.end_effector_position[0], s.end_effector_position[1], "
      "s.end_effector_position[2], s.block_position[0], s.block_position[1], s.block_position[2], "
      "s.goal_position[0], s.goal_position[1])";
  EXPECT_NE(reach.find("float pushing_point_distance(float ex, float ey, float ez, float ox, "
                       "float oy, float oz,\n                             float gx, float gy) {\n"
                       "  float dx = gx - ox;\n  float dy = gy - oy;\n"
                       "  float d = sqrtf(dx * dx + dy * dy) + 1e-6f;\n"
                       "  float px = ox - 0.05f * dx / d;\n  float py = oy - 0.05f * dy / d;\n"
                       "  return sqrtf(square(ex - px) + square(ey - py) + square(ez - oz));\n}"),
            std::string::npos)
      << reach;
  EXPECT_NE(reach.find("float reach = -" + point + ";"), std::string::npos) << reach;
  EXPECT_NE(reach.find("float ready = " + point + " < 0.02f ? 1.0f : 0.0f;"), std::string::npos)
      << reach;
  EXPECT_EQ(reach.find("float push ="), std::string::npos) << reach;
  std::string move = builtin_task_code_reply(spec, o, 2, 1, false);
  for (const std::string& term :
       {std::string("float push = -distance(s.block_position, s.goal_position);"),
        std::string("float success = distance(s.block_position, s.goal_position) < 0.05f ? 1.0f : "
                    "0.0f;"),
        "float reach = -" + point + ";"})
    EXPECT_NE(move.find(term), std::string::npos) << term << "\n" << move;
  EXPECT_EQ(builtin_curriculum_plan(spec, 2)[0].task.name, "Move the object toward the goal");
}

// AntMaze: move and explore near the start, then reach goals within a growing
// goal_dist_threshold, then the full maze.
TEST(BuiltinDesigner, GoalReachingGrowsTheGoalDistance) {
  const EnvSpec& spec = find_env_spec("antmaze-umaze");
  auto plan = builtin_curriculum_plan(spec, 5);
  ASSERT_EQ(plan.size(), 4u);
  EXPECT_EQ(plan[0].task.name, "Move and explore");
  EXPECT_EQ(plan[1].task.name, "Reach nearby goals");
  EXPECT_EQ(plan[3].task.name, "Original task");
  const std::vector<float> lo = {3, 3, 3, 15}, hi = {3, 6, 9, 15};
  for (int i = 0; i < 4; ++i) {
    EXPECT_FLOAT_EQ(plan[i].goals.lo[0], lo[i]) << i;
    EXPECT_FLOAT_EQ(plan[i].goals.hi[0], hi[i]) << i;
  }
  BuiltinOptions o{0, 5};
  std::string explore = builtin_task_code_reply(spec, o, 1, 1, false);
  for (const char* term :
       {"float progress = expf(-s.goal_distance);", "float speed = norm(s.torso_velocity);",
        "float success = s.goal_distance <= 0.45f ? 1.0f : 0.0f;",
        "float tilt = square(s.torso_orientation[1]) + square(s.torso_orientation[2]);"})
    EXPECT_NE(explore.find(term), std::string::npos) << term << "\n" << explore;
  EXPECT_NE(explore.find("goal_dist_threshold: [3, 3]"), std::string::npos) << explore;
  EXPECT_EQ(builtin_task_code_reply(spec, o, 2, 1, false).find("speed"), std::string::npos);
}

// The rewards' approach term follows the U's centreline: across the inner wall it pays for
// walking toward the corner, not straight at the goal behind the wall.
TEST(BuiltinDesigner, GoalReachingApproachFollowsTheMazeRoute) {
  const EnvSpec& spec = find_env_spec("antmaze-umaze");
  ASSERT_EQ(spec.goal.route.size(), 4u);
  EXPECT_EQ(spec.goal.route[1], (std::array<float, 2>{4, 4}));
  EXPECT_EQ(spec.goal.route[2], (std::array<float, 2>{4, -4}));
  const std::string reply = builtin_task_code_reply(spec, BuiltinOptions{0, 5}, 4, 1, false);
  ParseResult<TaskCode> code = parse_task_code(reply, spec);
  ASSERT_TRUE(code.value) << code.error;
  CompileResult compiled = compile_reward(spec.schema, code.value->reward_source);
  ASSERT_TRUE(compiled.ok) << compiled.diagnostics << reply;
  std::smatch weight;
  ASSERT_TRUE(
      std::regex_search(reply, weight, std::regex(R"(const float w_approach = ([0-9.]+)f;)")))
      << reply;
  const float w_approach = std::stof(weight[1].str());
  // Reward of a torso at p moving with velocity v (1 m/s), the goal at g; upright, no success.
  auto reward = [&](float px, float py, float vx, float vy, float gx, float gy) {
    const Schema& schema = spec.schema;
    ColumnStore cols(schema.num_columns(), 1);
    auto set = [&](const std::string& name, int k, float value) {
      cols.at(schema.column_of(name) + k, 0) = value;
    };
    const std::string& achieved = schema.variables()[spec.goal.achieved_variable].name;
    const std::string& desired = schema.variables()[spec.goal.desired_variable].name;
    set(achieved, 0, px), set(achieved, 1, py);
    set(desired, 0, gx), set(desired, 1, gy);
    set("goal_distance", 0, std::hypot(gx - px, gy - py));
    set("torso_orientation", 0, 1.0f);
    set("torso_velocity", 0, vx), set("torso_velocity", 1, vy);
    float out = 0;
    compiled.kernel.fn()(cols.column_pointers(), 0, 1, &out);
    return out;
  };
  // Top corridor, goal straight below behind the wall: +x (to the corner (4, 4)) earns w, -y 0.
  EXPECT_NEAR(reward(-4, 4, 1, 0, -4, -4) - reward(-4, 4, 0, -1, -4, -4), w_approach, 1e-3);
  // Right passage, goal in the bottom corridor's far end: -y (to the corner (4, -4)) earns w,
  // heading straight at the goal (-0.894, -0.447) earns 0.447 w.
  EXPECT_NEAR(reward(4, 0, 0, -1, -4, -4) - reward(4, 0, -0.894f, -0.447f, -4, -4),
              (1 - 0.447f) * w_approach, 1e-3);
  // The same corridor: straight at the goal.
  EXPECT_NEAR(reward(-4, 4, 1, 0, 2, 4) - reward(-4, 4, 0, -1, 2, 4), w_approach, 1e-3);
}

// --protocol paper's goal space (protocol_env_spec): Fetch fixed at the target, AntMaze's
// goal_dist_threshold one of 5, 8 or 15 (no limit), the ant's ang_vel_z fixed at [-1, 1]; the
// builtin designer keeps to it and the parser enforces it.
TEST(BuiltinDesigner, PaperProtocolGoalSpaceIsOfferedKeptAndEnforced) {
  auto goal_error = [](const EnvSpec& spec, const std::string& goal) {
    auto r = parse_task_code(
        "```cpp\nfloat reward_curriculum(const State& s) {\n  return 0.0f;\n}\n```\n```goal\n" +
            goal + "\n```\n",
        spec);
    return r.ok() ? std::string("ok") : r.error;
  };
  const EnvSpec maze = protocol_env_spec(find_env_spec("antmaze-umaze"), Protocol::kPaper);
  const EnvSpec fetch = protocol_env_spec(find_env_spec("fetch-push"), Protocol::kPaper);
  const EnvSpec ant = protocol_env_spec(find_env_spec("ant"), Protocol::kPaper);
  EXPECT_EQ(goal_space_text(maze),
            "- goal_dist_threshold: " + maze.goal_space[0].description +
                "; target range [15, 15] m; allowed: one of 5, 8, 15 m (as [v, v])\n");
  EXPECT_NE(goal_space_text(fetch).find("; target range [0.15, 0.15] m; fixed: it cannot be "
                                        "changed\n"),
            std::string::npos);
  EXPECT_NE(goal_space_text(ant).find("ang_vel_z: commanded turning rate (counter-clockwise +); "
                                      "target range [-1, 1] rad/s; fixed: it cannot be changed\n"),
            std::string::npos);
  EXPECT_NE(goal_space_text(ant).find("lin_vel_x: "), std::string::npos);
  EXPECT_EQ(goal_space_text(ant).find("lin_vel_x: commanded forward velocity; target range [-1, "
                                      "1] m/s; fixed"),
            std::string::npos);
  EXPECT_EQ(goal_error(maze, "goal_dist_threshold: [8, 8]"), "ok");
  EXPECT_EQ(goal_error(maze, "goal_dist_threshold: [15, 15]"), "ok");
  EXPECT_EQ(goal_error(maze, "goal_dist_threshold: [5, 8]"),
            "goal 'goal_dist_threshold': range [5, 8] is not one of [5, 5], [8, 8], [15, 15]");
  EXPECT_EQ(goal_error(find_env_spec("antmaze-umaze"), "goal_dist_threshold: [5, 8]"), "ok");
  EXPECT_EQ(goal_error(fetch, "target_range: [0, 0.05]"),
            "goal 'target_range': range [0, 0.05] differs from its fixed range [0.15, 0.15] (it "
            "cannot be changed)");
  EXPECT_EQ(goal_error(fetch, "target_range: [0.15, 0.15]"), "ok");
  EXPECT_EQ(goal_error(ant, "ang_vel_z: [-0.5, 0.5]"),
            "goal 'ang_vel_z': range [-0.5, 0.5] differs from its fixed range [-1, 1] (it cannot "
            "be changed)");
  EXPECT_EQ(goal_error(ant, "lin_vel_x: [-0.5, 0.5]"), "ok");
  // The full protocol's goal space is the env's own.
  const EnvSpec full = protocol_env_spec(find_env_spec("antmaze-umaze"), Protocol::kFull);
  EXPECT_TRUE(full.goal_space[0].choices.empty());
  EXPECT_EQ(full.goal_space[0].outer_lo, 3.0f);
  // The designer's plan under paper: thresholds snapped to the offered values, ang_vel_z kept.
  auto plan = builtin_curriculum_plan(maze, 5);
  const std::vector<float> thresholds = {5, 8, 8, 15};  // 5, 7.5, 10, 15 snapped
  ASSERT_EQ(plan.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(plan[i].goals.lo[0], thresholds[i]) << i;
    EXPECT_EQ(plan[i].goals.hi[0], thresholds[i]) << i;
  }
  for (const auto& stage : builtin_curriculum_plan(ant, 5)) {
    EXPECT_EQ(stage.goals.lo[2], -1.0f);
    EXPECT_EQ(stage.goals.hi[2], 1.0f);
  }
  for (const EnvSpec* spec : {&maze, &fetch, &ant}) {
    BuiltinOptions o{7, 5};
    const int stages = static_cast<int>(builtin_curriculum_plan(*spec, 5).size());
    for (int n = 1; n <= stages; ++n)
      for (int k = 1; k <= 3; ++k) {
        auto code = parse_task_code(builtin_task_code_reply(*spec, o, n, k, false), *spec);
        EXPECT_TRUE(code.ok()) << spec->name << " " << n << "/" << k << ": " << code.error;
      }
  }
}

// A request tagged as the target subtask gets the plan's last stage whatever its number: the
// zeroshot baseline's one subtask is numbered 1, and stage 1 of every family is an easier task
// (stand still, reach the object, explore at 3 m goals).
TEST(BuiltinDesigner, TheTargetSubtaskGetsThePlansLastStageWhateverItsNumber) {
  for (const char* name : {"ant", "humanoid-velocity", "fetch-push", "antmaze-umaze"}) {
    const EnvSpec& spec = find_env_spec(name);
    const BuiltinOptions o{3, 5};
    const auto plan = builtin_curriculum_plan(spec, 5);
    const int last = static_cast<int>(plan.size());
    ASSERT_GE(last, 3) << name;
    BuiltinDesigner designer(spec, o);
    ChatRequest request;
    request.n = 2;
    request.tag = {"taskcode", 1, 0, 0, true};
    const ChatResponse target = designer.complete(request);
    ASSERT_EQ(target.choices.size(), 2u) << name;
    for (int k = 1; k <= 2; ++k) {
      EXPECT_EQ(target.choices[k - 1], builtin_task_code_reply(spec, o, last, k, false)) << name;
      auto code = parse_task_code(target.choices[k - 1], spec);
      ASSERT_TRUE(code.ok()) << name << ": " << code.error;
      EXPECT_EQ(code.value->goals.lo, spec.target_ranges().lo) << name;
      EXPECT_EQ(code.value->goals.hi, spec.target_ranges().hi) << name;
    }
    const std::string target_source = parse_task_code(target.choices[0], spec).value->reward_source;
    EXPECT_EQ(target_source.find("// builtin designer (no LLM): task " + std::to_string(last) +
                                 " \"Original task\", sample 1 (balanced)\n"),
              0u)
        << name << "\n"
        << target_source;
    // Untagged, subtask 1 is the plan's first stage, whose goal ranges are not the target's.
    request.tag.target = false;
    const ChatResponse first = designer.complete(request);
    EXPECT_EQ(first.choices[0], builtin_task_code_reply(spec, o, 1, 1, false)) << name;
    auto code = parse_task_code(first.choices[0], spec);
    ASSERT_TRUE(code.ok()) << name << ": " << code.error;
    EXPECT_TRUE(code.value->goals.lo != spec.target_ranges().lo ||
                code.value->goals.hi != spec.target_ranges().hi ||
                code.value->reward_source !=
                    parse_task_code(target.choices[0], spec).value->reward_source)
        << name;
  }
}

TEST(BuiltinDesigner, TaskCodesParseWithThePlannedRangesForEveryEnv) {
  std::vector<EnvSpec> specs = {find_env_spec("ant"),
                                find_env_spec("humanoid-velocity"),
                                find_env_spec("fetch-push"),
                                find_env_spec("fetch-slide"),
                                find_env_spec("antmaze-umaze"),
                                unknown_env(),
                                reach_env()};
  for (const EnvSpec& spec : specs) {
    BuiltinOptions o{7, 5};
    auto plan = builtin_curriculum_plan(spec, 5);
    std::vector<std::string> sources;
    for (int n = 1; n <= static_cast<int>(plan.size()); ++n)
      for (int k = 1; k <= 5; ++k)
        for (bool minimal : {false, true}) {
          std::string reply = builtin_task_code_reply(spec, o, n, k, minimal);
          auto code = parse_task_code(reply, spec);
          ASSERT_TRUE(code.ok()) << spec.name << " " << n << "/" << k << ": " << code.error;
          EXPECT_EQ(code.value->goals.lo, plan[n - 1].goals.lo);
          EXPECT_EQ(code.value->goals.hi, plan[n - 1].goals.hi);
          EXPECT_EQ(testing::sandbox_violations(code.value->reward_source), "")
              << spec.name << "\n"
              << code.value->reward_source;
          sources.push_back(code.value->reward_source);
        }
    EXPECT_EQ(testing::compile_snippets(spec.schema, sources), "") << spec.name;
  }
}

TEST(BuiltinDesigner, RewardsUseTheRecognisedVariables) {
  BuiltinOptions o{0, 5};
  std::string ant = builtin_task_code_reply(find_env_spec("ant"), o, 2, 1, false);
  for (const char* term :
       {"track(s.command[0], s.base_lin_vel[0], sigma)",
        "track(s.command[2], s.base_ang_vel[2], sigma)", "s.is_alive",
        "square(s.projected_gravity[0]) + square(s.projected_gravity[1])",
        "sum_sq(s.torques) * 0.125f", "square(s.base_lin_vel[2])", "sum_abs(s.joint_past_limits)"})
    EXPECT_NE(ant.find(term), std::string::npos) << term << "\n" << ant;
  std::string humanoid =
      builtin_task_code_reply(find_env_spec("humanoid-velocity"), o, 2, 1, false);
  for (const char* term :
       {"track(s.command[2], s.base_ang_vel[2], sigma)", "float tilt = s.nonflat_base_orientation;",
        "square(s.base_height_diff)", "sum_sq(s.joint_acc) * 0.0833333f"})
    EXPECT_NE(humanoid.find(term), std::string::npos) << term << "\n" << humanoid;
  std::string reach = builtin_task_code_reply(reach_env(), o, 1, 1, false);
  EXPECT_NE(reach.find("expf(-distance(s.achieved_goal, s.desired_goal) * 1.11111f)"),
            std::string::npos)
      << reach;
  std::string mystery = builtin_task_code_reply(unknown_env(), o, 1, 1, false);
  EXPECT_NE(mystery.find("  float reward = 0.0f;\n  return reward;\n"), std::string::npos)
      << mystery;
  std::string minimal = builtin_task_code_reply(find_env_spec("ant"), o, 2, 1, true);
  EXPECT_EQ(minimal.find("tilt"), std::string::npos);
  EXPECT_NE(minimal.find("w_alive"), std::string::npos);
}

TEST(BuiltinDesigner, DeterministicGivenASeedAndVariationsDiffer) {
  const EnvSpec& spec = find_env_spec("ant");
  BuiltinOptions a{3, 5}, b{4, 5};
  EXPECT_EQ(builtin_task_code_reply(spec, a, 2, 1, false),
            builtin_task_code_reply(spec, a, 2, 1, false));
  EXPECT_NE(builtin_task_code_reply(spec, a, 2, 1, false),
            builtin_task_code_reply(spec, b, 2, 1, false));
  std::set<std::string> distinct;
  for (int k = 1; k <= 4; ++k) distinct.insert(builtin_task_code_reply(spec, a, 2, k, false));
  EXPECT_EQ(distinct.size(), 4u);
  ASSERT_EQ(builtin_reward_variations().size(), 4u);
  EXPECT_EQ(builtin_reward_variations()[1].name, "tracking-heavy");
  // Weights follow the variation: tracking-heavy weighs tracking 1.5x (+-10 % jitter) of balanced.
  auto weight = [&](int k, const std::string& name) {
    std::string t = builtin_task_code_reply(spec, BuiltinOptions{0, 5}, 3, k, false);
    size_t p = t.find("const float w_" + name + " = ");
    return std::stod(t.substr(p + 17 + name.size()));
  };
  double ratio = weight(2, "track_lin_vel_x") / weight(1, "track_lin_vel_x");
  EXPECT_GT(ratio, 1.5 * 0.9 / 1.1);
  EXPECT_LT(ratio, 1.5 * 1.1 / 0.9);
  EXPECT_LT(weight(2, "tilt") / weight(1, "tilt"), 0.5 * 1.1 / 0.9);
}

CandidateStatistics agent(int k, double length, double error) {
  CandidateStatistics c;
  c.agent = k;
  c.episodes = 8;
  c.episode_length = {length, 1};
  c.terminations = {{"timeout", 1.0}};
  c.metrics = {{"tracking_error", {error, 0.1}}, {"yaw_rate_error", {error / 2, 0.1}}};
  return c;
}

TEST(BuiltinDesigner, EvaluatorScoresWithTheDocumentedRule) {
  const EnvSpec& spec = find_env_spec("ant");  // max episode length 1000, healthy >= 100
  auto decide = [&](std::vector<CandidateStatistics> agents, int subtask) {
    StatisticsReport r = make_report(spec, 8, agents);
    // Round trip through the text, as the designer reads it from the prompt.
    std::string reply =
        builtin_evaluation_reply(*parse_statistics(format_statistics(r)).value, subtask == 1);
    std::vector<bool> ok;
    for (const auto& a : agents) ok.push_back(!a.failed);
    auto d = parse_decision(reply, ok);
    EXPECT_TRUE(d.ok()) << d.error << "\n" << reply;
    return d.ok() ? d.value->agent : -1;
  };
  // score = w * L + S - E with E = tracking_error + yaw_rate_error = 1.5 * error:
  // agent 2 (1 * 0.8 - 0.3 = 0.5) beats agent 1 (1.0 - 0.6 = 0.4) and agent 3 (0.5 - 0.15).
  EXPECT_EQ(decide({agent(1, 1000, 0.4), agent(2, 800, 0.2), agent(3, 500, 0.1)}, 2), 2);
  // On the first subtask length counts twice: agent 1 (2.0 - 0.6 = 1.4) beats 2 (1.6 - 0.3).
  EXPECT_EQ(decide({agent(1, 1000, 0.4), agent(2, 800, 0.2), agent(3, 500, 0.1)}, 1), 1);
  // Too-short episodes are not eligible even with the best score ...
  EXPECT_EQ(decide({agent(1, 150, 0.5), agent(2, 50, 0.0)}, 3), 1);
  // ... unless no agent is healthy.
  EXPECT_EQ(decide({agent(1, 60, 0.5), agent(2, 50, 0.0)}, 3), 2);
  // Failed candidates are never chosen; ties go to the lower number.
  EXPECT_EQ(
      decide({failed_candidate(1, "did not compile"), agent(2, 500, 0.1), agent(3, 500, 0.1)}, 2),
      2);
  StatisticsReport r = make_report(spec, 8, {agent(1, 1000, 0.4), agent(2, 900, 0.2)});
  EXPECT_EQ(
      builtin_evaluation_reply(r, false),
      "Decision: Agent 2\nReason: Agent 2 has the highest score 0.600 (1 x episode length "
      "0.900 of the maximum + success 0.000 - errors 0.300); Agent 1 0.400. Builtin scoring "
      "rule: w x L + S - E, w = 2 on the first task, else 1 (E: the error metrics and the final "
      "goal distance).\n");
}

TEST(BuiltinDesigner, AnswersRequestsByTagThroughTheClientInterface) {
  const EnvSpec& spec = find_env_spec("ant");
  BuiltinDesigner d(spec, {11, 5});
  EXPECT_EQ(d.label(), "builtin designer (no LLM)");
  ChatRequest cur = make_request(curriculum_prompt(spec), "m", 1.0, 1, {"curriculum", 0, 0, 0});
  ChatResponse c = d.complete(cur);
  ASSERT_EQ(c.choices.size(), 1u);
  auto curriculum = parse_curriculum(c.choices[0]);
  ASSERT_TRUE(curriculum.ok());
  Subtask task2 = (*curriculum.value)[1];
  ChatRequest tc =
      make_request(taskcode_prompt(spec, task2, 2, {}), "m", 1.0, 3, {"taskcode", 2, 0, 0});
  ChatResponse t = d.complete(tc);
  ASSERT_EQ(t.choices.size(), 3u);
  for (int k = 0; k < 3; ++k)
    EXPECT_EQ(t.choices[k], builtin_task_code_reply(spec, {11, 5}, 2, k + 1, false));
  ChatRequest one = tc;
  one.n = 1;
  one.tag.sample = 2;
  one.tag.attempt = 1;
  EXPECT_EQ(d.complete(one).choices[0], builtin_task_code_reply(spec, {11, 5}, 2, 2, true));
  StatisticsReport stats = make_report(spec, 8, {agent(1, 1000, 0.9), agent(2, 1000, 0.1)});
  ChatRequest ev = make_request(evaluation_prompt(spec, task2, 2, {}, stats), "m", 1.0, 1,
                                {"evaluation", 2, 0, 0});
  auto decision = parse_decision(d.complete(ev).choices[0], {true, true});
  ASSERT_TRUE(decision.ok());
  EXPECT_EQ(decision.value->agent, 2);
  // Subtask 1 of a curriculum weighs episode length twice (agent 1: 2 - 0.6 beats 1.6 - 0.3);
  // zeroshot's subtask 1 is the target and weighs it once (agent 2: 0.8 - 0.3 beats 1 - 0.6).
  StatisticsReport close = make_report(spec, 8, {agent(1, 1000, 0.4), agent(2, 800, 0.2)});
  ChatRequest first = make_request(evaluation_prompt(spec, task2, 1, {}, close), "m", 1.0, 1,
                                   {"evaluation", 1, 0, 0});
  EXPECT_EQ(parse_decision(d.complete(first).choices[0], {true, true}).value->agent, 1);
  first.tag.target = true;
  EXPECT_EQ(parse_decision(d.complete(first).choices[0], {true, true}).value->agent, 2);
  ChatRequest bad = cur;
  bad.tag.step = "poem";
  try {
    d.complete(bad);
    FAIL();
  } catch (const LlmError& e) {
    EXPECT_EQ(e.kind(), LlmErrorKind::kUnsupported);
    EXPECT_NE(std::string(e.what()).find("unknown step 'poem'"), std::string::npos);
  }
  ChatRequest no_stats = ev;
  no_stats.messages[1].content = "nothing";
  EXPECT_THROW(d.complete(no_stats), LlmError);
}

}  // namespace
}  // namespace curricullm

namespace curricullm {
namespace {

// The checks above must be able to fail.
TEST(RewardCheck, RejectsWhatTheSandboxRejects) {
  using testing::sandbox_violations;
  EXPECT_EQ(sandbox_violations("float reward_curriculum(const State& s) { return s.x; }"), "");
  EXPECT_NE(
      sandbox_violations("float reward_curriculum(const State& s) { while (1) {} return 0; }"), "");
  EXPECT_NE(
      sandbox_violations("float g = 1.0f;\nfloat reward_curriculum(const State& s) { return g; }"),
      "");
  EXPECT_NE(sandbox_violations(
                "float reward_curriculum(const State& s) { const float* p = &s.x; return *p; }"),
            "");
  EXPECT_NE(sandbox_violations("float reward_curriculum(const State& s) { return std::exp(s.x); }"),
            "");
  EXPECT_NE(sandbox_violations("float reward_curriculum(const State& s) { return exp(s.x); }"), "");
  EXPECT_NE(sandbox_violations("float reward_curriculum(const State& s) { float r = 0; for (int i "
                               "= 0; i < 100; ++i) r += 1; return r; }"),
            "");
  EXPECT_EQ(sandbox_violations("float reward_curriculum(const State& s) { float r = 0; for (int i "
                               "= 0; i < 8; ++i) r += 1; return r; }"),
            "");
  EXPECT_NE(sandbox_violations("float helper(const State& s) { return 1; }"),
            "");  // no reward_curriculum
  Schema schema({{"x", 1, "", {1.0f}, "x"}});
  EXPECT_EQ(testing::compile_snippets(schema,
                                      {"float reward_curriculum(const State& s) { return s.x; }"}),
            "");
  std::string bad = testing::compile_snippets(
      schema, {"float reward_curriculum(const State& s) { return s.nope; }"});
  EXPECT_NE(bad.find("nope"), std::string::npos) << bad;
}

}  // namespace
}  // namespace curricullm
