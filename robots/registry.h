// The env registry: every env the project knows, by name.
//
// Specs are cheap and static (no physics is built to read one); make_env builds N instances.
// Unknown names give an error listing the known ones; so do unknown EnvOptions::task names.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/env.h"

namespace curricullm {

struct EnvOptions {
  std::string robot_urdf;  // humanoid-velocity: load the robot from this URDF instead
  // "" = the env's own task; else one of EnvEntry::tasks (humanoid-velocity: "velocity", the
  // official velocity task of the "Human reward" baseline, EnvSpec::human_task).
  std::string task;
};

struct EnvEntry {
  const EnvSpec& (*spec)();
  std::unique_ptr<EnvInstances> (*make)(int num_envs, const EnvOptions& options);
  bool takes_robot_urdf = false;  // EnvOptions::robot_urdf is honoured (else make_env rejects it)
  std::vector<std::string> tasks = {};  // the other tasks EnvOptions::task may name
};

const std::vector<EnvEntry>& env_registry();
// Throws std::invalid_argument("unknown env 'x' (known: ant, ...)").
const EnvSpec& find_env_spec(const std::string& name);
// The usage errors make_env would throw for `options` (unknown env, a URDF for an env with a
// built-in robot only, an unknown task), without building anything.
void check_env_options(const std::string& name, const EnvOptions& options);
std::unique_ptr<EnvInstances> make_env(const std::string& name, int num_envs,
                                       const EnvOptions& options = {});
std::vector<std::string> env_names();

}  // namespace curricullm
