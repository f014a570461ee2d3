// The three CurricuLLM prompts (curriculum, task code, evaluation) and the two re-ask messages,
// filled from an env's EnvSpec.
//
// The templates are the plain-text files curriculum/prompts/*.txt (and, for --protocol paper,
// the system prompts of each env family in prompts/<family>/*.txt), embedded into the library at
// build time ({{placeholder}} syntax; every placeholder must be filled and every value used).
// Everything env-specific comes from the EnvSpec: robot description, target task, initial state,
// the goal space with its target and outer bounds, the schema variables (their names exactly as
// in the schema, widths, units, scales, meanings), the generated `State` struct
// (kernels/codegen.h) and the list of reward API functions parsed from reward_api.h itself. No
// variable or function name is typed a second time here.
//
// History: the task-code prompt lists every previous subtask's name, description, reason and
// chosen code (reward + goal block) — the paper's "chain of task code"; the evaluation prompt
// lists the previous subtasks and the statistics text of statistics.h.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/env.h"
#include "curriculum/llm_client.h"
#include "curriculum/parsers.h"
#include "curriculum/run_choices.h"
#include "curriculum/statistics.h"

namespace curricullm {

struct Prompt {
  std::string system;
  std::string user;
};

// A finished subtask as later prompts see it: the task and the chosen candidate's code.
struct ChosenTask {
  Subtask task;
  std::string reward_source;
  std::string goal_block;  // format_goal_block() of the chosen ranges
};

// The official code's prompt family of an env: "gym" (goal-conditioned envs: Fetch, AntMaze,
// point-reach) or "locomotion" (velocity-command envs: ant, humanoid-velocity); "" for neither.
std::string paper_family(const EnvSpec& spec);

// The goal space and schema a protocol offers the LLM (a copy of `spec`; kFull: unchanged).
// kPaper, as the official code: the schema shows EnvSpec::paper_scales (rescaled_schema: the
// columns keep the env's normalisation and kernels compiled against the view convert on load,
// so built-in kernels and envs are untouched); the Fetch goal distribution is fixed at the target
// (outer bounds = target); AntMaze's goal_dist_threshold is one of 5, 8 or the target's 15 (the
// official "None": no limit); a locomotion env's ang_vel_z command is fixed at [-1, 1] as the
// official humanoid prompt states (the committed env config draws +-0.5; the prompt's value is the
// one the LLM saw). humanoid-velocity commands a heading, not ang_vel_z, so nothing of it is fixed.
EnvSpec protocol_env_spec(const EnvSpec& spec, Protocol protocol);

Prompt curriculum_prompt(const EnvSpec& spec, int max_tasks = 5,
                         Protocol protocol = Protocol::kFull);
// `current_index` is the 1-based position of `current` in the curriculum; `history` holds the
// subtasks before it, in order.
Prompt taskcode_prompt(const EnvSpec& spec, const Subtask& current, int current_index,
                       const std::vector<ChosenTask>& history, Protocol protocol = Protocol::kFull);
// Under kPaper the statistics must number agents from 0 (stats.first_agent_number).
Prompt evaluation_prompt(const EnvSpec& spec, const Subtask& current, int current_index,
                         const std::vector<ChosenTask>& history, const StatisticsReport& stats,
                         Protocol protocol = Protocol::kFull);

// system + user messages; the tag is set as given.
ChatRequest make_request(const Prompt& prompt, const std::string& model, double temperature, int n,
                         const RequestTag& tag);

// The re-ask texts appended as a user message after the rejected reply.
std::string parse_repair_message(const std::string& parse_error);
std::string code_repair_message(const std::string& diagnostics);

// Pieces (also used by the builtin designer and the tests).
std::string variables_text(const Schema& schema);   // one "- name ..." line per variable
std::string goal_space_text(const EnvSpec& spec);   // one "- name ..." line per dimension
std::string reward_api_text(const Schema& schema);  // "Functions you may call: ..."
// Names of the functions reward_api.h offers to reward code, in header order.
std::vector<std::string> reward_api_functions();
// Minimum healthy mean episode length the evaluator is told about: max_episode_steps / 10.
int min_healthy_episode_length(const EnvSpec& spec);

// The raw template text by file stem ("curriculum_system", ...); throws std::out_of_range.
const std::string& prompt_template(const std::string& name);
std::vector<std::string> prompt_template_names();

}  // namespace curricullm
