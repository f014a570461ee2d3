#include "apps/input_files.h"

#include "apps/commands.h"
#include "core/io.h"
#include "curriculum/run_eval.h"

namespace curricullm {

void throw_input_error(const std::string& flag, const std::string& path, const std::string& what) {
  std::string reason = what;
  for (const std::string& prefix : {"cannot read " + path + ": ", path + ": ", path + " "})
    if (reason.rfind(prefix, 0) == 0) {
      reason = reason.substr(prefix.size());
      break;
    }
  // "--llm replay:" is glued to its path, as it is typed.
  const char* gap = !flag.empty() && flag.back() == ':' ? "" : " ";
  throw UsageError(flag + gap + path + ": " + reason);
}

void check_input_file(const std::string& flag, const std::string& path) {
  if (std::string problem = input_file_problem(path); !problem.empty())
    throw_input_error(flag, path, problem);
}

std::string read_input_file(const std::string& flag, const std::string& path, size_t limit) {
  check_input_file(flag, path);
  try {
    return read_file_limited(path, limit);
  } catch (const std::exception& e) {
    throw_input_error(flag, path, e.what());
  }
}

Policy load_input_policy(const std::string& flag, const std::string& path, const EnvSpec& spec,
                         std::optional<Algo> algo) {
  check_input_file(flag, path);
  Policy policy;
  try {
    policy = load_policy(path);
    check_policy(spec, policy, path);
  } catch (const std::exception& e) {
    throw_input_error(flag, path, e.what());
  }
  if (algo && policy.algo != *algo)
    throw_input_error(
        flag, path, "holds a " + algo_name(policy.algo) + " learner, expected " + algo_name(*algo));
  return policy;
}

}  // namespace curricullm
