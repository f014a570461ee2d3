#include "robots/pendulum.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace curricullm {

namespace {

constexpr double kGravity = 10.0, kMass = 1.0, kLength = 1.0, kDt = 0.05;
constexpr double kMaxSpeed = 8.0, kMaxTorque = 2.0;
constexpr double kPi = 3.14159265358979323846;

// Schema variable indices: indexed_schema() puts each variable at its own.
enum PendulumVariable { kTheta, kThetaDot, kTorque, kNumPendulumVariables };

// Gymnasium's angle_normalize: ((x + pi) mod 2 pi) - pi, with a floor-style modulo.
double angle_normalize(double x) {
  double y = std::fmod(x + kPi, 2 * kPi);
  if (y < 0) y += 2 * kPi;
  return y - kPi;
}

EnvSpec make_pendulum_spec() {
  EnvSpec s;
  s.name = "pendulum";
  s.robot_description =
      "An inverted pendulum (Gymnasium Pendulum-v1): a 1 m, 1 kg rod hinged at one end under "
      "gravity 10 m/s^2, driven by a torque of up to 2 N m at the hinge. One action in [-1, 1].";
  s.target_task = "Swing the pendulum up and keep it balanced upright with little effort.";
  s.initial_state =
      "Each episode starts at a random angle in [-pi, pi] and angular velocity in "
      "[-1, 1] rad/s.";
  s.schema = indexed_schema(
      "pendulum", kNumPendulumVariables,
      {
          {kTheta,
           {"theta",
            1,
            "rad",
            {1.0f},
            "pole angle from upright in [-pi, pi), at the start of the step (the state the torque "
            "acted on)"}},
          {kThetaDot,
           {"theta_dot",
            1,
            "rad/s",
            {1.0f},
            "angular velocity at the start of the step, in [-8, 8]"}},
          {kTorque, {"torque", 1, "N m", {1.0f}, "torque applied during the step, in [-2, 2]"}},
      });
  s.obs = ObsLayout({{"cos_theta", 1, "cos of the angle (0 = upright)"},
                     {"sin_theta", 1, "sin of the angle"},
                     {"theta_dot", 1, "angular velocity (rad/s)"}});
  s.action_dim = 1;
  s.max_episode_steps = 200;
  s.control_dt = static_cast<float>(kDt);
  s.physics_substeps = 1;
  s.human_reward = "pendulum_gym";
  return s;
}

}  // namespace

const EnvSpec& pendulum_spec() {
  static const EnvSpec spec = make_pendulum_spec();
  return spec;
}

PendulumEnv::PendulumEnv(int num_envs) {
  if (num_envs <= 0)
    throw std::invalid_argument("pendulum: num_envs must be >= 1 (got " + std::to_string(num_envs) +
                                ")");
  theta_.assign(num_envs, 0.0);
  theta_dot_ = prev_theta_ = prev_theta_dot_ = torque_ = theta_;
}

void PendulumEnv::set_state(int env, double theta, double theta_dot) {
  theta_[env] = prev_theta_[env] = theta;
  theta_dot_[env] = prev_theta_dot_[env] = theta_dot;
  torque_[env] = 0;
}

void PendulumEnv::reset(int env, Rng& rng, const GoalRanges&) {
  double theta = -kPi + 2 * kPi * rng.uniform_double();
  double theta_dot = -1.0 + 2.0 * rng.uniform_double();
  set_state(env, theta, theta_dot);
}

void PendulumEnv::step(int env, const float* action, Rng&, const GoalRanges&) {
  double u = std::clamp(static_cast<double>(action[0]) * kMaxTorque, -kMaxTorque, kMaxTorque);
  double th = theta_[env], thdot = theta_dot_[env];
  prev_theta_[env] = th;
  prev_theta_dot_[env] = thdot;
  torque_[env] = u;
  double new_thdot =
      thdot +
      (3 * kGravity / (2 * kLength) * std::sin(th) + 3.0 / (kMass * kLength * kLength) * u) * kDt;
  new_thdot = std::clamp(new_thdot, -kMaxSpeed, kMaxSpeed);
  theta_[env] = th + new_thdot * kDt;
  theta_dot_[env] = new_thdot;
}

void PendulumEnv::write_state(int env, StateRow& row) {
  row.set(kTheta, static_cast<float>(angle_normalize(prev_theta_[env])));
  row.set(kThetaDot, static_cast<float>(prev_theta_dot_[env]));
  row.set(kTorque, static_cast<float>(torque_[env]));
}

void PendulumEnv::write_obs(int env, float* obs) {
  obs[0] = static_cast<float>(std::cos(theta_[env]));
  obs[1] = static_cast<float>(std::sin(theta_[env]));
  obs[2] = static_cast<float>(theta_dot_[env]);
}

}  // namespace curricullm
