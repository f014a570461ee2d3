// Reward snippets given on the command line (`kernel check|bench`, `train --reward`): reading the
// file (an unreadable file is a usage error) and compiling it in the JIT sandbox, with the
// diagnostics naming the user's file instead of the sandbox's "reward.cpp".
#pragma once

#include <string>

#include "core/schema.h"
#include "jit/compile.h"

namespace curricullm {

// Only a regular file of at most kMaxRewardSourceBytes, checked before reading
// (input_files.h). Throws UsageError("FLAG PATH: <reason>").
std::string read_reward_file(const std::string& flag, const std::string& path);
// Rewrites "reward.cpp:L:C: ..." lines as "PATH:L:C: ...".
std::string with_file_name(const std::string& diagnostics, const std::string& path);

}  // namespace curricullm
