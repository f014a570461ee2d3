// Goal/command ranges against an env's goal space: the one set of rules for a range
// (goal_range_problem) and the strict parser of hand-written ranges (`train --goal FILE`). The
// LLM's goal block is read by a lenient front end (curriculum/parsers.h) that applies the same
// rules, with a small tolerance for rounded bounds.
#pragma once

#include <string>

#include "core/env.h"

namespace curricullm {

// Relative tolerance the LLM parser allows around bounds (1e-4 x max(1, |bound|)).
constexpr double kGoalBoundSlack = 1e-4;

// Why [lo, hi] is not a range dimension `g` may take, or "" when it is: lo <= hi ("lo 0.5 is
// greater than hi -0.5"), inside the outer bounds ("range [-2, 2] exceeds the outer bounds
// [-1, 1]"), the target range of a fixed dimension ("range [0, 0.05] differs from its fixed
// range [0.15, 0.15] (it cannot be changed)"), one of its choices ("range [5, 8] is not one of
// [5, 5], [8, 8], [15, 15]"). A bound missed by at most slack x max(1, |bound|) counts as met.
std::string goal_range_problem(const GoalDimension& g, double lo, double hi, double slack = 0);
// Index of the goal dimension called `name` in spec.goal_space, or -1.
int goal_dimension_index(const EnvSpec& spec, const std::string& name);
// "lin_vel_x, lin_vel_y, ang_vel_z".
std::string goal_dimension_names(const EnvSpec& spec);
// "unknown goal name 'speed' (allowed: lin_vel_x, ...)" ("allowed: none: this env has no goal
// space" without one).
std::string unknown_goal_name_message(const EnvSpec& spec, const std::string& name);

// Parses goal ranges, one `name: [lo, hi]` per line ('#' comments; a ```goal fence is allowed),
// against the env's goal space and goal_range_problem's rules without tolerance; dimensions not
// named keep their target range. Errors name `source` and the line: "goal.txt:2: unknown goal
// name 'speed' (allowed: lin_vel_x, ...)", "goal.txt:3: goal 'lin_vel_x': range [-3, 1] exceeds
// the outer bounds [-1, 1]", "goal.txt:4: goal 'lin_vel_x' is given twice", "goal.txt:1:
// expected '[lo, hi]' for lin_vel_x, got '[-1, 1'" (nothing but blanks may follow the ']'), and
// "goal.txt: no 'name: [lo, hi]' line (goal names: ...)" for a file that names no dimension.
GoalRanges parse_goal_ranges(const std::string& text, const EnvSpec& spec,
                             const std::string& source);

}  // namespace curricullm
