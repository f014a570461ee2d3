#include "robots/humanoid_spec.h"

#include <cmath>
#include <stdexcept>

namespace curricullm {

namespace {

EnvSpec make_spec() {
  EnvSpec s;
  s.name = "humanoid-velocity";
  s.robot_description =
      "The Berkeley Humanoid: a 16 kg bipedal robot with two 6-joint legs (hip rotation, hip "
      "abduction/adduction, hip flexion/extension, knee, ankle flexion/extension, ankle "
      "abduction/adduction) and no arms. The policy sets joint position targets at 50 Hz "
      "(PD-controlled joints); it walks on flat ground.";
  s.target_task =
      "Follow a random velocity command: track the commanded forward velocity lin_vel_x and "
      "sideways velocity lin_vel_y (each in [-2, 2] m/s, base frame) and the commanded heading "
      "(in [-pi, pi] rad, turned into a yaw-rate command) without falling.";
  s.initial_state =
      "Each episode starts standing in the default pose (joint angles scaled by U(0.5, 1.5)) "
      "with a random heading and a small random base velocity (up to 0.5 m/s and 0.5 rad/s), "
      "and a command drawn from the command ranges.";
  s.schema = indexed_schema(
      "humanoid-velocity", kNumHumanoidVariables,
      {
          {kHumanoidCommand,
           {"command",
            3,
            "m/s, m/s, rad/s",
            {1.5f, 1.5f, 0.3f},
            "commanded (lin_vel_x, lin_vel_y, yaw rate) in the base frame"}},
          {kHumanoidBaseLinVel,
           {"base_lin_vel", 3, "m/s", {1.5f}, "base linear velocity in the base frame"}},
          {kHumanoidBaseAngVel,
           {"base_ang_vel", 3, "rad/s", {0.3f}, "base angular velocity in the base frame"}},
          {kHumanoidNonflatBaseOrientation,
           {"nonflat_base_orientation",
            1,
            "",
            {1.0f},
            "5 * (g_x^2 + g_y^2) of the projected gravity; 0 when the base is level"}},
          {kHumanoidBaseHeightDiff,
           {"base_height_diff", 1, "m", {1.0f}, "base height minus the default standing height"}},
          {kHumanoidTorques, {"torques", 12, "N m", {3e-3f}, "applied joint torques"}},
          {kHumanoidHipPosDeviation,
           {"hip_pos_deviation",
            6,
            "rad",
            {0.3f},
            "hip joint angles (HR, HAA, HFE of both legs) minus their default angles"}},
          {kHumanoidKneePosDeviation,
           {"knee_pos_deviation", 2, "rad", {0.1f}, "knee angles minus their default angles"}},
          {kHumanoidJointVel, {"joint_vel", 12, "rad/s", {0.1f}, "joint velocities"}},
          {kHumanoidJointAcc, {"joint_acc", 12, "rad/s^2", {0.01f}, "joint accelerations"}},
          {kHumanoidIsAlive,
           {"is_alive", 1, "", {1.0f}, "1 while the episode has not terminated, else 0"}},
      });
  s.obs = indexed_obs_layout(
      "humanoid-velocity", kNumHumanoidObsFields,
      {{kHumanoidObsBaseAngVel, {"base_ang_vel", 3, "base angular velocity, base frame (rad/s)"}},
       {kHumanoidObsProjectedGravity,
        {"projected_gravity", 3, "unit gravity vector in the base frame"}},
       {kHumanoidObsVelocityCommands,
        {"velocity_commands", 3, "commanded v_x, v_y (m/s) and yaw rate (rad/s)"}},
       {kHumanoidObsJointPos, {"joint_pos", 12, "joint angles minus the default pose (rad)"}},
       {kHumanoidObsJointVel, {"joint_vel", 12, "joint velocities (rad/s)"}},
       {kHumanoidObsActions, {"actions", 12, "the previous action"}}});
  s.action_dim = 12;
  // Isaac Lab's rsl_rl runner passes the policy's Gaussian sample unclipped (only the PD torque
  // is clipped, at the effort limit). Clipping at +-1 would cap the ankles' PD (kp 1 N m/rad,
  // scale 0.5) at 0.5 N m, under their 1 N m static friction: ankles that cannot push. The bound
  // only keeps the previous-action observation finite-sized; every joint's PD saturates well
  // inside it (the ankle flexion's 20 N m at |a| = 40).
  s.action_bound = 100.0f;
  s.max_episode_steps = 1000;  // 20 s
  s.control_dt = 0.02f;        // dt 0.005 x decimation 4
  s.physics_substeps = 4;
  const float pi = static_cast<float>(M_PI);
  s.goal_space = {
      {"lin_vel_x", -2, 2, -2, 2, "m/s", "commanded forward velocity (base frame)"},
      {"lin_vel_y", -2, 2, -2, 2, "m/s", "commanded sideways velocity (base frame, left +)"},
      {"heading", -pi, pi, -pi, pi, "rad", "commanded heading; yaw rate = 0.5 * heading error"},
  };
  // Order = HumanoidEnv's cause codes (robots/humanoid_env.cpp).
  s.termination_causes = {"torso_contact", "velocity_tracking", "heading_tracking",
                          "nonfinite_state"};
  // METHOD.md's normalised variables: only the tracked components of the base velocities are
  // scaled (lin vel x, y x1.5; yaw rate x0.3); the schema above scales every component.
  const auto& v = s.schema.variables();  // names derived from the schema, never retyped
  s.paper_scales = {{v[kHumanoidBaseLinVel].name, {1.5f, 1.5f, 1.0f}},
                    {v[kHumanoidBaseAngVel].name, {1.0f, 1.0f, 0.3f}}};
  s.human_reward = "humanoid_human";
  s.human_task = "velocity";  // HumanoidTask::kVelocity (facts 7.8b)
  // The official velocity task draws vx, vy in [-1, 1] (facts 7.8b; Table I evaluates +-2). Its
  // tracking term exp(-|error|^2 / 0.25) is flat beyond about 1 m/s of error, so on the +-2
  // target ranges most commands give no tracking gradient to a policy that stands.
  s.human_goals = {{-1, -1, -pi}, {1, 1, pi}};
  s.human_alive_reward = "humanoid_human_alive";
  s.metric_names = indexed_metric_names(
      s.name, kNumHumanoidMetrics,
      {{kTrackingErrorMetric, {"tracking_error"}}, {kFailureMetric, {"failure"}}});
  return s;
}

}  // namespace

const EnvSpec& humanoid_velocity_spec() {
  static const EnvSpec spec = make_spec();
  return spec;
}

}  // namespace curricullm
