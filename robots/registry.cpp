#include "robots/registry.h"

#include <stdexcept>

#include "robots/ant_env.h"
#include "robots/humanoid_spec.h"
#include "robots/pendulum.h"
#include "robots/point_reach.h"

namespace curricullm {

namespace {

std::unique_ptr<EnvInstances> make_ant(int n, const EnvOptions&) {
  return std::make_unique<AntEnv>(n);
}

std::unique_ptr<EnvInstances> make_pendulum(int n, const EnvOptions&) {
  return std::make_unique<PendulumEnv>(n);
}

std::unique_ptr<EnvInstances> make_point_reach(int n, const EnvOptions&) {
  return std::make_unique<PointReachEnv>(n);
}

// The robot itself is the subject of the envs issue; its schema already serves reward kernels.
std::unique_ptr<EnvInstances> make_humanoid(int, const EnvOptions&) {
  throw std::invalid_argument("env 'humanoid-velocity': the robot is not built yet (schema only)");
}

const EnvEntry* find_entry(const std::string& name) {
  for (const EnvEntry& e : env_registry())
    if (e.spec().name == name) return &e;
  return nullptr;
}

}  // namespace

const std::vector<EnvEntry>& env_registry() {
  static const std::vector<EnvEntry> entries = {
      {&ant_spec, &make_ant},
      {&humanoid_velocity_spec, &make_humanoid},
      {&pendulum_spec, &make_pendulum},
      {&point_reach_spec, &make_point_reach},
  };
  return entries;
}

std::vector<std::string> env_names() {
  std::vector<std::string> names;
  for (const EnvEntry& e : env_registry()) names.push_back(e.spec().name);
  return names;
}

const EnvSpec& find_env_spec(const std::string& name) {
  const EnvEntry* e = find_entry(name);
  if (!e) {
    std::string known;
    for (const std::string& n : env_names()) known += (known.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown env '" + name + "' (known: " + known + ")");
  }
  return e->spec();
}

std::unique_ptr<EnvInstances> make_env(const std::string& name, int num_envs,
                                       const EnvOptions& options) {
  find_env_spec(name);  // throws for unknown names
  if (num_envs <= 0)
    throw std::invalid_argument("env '" + name + "': num_envs must be >= 1 (got " +
                                std::to_string(num_envs) + ")");
  return find_entry(name)->make(num_envs, options);
}

}  // namespace curricullm
