// Goal/command ranges written by hand (`train --goal FILE`): one strict parser against an env's
// goal space. The LLM's goal block has its own lenient front end (curriculum/parsers.h).
#pragma once

#include <string>

#include "core/env.h"

namespace curricullm {

// Parses goal ranges, one `name: [lo, hi]` per line ('#' comments; a ```goal fence is allowed),
// against the env's goal space; dimensions not named keep their target range. Errors name
// `source` and the line: "goal.txt:2: unknown goal dimension 'speed' (known: lin_vel_x, ...)",
// "goal.txt:3: lin_vel_x range [-3, 1] leaves the allowed [-1, 1]".
GoalRanges parse_goal_ranges(const std::string& text, const EnvSpec& spec,
                             const std::string& source);

}  // namespace curricullm
