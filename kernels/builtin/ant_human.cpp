// Human-designed velocity-tracking reward for `ant` (legged_gym style).
// Tracking terms exp(-err^2 / sigma) with sigma 0.25, penalties on vertical bounce, roll/pitch
// rates, tilt and torque, and a small alive bonus.
float reward_curriculum(const State& s) {
  const float w_track_lin = 1.0f;
  const float w_track_ang = 0.5f;
  const float w_lin_vel_z = -2.0f;
  const float w_ang_vel_xy = -0.05f;
  const float w_orientation = -1.0f;
  const float w_torque = -0.05f;
  const float w_alive = 0.25f;
  const float sigma = 0.25f;

  float lin_err =
      square(s.command[0] - s.base_lin_vel[0]) + square(s.command[1] - s.base_lin_vel[1]);
  float ang_err = square(s.command[2] - s.base_ang_vel[2]);
  float track_lin = expf(-lin_err / sigma);
  float track_ang = expf(-ang_err / sigma);
  float lin_vel_z = square(s.base_lin_vel[2]);
  float ang_vel_xy = square(s.base_ang_vel[0]) + square(s.base_ang_vel[1]);
  float tilt = square(s.projected_gravity[0]) + square(s.projected_gravity[1]);
  float torque = sum_sq(s.torques) / 8.0f;

  return w_track_lin * track_lin + w_track_ang * track_ang + w_lin_vel_z * lin_vel_z +
         w_ang_vel_xy * ang_vel_xy + w_orientation * tilt + w_torque * torque +
         w_alive * s.is_alive;
}
