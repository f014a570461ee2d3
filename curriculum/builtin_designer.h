// The builtin designer: an offline, deterministic stand-in for the LLM ("builtin designer (no
// LLM)" in logs and reports). It answers the same three requests with TEXT in the formats an LLM
// uses, and that text goes through the same parsers and the same JIT as an LLM's. It writes what
// an expert would write from the env's variables, per family (design_family), in the spirit of
// the paper's examples (METHOD.md):
//   manipulation (Fetch): 1 reach the object (-|ee - object|, a contact bonus), 2 move the
//     object toward the goal (reach + -|object - goal| + a success bonus), 3 the original task
//     (the same terms, success weighted up); the goal distribution stays the target's.
//   goal reaching (AntMaze): 1 move and explore (speed, upright, exp(-goal_distance)) with goals
//     at the smallest allowed goal_dist_threshold, 2-3 reach goals within a growing threshold
//     (exp(-goal_distance), a success bonus within the success distance), 4 the full maze.
//   locomotion and generic: range annealing, as follows.
// Curricula hold at most max_tasks tasks (the later stages are kept, the original task last).
//
// Locomotion / generic curriculum (range annealing, stability first): with a goal space, up to 4
// tasks (fewer when max_tasks is smaller): task 1 holds every goal dimension at its "rest" value c
// = clamp(0, target_lo, target_hi) and asks for stability; task i of T (0-based) widens each range
// to c + f (target - c) with f = i / (T - 1); the last task is the original task with the target
// ranges. Without a goal space: 2 tasks (stability, original task).
//
// Task codes: one C++ reward per (subtask, sample) built from the schema variables it
// recognises when present (command + base_lin_vel/base_ang_vel tracking per goal dimension named
// lin_vel_<axis> / ang_vel_<axis> / yaw_rate / heading; a goal-conditioned env's achieved/desired
// distance; is_alive; projected_gravity or nonflat_base_orientation tilt; base_height_diff;
// base_lin_vel[2] bounce and base_ang_vel[0..1] roll/pitch when not tracked; torques, joint_vel,
// joint_acc effort). Unknown schemas fall back to whatever subset is present (at worst a
// constant). Term weights (base values in builtin_designer.cpp) are multiplied by the stage
// (stability task: tracking x0.5, stability x1.5, alive x2) and by the sample's variation:
//   sample 1 "balanced"         tracking x1    stability x1    alive x1  effort x1
//   sample 2 "tracking-heavy"   tracking x1.5  stability x0.5  alive x1  effort x0.5
//   sample 3 "stability-heavy"  tracking x0.75 stability x1.5  alive x2  effort x1
//   sample 4 "smooth"           tracking x1    stability x1    alive x1  effort x3
//   sample k > 4 repeats variation ((k - 1) mod 4) + 1
// and then by a seeded jitter of +-10 % per weight (Philox stream (seed, 64 * subtask + sample)),
// rounded to 3 decimals: same seed => same text. A re-ask (attempt > 0) gets the minimal reward
// (tracking + alive only) of the same sample.
//
// Evaluation (documented scoring rule over the statistics text of statistics.h, read back from
// the prompt): for each agent not FAILED, L = mean episode length / max episode length,
// S = success rate (0 when the env has no success test), E = sum of the means of the env metrics
// whose name contains "error" and of final_distance (goal envs, m); score = w L + S - E with w = 2
// on the first subtask (stability) and 1 after (and on a target-only run's one subtask). Agents
// with mean episode length < max/10 (min_healthy_episode_length) are not eligible unless no agent
// is. Highest score wins; ties go to the lower agent number.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/env.h"
#include "curriculum/llm_client.h"
#include "curriculum/parsers.h"
#include "curriculum/statistics.h"

namespace curricullm {

struct BuiltinOptions {
  uint64_t seed = 0;
  int max_tasks = 5;
};

// The env families the designer writes curricula for (from the variables it recognises).
enum class DesignFamily {
  kLocomotion,    // command tracking (command + base_lin_vel / base_ang_vel): ant, humanoid
  kManipulation,  // an end effector, an object (the achieved goal) and a goal: Fetch
  kGoalReaching,  // a goal_dist_threshold goal space: AntMaze
  kGeneric,       // anything else (range annealing over whatever is present)
};
DesignFamily design_family(const EnvSpec& spec);
const char* design_family_name(DesignFamily family);

// What a stage asks for (selects its reward terms).
enum class StageKind {
  kStability,    // locomotion / generic: stay healthy with the command at rest
  kTracking,     // locomotion / generic: follow commands in `fraction` of the target ranges
  kReachObject,  // manipulation: bring the end effector to the object
  kMoveObject,   // manipulation: move the object toward the goal (dense)
  kExplore,      // goal reaching: move, stay upright, drift toward nearby goals
  kReachGoal,    // goal reaching: reach goals within the stage's goal_dist_threshold
  kTarget,       // the original task
};

// One planned subtask: its text and goal ranges.
struct BuiltinStage {
  Subtask task;
  GoalRanges goals;
  StageKind kind = StageKind::kTarget;
  double fraction = 1;     // share of the target ranges' half-widths
  bool stability = false;  // the stability-first task
};

struct RewardVariation {
  std::string name;
  double tracking, stability, alive, effort;
};

std::vector<BuiltinStage> builtin_curriculum_plan(const EnvSpec& spec, int max_tasks);
const std::vector<RewardVariation>& builtin_reward_variations();

// The texts the designer answers with (exposed for tests and `curricullm prompt`).
std::string builtin_curriculum_reply(const EnvSpec& spec, int max_tasks);
// `subtask` and `sample` are 1-based; `minimal` is the re-ask variant.
std::string builtin_task_code_reply(const EnvSpec& spec, const BuiltinOptions& options, int subtask,
                                    int sample, bool minimal);
// Scores the statistics (see the header comment) and answers "Decision: Agent k\nReason: ...".
// `first_task`: the curriculum's first subtask, not the target (w = 2; zeroshot's one subtask is
// the target, w = 1).
std::string builtin_evaluation_reply(const StatisticsReport& stats, bool first_task);

class BuiltinDesigner : public LlmClient {
 public:
  BuiltinDesigner(const EnvSpec& spec, BuiltinOptions options);
  // Dispatches on request.tag.step; the evaluation step reads the statistics text from the last
  // user message. Throws LlmError(kUnsupported) for an unknown step or missing statistics.
  ChatResponse complete(const ChatRequest& request) override;
  std::string backend() const override { return "builtin"; }
  std::string label() const override { return "builtin designer (no LLM)"; }

 private:
  const EnvSpec& spec_;
  BuiltinOptions options_;
};

}  // namespace curricullm
