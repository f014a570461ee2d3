// Table I's "Human reward" for `humanoid-velocity` (method human): the official velocity task
// (berkeley_humanoid_facts.md 7.8b, the flat config's overrides applied), in raw units (each
// term undoes the schema's normalisation, so the weights are the official ones). No alive term.
// The method trains it on the env's velocity task (HumanoidTask::kVelocity: terminations timeout
// and torso contact only, joint_pos_limits weight 0, commands resampled every 10 s).
//   term                       weight  computed from (schema scale)
//   track_lin_vel_xy_exp       +1.0    exp(-|cmd_xy - v_xy|^2 / 0.25); command[0..1],
//                                      base_lin_vel[0..1] (x1.5)
//   track_ang_vel_z_exp        +0.5    exp(-(cmd_yaw_rate - w_z)^2 / 0.25); command[2],
//                                      base_ang_vel[2] (x0.3)
//   lin_vel_z_l2               -2.0    v_z^2; base_lin_vel[2] (x1.5)
//   ang_vel_xy_l2              -0.05   w_x^2 + w_y^2; base_ang_vel[0..1] (x0.3)
//   joint_torques_l2           -2.5e-5 sum tau^2; torques (x3e-3) (the flat override of -1e-5)
//   joint_deviation_l1 HR/HAA  -0.1    sum |q - q_default| of HR, HAA; hip_pos_deviation[0..3]
//                                      (x0.3; joint order LL_HR, LR_HR, LL_HAA, LR_HAA, ...)
//   joint_deviation_l1 KFE     -0.01   sum |q - q_default| of the knees; knee_pos_deviation (x0.1)
//   flat_orientation_l2        -5.0    g_x^2 + g_y^2 = nonflat_base_orientation / 5
// Not here: action_rate, feet_air_time, feet_slide and undesired_contacts, which the env adds to
// every reward (EnvStatus::reward_bonus) with the same weights as 7.8b; foot_clearance and
// joint_pos_limits have weight 0 in this task.
float reward_curriculum(const State& s) {
  const float w_track_lin = 1.0f;
  const float w_track_ang = 0.5f;
  const float w_lin_vel_z = -2.0f;
  const float w_ang_vel_xy = -0.05f;
  const float w_torques = -2.5e-5f;
  const float w_hip_deviation = -0.1f;
  const float w_knee_deviation = -0.01f;
  const float w_flat_orientation = -5.0f;
  const float tracking_variance = 0.25f;
  // The schema's normalisation scales (robots/humanoid_spec.cpp).
  const float lin_vel_scale = 1.5f;
  const float yaw_rate_scale = 0.3f;
  const float torque_scale = 3e-3f;
  const float hip_scale = 0.3f;
  const float knee_scale = 0.1f;

  float ex = (s.command[0] - s.base_lin_vel[0]) / lin_vel_scale;
  float ey = (s.command[1] - s.base_lin_vel[1]) / lin_vel_scale;
  float eyaw = (s.command[2] - s.base_ang_vel[2]) / yaw_rate_scale;
  float track_lin = expf(-(ex * ex + ey * ey) / tracking_variance);
  float track_ang = expf(-(eyaw * eyaw) / tracking_variance);
  float lin_vel_z = square(s.base_lin_vel[2] / lin_vel_scale);
  float ang_vel_xy =
      (square(s.base_ang_vel[0]) + square(s.base_ang_vel[1])) / (yaw_rate_scale * yaw_rate_scale);
  float torques = sum_sq(s.torques) / (torque_scale * torque_scale);
  float hip_deviation = 0.0f;
  for (int i = 0; i < 4; ++i) hip_deviation += fabsf(s.hip_pos_deviation[i]);
  hip_deviation = hip_deviation / hip_scale;
  float knee_deviation = sum_abs(s.knee_pos_deviation) / knee_scale;
  float tilt = s.nonflat_base_orientation / 5.0f;

  return w_track_lin * track_lin + w_track_ang * track_ang + w_lin_vel_z * lin_vel_z +
         w_ang_vel_xy * ang_vel_xy + w_torques * torques + w_hip_deviation * hip_deviation +
         w_knee_deviation * knee_deviation + w_flat_orientation * tilt;
}
