// Human-designed velocity-tracking reward for `ant` (legged_gym style).
// Tracking terms exp(-err^2 / sigma) with sigma 0.25, penalties on vertical bounce, roll/pitch
// rates, tilt, torque and joints past 90 % of their range (legged_gym's soft joint limits), and a
// small alive bonus. Without the limit term the Ant (Bullet with its armature in the dynamics,
// README) settles for 10M env steps into a stance on its ankle stops at 70 deg, torques saturated
// against the stops, and stands still (tracking error 0.74 at 7M against 0.41 at 9M with it).
float reward_curriculum(const State& s) {
  const float w_track_lin = 1.0f;
  const float w_track_ang = 0.5f;
  const float w_lin_vel_z = -2.0f;
  const float w_ang_vel_xy = -0.05f;
  const float w_orientation = -1.0f;
  const float w_torque = -0.05f;
  const float w_alive = 0.25f;
  const float w_joint_limits = -5.0f;  // per rad past the soft limits
  const float sigma = 0.25f;
  // Hips: [-30, 30] deg about 0; ankles: |q| in [30, 70] deg about 50 deg.
  const float hip_half_range = 0.5236f, ankle_middle = 0.8727f, ankle_half_range = 0.3491f;
  const float soft = 0.9f;

  float lin_err =
      square(s.command[0] - s.base_lin_vel[0]) + square(s.command[1] - s.base_lin_vel[1]);
  float ang_err = square(s.command[2] - s.base_ang_vel[2]);
  float track_lin = expf(-lin_err / sigma);
  float track_ang = expf(-ang_err / sigma);
  float lin_vel_z = square(s.base_lin_vel[2]);
  float ang_vel_xy = square(s.base_ang_vel[0]) + square(s.base_ang_vel[1]);
  float tilt = square(s.projected_gravity[0]) + square(s.projected_gravity[1]);
  float torque = sum_sq(s.torques) / 8.0f;
  const float hip_soft = soft * hip_half_range, ankle_soft = soft * ankle_half_range;
  // Leg by leg, hip then ankle.
  float past_limits = fmaxf(fabsf(s.joint_pos[0]) - hip_soft, 0.0f) +
                      fmaxf(fabsf(fabsf(s.joint_pos[1]) - ankle_middle) - ankle_soft, 0.0f) +
                      fmaxf(fabsf(s.joint_pos[2]) - hip_soft, 0.0f) +
                      fmaxf(fabsf(fabsf(s.joint_pos[3]) - ankle_middle) - ankle_soft, 0.0f) +
                      fmaxf(fabsf(s.joint_pos[4]) - hip_soft, 0.0f) +
                      fmaxf(fabsf(fabsf(s.joint_pos[5]) - ankle_middle) - ankle_soft, 0.0f) +
                      fmaxf(fabsf(s.joint_pos[6]) - hip_soft, 0.0f) +
                      fmaxf(fabsf(fabsf(s.joint_pos[7]) - ankle_middle) - ankle_soft, 0.0f);

  return w_track_lin * track_lin + w_track_ang * track_ang + w_lin_vel_z * lin_vel_z +
         w_ang_vel_xy * ang_vel_xy + w_orientation * tilt + w_torque * torque +
         w_joint_limits * past_limits + w_alive * s.is_alive;
}
