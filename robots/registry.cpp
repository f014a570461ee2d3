#include "robots/registry.h"

#include <algorithm>
#include <stdexcept>

#include "robots/ant_env.h"
#include "robots/antmaze_env.h"
#include "robots/fetch_env.h"
#include "robots/humanoid_env.h"
#include "robots/humanoid_spec.h"
#include "robots/pendulum.h"
#include "robots/point_reach.h"
#include "robots/urdf.h"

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

std::unique_ptr<EnvInstances> make_fetch_push(int n, const EnvOptions&) {
  return std::make_unique<FetchEnv>(fetch_push_task(), n);
}

std::unique_ptr<EnvInstances> make_fetch_slide(int n, const EnvOptions&) {
  return std::make_unique<FetchEnv>(fetch_slide_task(), n);
}

std::unique_ptr<EnvInstances> make_antmaze(int n, const EnvOptions&) {
  return std::make_unique<AntMazeEnv>(n);
}

std::unique_ptr<EnvInstances> make_humanoid(int n, const EnvOptions& options) {
  HumanoidConfig config;
  if (options.task == "velocity") config.task = HumanoidTask::kVelocity;
  std::shared_ptr<const RobotModel> model;
  if (!options.robot_urdf.empty())
    model = std::make_shared<RobotModel>(load_urdf(options.robot_urdf));
  return std::make_unique<HumanoidEnv>(n, std::move(model), config);
}

std::string join_tasks(const std::vector<std::string>& tasks) {
  std::string out;
  for (const std::string& t : tasks) out += (out.empty() ? "" : ", ") + t;
  return out;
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
      {&humanoid_velocity_spec, &make_humanoid, true, {"velocity"}},
      {&fetch_push_spec, &make_fetch_push},
      {&fetch_slide_spec, &make_fetch_slide},
      {&antmaze_umaze_spec, &make_antmaze},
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

void check_env_options(const std::string& name, const EnvOptions& options) {
  find_env_spec(name);  // throws for unknown names
  if (!options.robot_urdf.empty() && !find_entry(name)->takes_robot_urdf)
    throw std::invalid_argument("env '" + name +
                                "' has a built-in robot only (--robot-urdf is not supported)");
  const std::vector<std::string>& tasks = find_entry(name)->tasks;
  if (!options.task.empty() && std::find(tasks.begin(), tasks.end(), options.task) == tasks.end())
    throw std::invalid_argument("env '" + name + "' has no task '" + options.task + "' (" +
                                (tasks.empty() ? std::string("it runs its own task only")
                                               : "other tasks: " + join_tasks(tasks)) +
                                ")");
}

std::unique_ptr<EnvInstances> make_env(const std::string& name, int num_envs,
                                       const EnvOptions& options) {
  check_env_options(name, options);
  if (num_envs <= 0)
    throw std::invalid_argument("env '" + name + "': num_envs must be >= 1 (got " +
                                std::to_string(num_envs) + ")");
  return find_entry(name)->make(num_envs, options);
}

}  // namespace curricullm
