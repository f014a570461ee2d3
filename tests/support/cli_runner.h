// Runs the built `curricullm` binary from a test, the way a user's shell would, and hands back
// its exit code and output. Shared by every CLI test (apps_*, jit_cli, curriculum_prompt_cli).
// The binary is `${CURRICULLM_BINARY_DIR}/apps/curricullm` of the build the tests belong to.
#pragma once

#include <string>

namespace curricullm::testing {

struct CommandResult {
  int code;         // exit status, or 128 + signal number when the process was killed
  std::string out;  // stdout, followed in time order by stderr unless it was discarded
};

// Runs `command_line` through /bin/sh and collects what it writes to stdout.
CommandResult run_command(const std::string& command_line);

// `env_prefix` is prepended to the command line (`VAR=value ...`); with keep_stderr false
// stderr goes to /dev/null, so `out` is exactly what a pipe would receive.
CommandResult run_curricullm(const std::string& args, const std::string& env_prefix = "",
                             bool keep_stderr = true);

// The last non-empty line of `text` (where `--json` puts its object).
std::string last_line(const std::string& text);

// The whole content of a file, or "" if it cannot be read.
std::string slurp(const std::string& path);

}  // namespace curricullm::testing
