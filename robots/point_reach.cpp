#include "robots/point_reach.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace curricullm {

namespace {

constexpr float kDt = 0.1f, kVelocityDecay = 0.8f, kAccelPerStep = 0.4f, kArena = 1.0f;
constexpr float kStartRange = 0.8f, kSuccessDistance = 0.1f;

// Episode metric indices (indexed_metric_names).
enum PointReachMetric { kFinalDistanceMetric, kNumPointReachMetrics };

// Schema variable indices: indexed_schema() puts each variable at its own.
enum PointReachVariable { kPosition, kVelocity, kGoal, kNumPointReachVariables };

float goal_distance(const PointReachEnv::State& s) {
  float dx = s.position[0] - s.goal[0], dy = s.position[1] - s.goal[1];
  return std::sqrt(dx * dx + dy * dy);
}

EnvSpec make_point_reach_spec() {
  EnvSpec s;
  s.name = "point-reach";
  s.robot_description =
      "A point mass in a 2 m x 2 m walled arena, pushed by a 2-D force (two actions in [-1, 1], "
      "4 m/s^2 at full action) against damping; the policy acts at 10 Hz.";
  s.target_task = "Move the point to the goal and stay within 0.1 m of it.";
  s.initial_state =
      "Each episode starts at rest at a random position in [-0.8, 0.8]^2 with a goal drawn "
      "from the goal ranges.";
  s.schema = indexed_schema(
      "point-reach", kNumPointReachVariables,
      {
          {kPosition, {"position", 2, "m", {1.0f}, "point position (x, y) in the arena [-1, 1]^2"}},
          {kVelocity, {"velocity", 2, "m/s", {1.0f}, "point velocity (x, y)"}},
          {kGoal, {"goal", 2, "m", {1.0f}, "goal position (x, y)"}},
      });
  s.obs = ObsLayout({{"position", 2, "point position (m)"},
                     {"velocity", 2, "point velocity (m/s)"},
                     {"goal", 2, "goal position (m)"}});
  s.action_dim = 2;
  s.max_episode_steps = 50;
  s.control_dt = kDt;
  s.physics_substeps = 1;
  s.goal_space = {
      {"goal_x", -kStartRange, kStartRange, -kArena, kArena, "m", "goal x position"},
      {"goal_y", -kStartRange, kStartRange, -kArena, kArena, "m", "goal y position"},
  };
  s.human_reward = "point_reach_sparse";
  s.metric_names = indexed_metric_names(s.name, kNumPointReachMetrics,
                                        {{kFinalDistanceMetric, {"final_distance"}}});
  s.goal.dim = 2;
  s.goal.achieved_variable = kPosition;
  s.goal.desired_variable = kGoal;
  s.goal.achieved_obs_field = "position";
  s.goal.desired_obs_field = "goal";
  s.goal.success_distance = kSuccessDistance;
  s.goal.sparse_success_reward = 0.0f;
  s.goal.sparse_failure_reward = -1.0f;
  return s;
}

}  // namespace

const EnvSpec& point_reach_spec() {
  static const EnvSpec spec = make_point_reach_spec();
  return spec;
}

PointReachEnv::PointReachEnv(int num_envs) {
  if (num_envs <= 0)
    throw std::invalid_argument("point-reach: num_envs must be >= 1 (got " +
                                std::to_string(num_envs) + ")");
  state_.assign(num_envs, State{});
}

void PointReachEnv::reset(int env, Rng& rng, const GoalRanges& goals) {
  State& s = state_[env];
  for (int k = 0; k < 2; ++k) {
    s.position[k] = rng.uniform(-kStartRange, kStartRange);
    s.velocity[k] = 0.0f;
    s.goal[k] = rng.uniform(goals.lo[k], goals.hi[k]);
  }
}

void PointReachEnv::step(int env, const float* action, Rng&, const GoalRanges&) {
  State& s = state_[env];
  for (int k = 0; k < 2; ++k) {
    float a = std::clamp(action[k], -1.0f, 1.0f);
    s.velocity[k] = kVelocityDecay * s.velocity[k] + kAccelPerStep * a;
    float p = s.position[k] + kDt * s.velocity[k];
    if (p > kArena || p < -kArena) s.velocity[k] = 0.0f;
    s.position[k] = std::clamp(p, -kArena, kArena);
  }
}

void PointReachEnv::write_state(int env, StateRow& row) {
  const State& s = state_[env];
  row.set(kPosition, s.position);
  row.set(kVelocity, s.velocity);
  row.set(kGoal, s.goal);
}

void PointReachEnv::write_obs(int env, float* obs) {
  const State& s = state_[env];
  obs[0] = s.position[0], obs[1] = s.position[1];
  obs[2] = s.velocity[0], obs[3] = s.velocity[1];
  obs[4] = s.goal[0], obs[5] = s.goal[1];
}

EnvStatus PointReachEnv::status(int env) {
  EnvStatus st;
  st.success = spec().goal.reached(goal_distance(state_[env]));
  return st;
}

void PointReachEnv::episode_metrics(int env, float* out) {
  out[kFinalDistanceMetric] = goal_distance(state_[env]);
}

}  // namespace curricullm
