// Parsers for the three kinds of LLM reply, and the values they produce.
//
// Every parser returns a ParseResult: the value, or the precise error text that is appended to
// the re-ask (repair.h), e.g. "no ```goal block found" or
// "goal 'lin_vel_x': range [-2, 2] exceeds the outer bounds [-1, 1]".
//
// What is tolerated (LLMs format freely):
// - Curriculum: markdown around everything (#/##/### headers, **bold**, __bold__, *italics*,
//   bullets "-", "*", "+", "1.", block quotes ">"), "Task 1", "Task #1", "Task 1:", "Task 1 -
//   Name", "Subtask 1", "1. Task"; field labels Name/Description/Reason with ":" or "-",
//   case-insensitive, with values on the same line or on the following lines; blank lines and
//   trailing prose. Tasks keep the order of appearance (the numbers in the text are not trusted)
//   and the last one is the target task. Without any "Task n" header, each "Name:" starts a task.
// - Task code: the LAST fenced block (``` or ~~~) whose info string is cpp, c++, cc, cxx, c or
//   empty and that contains `reward_curriculum`; and a ```goal block of `name: [lo, hi]` lines
//   (also "name = [lo, hi]", "(lo, hi)", bullets, "#" or "//" comments; numbers may be written
//   with pi: "pi", "-pi/2", "0.5*pi", "π/4"). Omitted names keep the target range. An env
//   without a goal space needs no goal block.
// - Decision: "Decision: Agent k" anywhere (markdown allowed, "Agent #k", "agent k"); the
//   reason is the text after "Reason:" (may be missing: "(no reason given)").
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/env.h"
#include "core/text.h"

namespace curricullm {

template <class T>
struct [[nodiscard]] ParseResult {
  std::optional<T> value;
  std::string error;  // empty iff value is set
  bool ok() const { return value.has_value(); }
  static ParseResult success(T v) { return {std::move(v), {}}; }
  static ParseResult failure(std::string e) { return {std::nullopt, std::move(e)}; }
};

// One subtask of the curriculum (the paper's l_n).
struct Subtask {
  std::string name;
  std::string description;
  std::string reason;
  bool is_target = false;  // the last subtask of the curriculum
};

// A task code: the reward function and the goal/command ranges (the paper's (r_n, rho_n)).
struct TaskCode {
  std::string reward_source;     // the code block's text, from the first line after the fence
  GoalRanges goals;              // one [lo, hi] per EnvSpec::goal_space dimension
  std::vector<bool> goal_given;  // which dimensions the reply set (others keep the target range)
};

struct Decision {
  int agent = 0;  // 1-based
  std::string reason;
};

struct CurriculumLimits {
  int max_tasks = 5;
};

ParseResult<std::vector<Subtask>> parse_curriculum(const std::string& reply,
                                                   const CurriculumLimits& limits = {});
ParseResult<TaskCode> parse_task_code(const std::string& reply, const EnvSpec& spec);
// `selectable[k-1]` is false for failed candidates (they are never chosen). Agents are 1..size.
// Agents are numbered first_number.. in the prompt (1, or 0 under --protocol paper);
// Decision::agent is 1-based whatever the numbering.
ParseResult<Decision> parse_decision(const std::string& reply, const std::vector<bool>& selectable,
                                     int first_number = 1);

// Just the goal block's body (lines between the fences) against the env's goal space.
ParseResult<TaskCode> parse_goal_lines(const std::string& body, const EnvSpec& spec);
// "lin_vel_x: [-0.5, 0.5]\n..." for every dimension: the canonical goal block body.
std::string format_goal_block(const EnvSpec& spec, const GoalRanges& goals);
// format_number (shortest float text) lives in core/text.h.

}  // namespace curricullm
