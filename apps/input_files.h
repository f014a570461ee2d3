// Files a user names on the command line (`eval --policy`, `bench env --policy`, `train
// --reward/--goal/--init`, `kernel check|bench FILE`, `run --llm replay:PATH`): every verb checks
// them the same way before any work starts, so the same kind of problem gets the same exit code (2)
// and the same shape of message in every verb:
//   "<flag> <path>: <reason>"
// e.g. "--policy runs/x: is a directory, not a file", "--init p.ckpt: was trained on 'ant', not
// 'pendulum'", "reward file /dev/zero: not a regular file". Reasons for the file itself: "no such
// file", "is a directory, not a file", "not a regular file", "permission denied", "N bytes, more
// than the L allowed"; for its contents, what the reader found wrong.
#pragma once

#include <cstddef>
#include <optional>
#include <string>

#include "core/env.h"
#include "learners/learner.h"

namespace curricullm {

// Throws UsageError unless `path` is an existing regular file that can be opened for reading.
void check_input_file(const std::string& flag, const std::string& path);
// check_input_file, then at most `limit` bytes (core/io.h's read_file_limited).
std::string read_input_file(const std::string& flag, const std::string& path, size_t limit);
// check_input_file, then the checkpoint's policy, which must fit `spec` and, when `algo` is not
// empty, have been trained by that algorithm. A corrupt checkpoint is a UsageError too.
Policy load_input_policy(const std::string& flag, const std::string& path, const EnvSpec& spec,
                         std::optional<Algo> algo = std::nullopt);
// A UsageError "<flag> <path>: <reason>", where a leading "cannot read PATH: " or "PATH: " of
// `what` (the readers' own prefixes) is dropped so the path is named once.
[[noreturn]] void throw_input_error(const std::string& flag, const std::string& path,
                                    const std::string& what);

}  // namespace curricullm
