#include "robots/ant_env.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace curricullm {

namespace {

// Episode metric indices (indexed_metric_names).
enum AntMetric { kTrackingErrorMetric, kYawRateErrorMetric, kNumAntMetrics };

// Schema variable indices: indexed_schema() puts each variable at its own.
enum AntVariable {
  kCommand,
  kBaseLinVel,
  kBaseAngVel,
  kProjectedGravity,
  kBaseHeight,
  kJointPos,
  kJointVel,
  kTorques,
  kIsAlive,
  kJointPastLimits,
  kNumAntVariables
};

// Observation fields (the project's velocity-tracking observation, rsl_rl style).
enum AntObsField {
  kObsTorsoZ,
  kObsProjectedGravity,
  kObsJointPos,
  kObsLinVel,
  kObsAngVel,
  kObsJointVel,
  kObsCommand,
  kNumAntObsFields
};

EnvSpec make_ant_spec() {
  EnvSpec s;
  s.name = "ant";
  s.robot_description =
      "A quadruped 'ant' robot: a spherical torso (radius 0.25 m) with four legs, each a hip "
      "joint (rotation about the vertical axis, +-30 deg) and an ankle joint (30-70 deg), "
      "driven by torque motors (150 N m at full action). Total mass 0.91 kg. It walks on flat "
      "ground. The policy acts at 20 Hz with 8 actions in [-1, 1].";
  s.target_task =
      "Follow a random planar velocity command: track the commanded forward velocity "
      "lin_vel_x and sideways velocity lin_vel_y (each in [-1, 1] m/s, torso frame) and the "
      "commanded turning rate ang_vel_z (in [-1, 1] rad/s) while staying upright and healthy.";
  s.initial_state =
      "Each episode starts with the torso 0.75 m above the ground, upright, joints near zero "
      "with small random noise, and a new command drawn from the command ranges.";
  s.schema = indexed_schema(
      "ant", kNumAntVariables,
      {
          {kCommand,
           {"command",
            3,
            "m/s, m/s, rad/s",
            {1.0f},
            "commanded (lin_vel_x, lin_vel_y, ang_vel_z) in the torso frame"}},
          {kBaseLinVel,
           {"base_lin_vel",
            3,
            "m/s",
            {1.0f},
            "torso linear velocity (x forward, y left, z up), torso frame"}},
          {kBaseAngVel,
           {"base_ang_vel",
            3,
            "rad/s",
            {1.0f},
            "torso angular velocity (roll, pitch, yaw rates), torso frame"}},
          {kProjectedGravity,
           {"projected_gravity",
            3,
            "",
            {1.0f},
            "unit gravity vector in the torso frame; (0, 0, -1) when the torso is level"}},
          {kBaseHeight,
           {"base_height",
            1,
            "m",
            {1.0f},
            "torso height above the ground; healthy range 0.2-1.0 m"}},
          {kJointPos,
           {"joint_pos",
            8,
            "rad",
            {1.0f},
            "joint angles: hip_1, ankle_1, hip_2, ankle_2, hip_3, ankle_3, hip_4, ankle_4"}},
          {kJointVel,
           {"joint_vel", 8, "rad/s", {0.1f}, "joint angular velocities, same order as joint_pos"}},
          {kTorques,
           {"torques",
            8,
            "N m",
            {1.0f / 150.0f},
            "applied joint torques, same order as joint_pos"}},
          {kIsAlive,
           {"is_alive",
            1,
            "",
            {1.0f},
            "1 while the ant is healthy (torso height 0.2-1.0 m and not upside down), else 0"}},
          {kJointPastLimits,
           {"joint_past_limits",
            8,
            "rad",
            {1.0f},
            "how far each joint is past 90% of its range (hips -30..30 deg, ankles 30..70 deg "
            "on legs 1 and 4 and -70..-30 deg on legs 2 and 3), measured from the range's "
            "middle; 0 inside; same order as joint_pos"}},
      });
  s.obs = indexed_obs_layout(
      "ant", kNumAntObsFields,
      {{kObsTorsoZ, {"torso_z", 1, "torso height (m)"}},
       {kObsProjectedGravity, {"projected_gravity", 3, "unit gravity vector in the torso frame"}},
       {kObsJointPos, {"joint_pos", kAntJoints, "hinge angles (rad)"}},
       {kObsLinVel, {"lin_vel", 3, "torso linear velocity, torso frame (m/s)"}},
       {kObsAngVel, {"ang_vel", 3, "torso angular velocity, torso frame (rad/s)"}},
       {kObsJointVel, {"joint_vel", kAntJoints, "hinge velocities (rad/s)"}},
       {kObsCommand, {"command", 3, "commanded lin_vel_x, lin_vel_y (m/s), ang_vel_z (rad/s)"}}});
  s.action_dim = kAntJoints;
  s.max_episode_steps = 1000;
  s.control_dt = kAntPhysicsDt * kAntFrameSkip;
  s.physics_substeps = kAntFrameSkip;
  s.goal_space = {
      {"lin_vel_x", -1, 1, -1, 1, "m/s", "commanded forward velocity (torso frame)"},
      {"lin_vel_y", -1, 1, -1, 1, "m/s", "commanded sideways velocity (torso frame, left +)"},
      {"ang_vel_z", -1, 1, -1, 1, "rad/s", "commanded turning rate (counter-clockwise +)"},
  };
  s.termination_causes = {"unhealthy"};
  s.human_reward = "ant_human";
  s.metric_names = indexed_metric_names(
      s.name, kNumAntMetrics,
      {{kTrackingErrorMetric, {"tracking_error"}}, {kYawRateErrorMetric, {"yaw_rate_error"}}});
  return s;
}

// Gymnasium's test (finite state, torso z in [0.2, 1.0]) plus: not upside down. With the torso
// sphere's radius of 0.25 m an ant lying on its back keeps z >= 0.25, so Gymnasium's rule alone
// never ends such an episode; for command tracking those steps are wasted.
bool healthy(const AntState& s) {
  return s.finite() && s.position.z() >= kAntHealthyZMin && s.position.z() <= kAntHealthyZMax &&
         s.projected_gravity.z() < 0;
}

}  // namespace

const EnvSpec& ant_spec() {
  static const EnvSpec spec = make_ant_spec();
  return spec;
}

AntEnv::Instance::Instance() {
  world.add_static(&shared_floor_shape(), btTransform::getIdentity(), 1.0f);
}

AntEnv::AntEnv(int num_envs) {
  if (num_envs <= 0)
    throw std::invalid_argument("ant: num_envs must be >= 1 (got " + std::to_string(num_envs) +
                                ")");
  envs_.reserve(num_envs);
  for (int i = 0; i < num_envs; ++i) envs_.push_back(std::make_unique<Instance>());
}

AntEnv::~AntEnv() = default;

void AntEnv::reset(int env, Rng& rng, const GoalRanges& goals) {
  Instance& e = *envs_[env];
  e.body.reset(rng, 0, 0, 0.1f);
  for (int k = 0; k < 3; ++k) e.command[k] = rng.uniform(goals.lo[k], goals.hi[k]);
  e.state = e.body.read();
  e.lin_error_sum = e.yaw_error_sum = 0;
  e.steps = 0;
}

void AntEnv::step(int env, const float* action, Rng&, const GoalRanges&) {
  Instance& e = *envs_[env];
  e.body.step(action);
  e.state = e.body.read();
  float ex = e.command[0] - e.state.lin_vel_body.x(), ey = e.command[1] - e.state.lin_vel_body.y();
  e.lin_error_sum += std::sqrt(ex * ex + ey * ey);
  e.yaw_error_sum += std::fabs(e.command[2] - e.state.ang_vel_body.z());
  e.steps += 1;
}

void AntEnv::episode_metrics(int env, float* out) {
  const Instance& e = *envs_[env];
  double n = e.steps > 0 ? e.steps : 1;
  out[kTrackingErrorMetric] = static_cast<float>(e.lin_error_sum / n);
  out[kYawRateErrorMetric] = static_cast<float>(e.yaw_error_sum / n);
}

void AntEnv::write_state(int env, StateRow& row) {
  const Instance& e = *envs_[env];
  const AntState& s = e.state;
  row.set(kCommand, e.command);
  for (int k = 0; k < 3; ++k) {
    row.set(kBaseLinVel, k, s.lin_vel_body[k]);
    row.set(kBaseAngVel, k, s.ang_vel_body[k]);
    row.set(kProjectedGravity, k, s.projected_gravity[k]);
  }
  row.set(kBaseHeight, s.position.z());
  row.set(kJointPos, s.joint_pos.data());
  row.set(kJointVel, s.joint_vel.data());
  row.set(kTorques, s.torque.data());
  row.set(kIsAlive, healthy(s) ? 1.0f : 0.0f);
  for (int j = 0; j < kAntJoints; ++j)
    row.set(kJointPastLimits, j, ant_joint_past_soft_limit(j, s.joint_pos[j]));
}

void AntEnv::write_obs(int env, float* obs) {
  const Instance& e = *envs_[env];
  const AntState& s = e.state;
  ObsRow row(spec().obs, obs);
  row.set(kObsTorsoZ, static_cast<float>(s.position.z()));
  for (int i = 0; i < 3; ++i) row.set(kObsProjectedGravity, i, s.projected_gravity[i]);
  row.set(kObsJointPos, s.joint_pos.data());
  for (int i = 0; i < 3; ++i) row.set(kObsLinVel, i, s.lin_vel_body[i]);
  for (int i = 0; i < 3; ++i) row.set(kObsAngVel, i, s.ang_vel_body[i]);
  row.set(kObsJointVel, s.joint_vel.data());
  row.set(kObsCommand, e.command);
  if (!s.finite()) row.zero_nonfinite();  // the env terminates this step anyway
}

EnvStatus AntEnv::status(int env) {
  EnvStatus st;
  st.cause = healthy(envs_[env]->state) ? kCauseRunning : kFirstEnvCause;
  return st;
}

}  // namespace curricullm
